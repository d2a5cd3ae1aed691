"""Tests of acp_env.render: frames of every scenario, annotations, human mode, GIFs, lazy pygame."""

from __future__ import annotations

import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # before pygame is imported anywhere

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray
from PIL import Image

import acp_env
from acp_env import render
from acp_env.env import ACPParallelEnv


def _env(scenario: str = "two_rooms", render_mode: str = "rgb_array") -> ACPParallelEnv:
    env = acp_env.parallel_env(scenario, render_mode=render_mode)
    env.reset(seed=0)
    return env


def _step(env: ACPParallelEnv, n: int, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(n):
        env.step({a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents})


def _frame(env: ACPParallelEnv) -> NDArray[np.uint8]:
    frame = env.render()
    assert frame is not None
    return frame


def _count(frame: NDArray[np.uint8], color: tuple[int, int, int]) -> int:
    return int(np.all(frame == np.array(color, np.uint8), axis=-1).sum())


@pytest.fixture(scope="module")
def two_rooms() -> ACPParallelEnv:
    env = _env("two_rooms")
    _step(env, 10)
    return env


@pytest.mark.parametrize("scenario", acp_env.list_scenarios())
def test_rgb_array_frame_for_every_scenario(scenario: str) -> None:
    env = _env(scenario)
    frame = _frame(env)
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    height, width = frame.shape[:2]
    assert height > 0 and width > 0
    assert frame.flags.c_contiguous
    assert width <= 1000 and height <= 720 + 100
    renderer = env.unwrapped._renderer
    assert renderer.size == (width, height)
    # the scale is isotropic and the whole map fits the canvas
    b = env.floorplan.bounds
    corners = renderer.world_to_pixels([[b.x0, b.y0], [b.x1, b.y1]])
    assert (
        np.all(corners >= 0) and np.all(corners[:, 0] <= width) and np.all(corners[:, 1] <= height)
    )
    env.close()


def test_non_square_maps_keep_their_aspect() -> None:
    wide, tall = _env("hospital"), _env("corridor")
    h_wide, w_wide = _frame(wide).shape[:2]
    h_tall, w_tall = _frame(tall).shape[:2]
    assert w_wide > 3 * h_wide  # ~91 x 20 m
    assert h_tall > w_tall  # ~11 x 21 m


def test_frames_are_reproducible() -> None:
    a, b = _env("corridor"), _env("corridor")
    _step(a, 3)
    _step(b, 3)
    assert np.array_equal(_frame(a), _frame(b))


def test_draws_without_fonts(monkeypatch: pytest.MonkeyPatch, two_rooms: ACPParallelEnv) -> None:
    monkeypatch.setattr(render, "_font", lambda size: None)  # as if SDL_ttf were missing
    frame = render.Renderer(two_rooms, "rgb_array").draw()
    assert frame is not None and frame.shape == _frame(two_rooms).shape


def test_world_to_pixels_flips_y(two_rooms: ACPParallelEnv) -> None:
    _frame(two_rooms)
    r = two_rooms.unwrapped._renderer
    px = r.world_to_pixels([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    assert px[1, 0] - px[0, 0] == pytest.approx(r.pixels_per_metre)  # x right
    assert px[2, 1] - px[0, 1] == pytest.approx(-r.pixels_per_metre)  # y up = screen up
    assert px[1, 1] == px[0, 1] and px[2, 0] == px[0, 0]


def test_frames_differ_after_steps() -> None:
    env = _env("two_rooms")
    first = _frame(env).copy()
    _step(env, 5)
    second = _frame(env)
    assert first.shape == second.shape
    assert np.any(first != second)


def test_particle_owner_colours(two_rooms: ACPParallelEnv) -> None:
    env = two_rooms.unwrapped
    env.annotations.clear()
    plain = _frame(env).copy()
    n, m = len(env.belief.positions), env.n_robots
    env.annotate(particle_owners=np.arange(n) % m)
    owned = _frame(env)
    colors = render.robot_colors(m)
    for color in colors:  # the robot discs have these colours too: the particles add many pixels
        assert _count(owned, color) > _count(plain, color) + n // (2 * m)
    assert _count(owned, render.PARTICLE) < _count(plain, render.PARTICLE) // 10
    # -1: owned by nobody
    env.annotate(particle_owners=np.full(n, -1))
    assert _count(_frame(env), render.UNOWNED) > n
    # a stale annotation of the wrong length falls back to one colour, without an error
    env.annotate(particle_owners=np.zeros(n + 3, dtype=np.int64))
    assert np.array_equal(_frame(env), plain)
    env.annotations.clear()


def test_paths_and_trees_change_pixels(two_rooms: ACPParallelEnv) -> None:
    env = two_rooms.unwrapped
    env.annotations.clear()
    plain = _frame(env).copy()
    start = env.robot_positions[0]
    path = start + np.array([[0.0, 0.0], [2.0, 0.5], [4.0, 2.0]])
    env.annotate(paths={"robot_0": path})
    with_path = _frame(env).copy()
    assert np.any(with_path != plain)
    nodes = start + np.array([[0.0, 0.0], [1.5, 0.0], [1.5, 1.5], [3.0, -1.0]])
    parents = np.array([-1, 0, 1, 0])
    env.annotate(paths={}, trees={"robot_1": (nodes, parents)})
    with_tree = _frame(env)
    assert np.any(with_tree != plain)
    assert _count(with_tree, render.TREE_EDGE) > 3 * env.unwrapped._renderer.pixels_per_metre
    # empty, degenerate and off-map annotations draw without error
    far = np.array([[1e6, -1e6], [-1e6, 1e6]])
    env.annotate(
        paths={"robot_0": np.zeros((0, 2)), "robot_1": start[None], "nobody": far},
        trees={"robot_0": (np.zeros((0, 2)), np.zeros(0, int)), "robot_2": (far, [-1, 0])},
    )
    _frame(env)
    env.annotations.clear()


def test_detection_ring(two_rooms: ACPParallelEnv) -> None:
    env = two_rooms.unwrapped
    env.annotations.clear()
    saved = env._detections.copy()
    env._detections[:] = False
    plain = _frame(env).copy()
    env._detections[0] = True
    ringed = _frame(env)
    env._detections[:] = saved
    assert _count(ringed, render.TARGET) > _count(plain, render.TARGET) + 20


def test_low_weight_particles_fade() -> None:
    env = _env("two_rooms")
    belief = env.unwrapped.belief
    xy = np.array([[-5.0, 0.0], [5.0, 0.0]])
    belief.set_particles(xy, weights=np.array([1.0, 1e-6]))
    frame = _frame(env)
    (c0, r0), (c1, r1) = np.floor(env.unwrapped._renderer.world_to_pixels(xy)).astype(int)
    heavy, light = frame[r0, c0].astype(int), frame[r1, c1].astype(int)
    assert tuple(heavy) == render.PARTICLE
    assert np.all(light > heavy)  # blended towards the floor colour


def test_human_mode_with_dummy_driver() -> None:
    pygame = pytest.importorskip("pygame")
    env = acp_env.parallel_env("two_rooms", render_mode="human")
    env.reset(seed=0)  # human mode draws at reset and at every step
    _step(env, 2)
    assert env.render() is None
    window = pygame.display.get_surface()
    assert window is not None and window.get_size() == env._renderer.size
    assert "two_rooms" in pygame.display.get_caption()[0]
    # a second human env shares the one pygame window; closing one does not break the other
    other = acp_env.parallel_env("corridor", render_mode="human")
    other.reset(seed=0)
    other.close()
    assert not pygame.display.get_init()
    assert env.render() is None  # reopens the window
    env.close()
    assert not pygame.display.get_init()
    env.close()  # closing twice is fine


def test_pettingzoo_render_test() -> None:
    from pettingzoo.test import render_test

    render_test(lambda render_mode=None: acp_env.env("two_rooms", render_mode=render_mode))


def test_render_without_mode_warns_and_returns_none() -> None:
    env = acp_env.parallel_env("two_rooms")
    env.reset(seed=0)
    assert env.render() is None


def test_renderer_rejects_bad_arguments(two_rooms: ACPParallelEnv) -> None:
    with pytest.raises(ValueError, match="render_mode"):
        render.Renderer(two_rooms, "ansi")
    with pytest.raises(ValueError, match="particle_size"):
        render.Renderer(two_rooms, "rgb_array", particle_size=7)


def test_robot_colors_are_distinct() -> None:
    colors = render.robot_colors(16)
    assert len(set(colors)) == 16
    assert render.robot_colors(17)[16] == colors[0]


def test_save_gif_round_trip(tmp_path: Path) -> None:
    env = _env("two_rooms")
    frames = []
    for _ in range(3):
        _step(env, 3)
        frames.append(_frame(env).copy())
    path = render.save_gif(frames, tmp_path / "episode.gif", fps=10)
    assert path.exists()
    with Image.open(path) as gif:
        assert gif.format == "GIF"
        assert gif.n_frames == 3
        assert gif.size == (frames[0].shape[1], frames[0].shape[0])
        assert gif.info.get("loop") == 0
        assert gif.info.get("duration") == 100
        gif.seek(2)
        last = np.asarray(gif.convert("RGB"))
    # one shared palette without dithering: flat colours come back exactly
    assert np.mean(np.all(last == frames[2], axis=-1)) > 0.95


def test_save_gif_rejects_bad_input(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="no frames"):
        render.save_gif([], tmp_path / "empty.gif")
    frame = np.zeros((4, 6, 3), np.uint8)
    with pytest.raises(ValueError, match="same size"):
        render.save_gif([frame, np.zeros((5, 6, 3), np.uint8)], tmp_path / "x.gif")
    with pytest.raises(ValueError, match="uint8"):
        render.save_gif([frame.astype(np.float32)], tmp_path / "x.gif")
    with pytest.raises(ValueError, match="fps"):
        render.save_gif([frame], tmp_path / "x.gif", fps=0)
    assert not (tmp_path / "empty.gif").exists()


def test_env_without_render_mode_does_not_import_pygame() -> None:
    code = (
        "import sys, acp_env\n"
        "e = acp_env.parallel_env('two_rooms')\n"
        "e.reset(seed=0)\n"
        "e.step({a: e.action_space(a).sample() for a in e.agents})\n"
        "from acp_env.render import save_gif\n"  # the GIF writer needs Pillow only
        "print('pygame' in sys.modules)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    assert out.stdout.strip().splitlines()[-1] == "False"
