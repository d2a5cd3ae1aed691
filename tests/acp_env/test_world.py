"""Tests of acp_env.world: robots stay where robots may be, move as commanded, contacts count."""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pytest

import acp_env
from acp_env.config import RobotsConfig
from acp_env.maps import FloorPlan, Rect
from acp_env.world import COLLISION_SLOP, World


def distance_to_rects(points: np.ndarray, rects: list[Rect]) -> np.ndarray:
    """(N,) exact distance from each point to the nearest rectangle [m] (0 inside one)."""
    d = np.full(len(points), np.inf)
    for r in rects:
        dx = np.maximum(np.maximum(r.x0 - points[:, 0], points[:, 0] - r.x1), 0.0)
        dy = np.maximum(np.maximum(r.y0 - points[:, 1], points[:, 1] - r.y1), 0.0)
        d = np.minimum(d, np.hypot(dx, dy))
    return d


def world_on(floorplan: FloorPlan, starts: list[list[float]], substeps: int = 4) -> World:
    robots = RobotsConfig(count=len(starts), radius=0.3, max_speed=2.0, starts=starts)
    return World(floorplan, robots, dt=0.2, substeps=substeps)


def test_pymunk_7_collision_api() -> None:
    assert int(pymunk.version.split(".")[0]) == 7
    assert not hasattr(pymunk.Space, "add_collision_handler")  # removed in 7: on_collision


@pytest.mark.parametrize(
    ("name", "n_steps", "hold"),
    [("two_rooms", 3000, 8), ("corridor", 600, 10), ("hospital", 600, 10)],
)
def test_random_driving_never_leaves_the_accessible_region(
    name: str, n_steps: int, hold: int
) -> None:
    env = acp_env.parallel_env(name, **{"filter.n_particles": 20, "episode.max_time": 1e5})
    env.reset(seed=0)
    fp, world = env.floorplan, env.world
    obstacles = fp.walls + fp.barriers
    rng = np.random.default_rng(0)
    # a contact is found only once shapes overlap: by up to one sub-step of travel
    impact = world.max_speed * world.dt / world.substeps
    radius = world.radius
    worst = np.inf
    for k in range(n_steps):
        if k % hold == 0:  # hold a command long enough to reach walls; |a| up to 1.5 is clipped
            actions = {a: rng.uniform(-1.5, 1.5, 2).astype(np.float32) for a in env.agents}
        env.step(actions)
        p = env.robot_positions
        assert fp.is_accessible(p).all(), (k, p)
        worst = min(worst, float(distance_to_rects(p, obstacles).min()))
        assert worst >= radius - impact - COLLISION_SLOP, (k, p)
    metrics = env.episode_metrics()
    assert metrics["collisions_robot_wall"] > 0  # the test did drive into walls


def test_robots_rest_against_walls_without_sinking_in(small_floorplan: FloorPlan) -> None:
    world = world_on(small_floorplan, [[3.0, 1.5]])
    for v in ([-2.0, 0.0], [0.0, -2.0], [1.4, 1.4], [0.0, 2.0], [2.0, 0.3]):
        for _ in range(10):  # 2 s pushing
            world.step(np.array([v]))
        d = distance_to_rects(world.positions, small_floorplan.walls)[0]
        # pressed (and sliding) against a wall a robot sinks in by about the solver's slop;
        # pymunk's default slop of 0.1 (pixels) left 5-10 cm here
        assert world.radius - 2 * COLLISION_SLOP - 1e-3 <= d <= world.radius + 0.02, (v, d)


def test_robots_move_as_commanded(small_floorplan: FloorPlan) -> None:
    world = world_on(small_floorplan, [[1.0, 1.0], [1.0, 2.2]])
    start = world.positions.copy()
    for _ in range(5):  # 1 s
        world.step(np.array([[2.0, 0.0], [1.0, 0.0]]))
    np.testing.assert_allclose(world.velocities, [[2.0, 0.0], [1.0, 0.0]], atol=0.02)
    moved = world.positions - start
    assert 1.9 <= moved[0, 0] <= 2.0 and abs(moved[0, 1]) < 0.01  # full speed within ~0.05 s
    assert 0.95 <= moved[1, 0] <= 1.0
    assert world.headings[0] == pytest.approx(0.0, abs=0.05)
    for _ in range(5):  # now along +y: axes not swapped, the robot turns to its heading
        world.step(np.array([[0.0, 1.0], [0.0, 0.0]]))
    np.testing.assert_allclose(world.velocities, [[0.0, 1.0], [0.0, 0.0]], atol=0.02)
    assert math.cos(world.headings[0]) == pytest.approx(0.0, abs=0.05)
    assert math.sin(world.headings[0]) == pytest.approx(1.0, abs=0.01)
    before = world.positions.copy()
    world.step(np.zeros((2, 2)))
    world.step(np.zeros((2, 2)))
    # stops at once: pymunk moves bodies before solving the drive, so one sub-step (0.05 s) of
    # travel at the old speed, then the drive (up to 400 N on 10 kg) brakes 1 m/s in one sub-step
    np.testing.assert_allclose(world.positions - before, [[0.0, 0.05], [0.0, 0.0]], atol=1e-3)
    np.testing.assert_allclose(world.velocities, 0.0, atol=1e-6)


def test_a_robot_driving_into_a_wall_counts_one_contact_event(small_floorplan: FloorPlan) -> None:
    world = world_on(small_floorplan, [[1.0, 1.5]])
    events = []
    for _ in range(15):
        rr, rw = world.step(np.array([[-2.0, 0.0]]))
        events.append(int(rw[0]))
        assert rr[0] == 0
    assert sum(events) == 1  # the begin of one contact, not one per step while pushing
    # 0.7 m to go at 2 m/s after one sub-step at rest: the contact begins at 0.4 s
    assert events.index(1) in (1, 2)


def test_robot_robot_contacts_count_for_both_robots(small_floorplan: FloorPlan) -> None:
    world = world_on(small_floorplan, [[2.0, 1.5], [4.0, 1.5]])
    total_rr = np.zeros(2, dtype=int)
    total_rw = np.zeros(2, dtype=int)
    for _ in range(5):
        rr, rw = world.step(np.array([[2.0, 0.0], [-2.0, 0.0]]))
        total_rr += rr
        total_rw += rw
    assert total_rr.tolist() == [1, 1]
    assert total_rw.tolist() == [0, 0]
    gap = np.linalg.norm(world.positions[0] - world.positions[1])
    assert gap >= 2 * world.radius - 2 * COLLISION_SLOP - 1e-3


def test_env_reports_contacts_per_robot_and_counts_events_once() -> None:
    # two_rooms_end: nothing above the robots but the large room's own wall (on two_rooms robot 0
    # would hit the wall it shares with the small room, two wall shapes, two events)
    env = acp_env.parallel_env(
        "two_rooms_end", **{"robots.count": 2, "robots.starts": [[-1.0, 0.0], [1.0, 0.0]]}
    )
    env.reset(seed=0)
    per_robot = {a: 0 for a in env.agents}
    for _ in range(4):
        _, _, _, _, infos = env.step(
            {"robot_0": np.array([1.0, 0.0]), "robot_1": np.array([-1.0, 0.0])}
        )
        for a in per_robot:
            per_robot[a] += infos[a]["collisions_robot_robot"]
    assert per_robot == {"robot_0": 1, "robot_1": 1}
    assert env.episode_metrics()["collisions_robot_robot"] == 1  # one event between two robots
    for _ in range(20):  # now both drive into the walls
        env.step({"robot_0": np.array([0.0, 1.0]), "robot_1": np.array([0.0, -1.0])})
    assert env.episode_metrics()["collisions_robot_wall"] == 2


def test_barriers_keep_robots_out_of_inaccessible_rooms(small_floorplan: FloorPlan) -> None:
    world = world_on(small_floorplan, [[1.75, 2.0]])  # right below the closet door
    rw_total = 0
    for _ in range(20):
        _, rw = world.step(np.array([[0.0, 2.0]]))
        rw_total += int(rw[0])
        assert small_floorplan.is_accessible(world.positions).all()
    assert world.positions[0, 1] <= 3.0 - world.radius + COLLISION_SLOP + 1e-3
    assert world.positions[0, 1] >= 3.0 - world.radius - COLLISION_SLOP - 1e-3
    assert rw_total >= 1  # the barrier counts as a wall


# ------------------------------------------------------------------ issue 12: no tunnelling


def _drive(overrides: dict[str, object], command: list[float], steps: int) -> None:
    """Drive every robot at ``command`` for ``steps`` env steps; the world raises on escape."""
    env = acp_env.parallel_env(
        "two_rooms", **{"filter.n_particles": 20, "episode.max_time": 1e6, **overrides}
    )
    env.reset(seed=0)
    fp = env.floorplan
    for _ in range(steps):
        env.step({a: np.array(command, dtype=np.float32) for a in env.agents})
        assert fp.is_accessible(env.robot_positions).all(), env.robot_positions


@pytest.mark.parametrize(
    ("overrides", "command"),
    [
        ({"robots.count": 1, "episode.dt": 5.0}, [1.0, 0.0]),  # reached x = 29.5 (map: 22.6)
        ({"robots.max_speed": 10.0, "robots.max_force": 1e5}, [-1.0, 0.0]),  # left at x = -138
        ({"robots.radius": 0.05, "robots.max_speed": 10.0}, [0.0, -1.0]),  # out through y
        ({"robots.radius": 0.05, "robots.max_speed": 10.0, "robots.mass": 0.001}, [1.0, 1.0]),
    ],
    ids=["long-dt", "strong-drive", "small-fast", "light"],
)
def test_the_issue_12_settings_keep_robots_inside(
    overrides: dict[str, object], command: list[float]
) -> None:
    _drive(overrides, command, 40)


def test_robots_stay_behind_robot_only_barriers_at_any_accepted_drive() -> None:
    env = acp_env.parallel_env(
        "hospital",
        **{
            "filter.n_particles": 20,
            "robots.max_speed": 10.0,
            "robots.max_force": 1e5,
            "robots.mass": 0.01,
            "robots.radius": 0.05,
        },
    )
    env.reset(seed=0)
    rng = np.random.default_rng(1)
    for k in range(150):
        if k % 5 == 0:
            actions = {a: np.sign(rng.uniform(-1, 1, 2)).astype(np.float32) for a in env.agents}
        env.step(actions)
        if not env.agents:
            break
        assert env.floorplan.is_accessible(env.robot_positions).all()


def test_substeps_keep_one_sub_step_shorter_than_what_lets_a_robot_through() -> None:
    from acp_env.config import ScenarioError, load_scenario
    from acp_env.world import MAX_SUBSTEPS, physics_substeps

    assert physics_substeps(4, 2.0, 0.2, 0.3, 0.3) == 4  # the shipped scenarios keep theirs
    n = physics_substeps(1, 10.0, 5.0, 0.05, 0.3)  # the extremes the validator accepts
    assert 10.0 * 5.0 / n <= 0.05 / 2 and n <= MAX_SUBSTEPS
    extreme = {"robots.max_speed": 10.0, "episode.dt": 5.0, "robots.radius": 0.05}
    assert load_scenario("two_rooms", overrides=extreme).robots.radius == 0.05
    with pytest.raises(ValueError, match=r"robots.max_speed.*episode.dt.*robots.radius"):
        physics_substeps(1, 100.0, 5.0, 0.05, 0.3)
    with pytest.raises(ScenarioError, match=r"robots.radius"):
        load_scenario("two_rooms", overrides={**extreme, "robots.radius": 0.01})


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize(
    "escape",
    [(-5.0, -5.0), (1.75, 3.8)],
    ids=["off the map", "in an inaccessible room"],
)
def test_a_robot_that_escapes_raises_instead_of_being_clipped(
    small_floorplan: FloorPlan, backend: str, escape: tuple[float, float]
) -> None:
    from acp_env.backend import use_backend
    from acp_env.world import PhysicsError

    with use_backend(backend):
        world = world_on(small_floorplan, [[1.0, 1.0], [3.0, 1.5]])
        world.step(np.zeros((2, 2)))  # both inside: no error
        world.bodies[1].position = escape  # what a physics bug would do
        with pytest.raises(PhysicsError, match=r"robot_1 left the accessible region"):
            world.step(np.zeros((2, 2)))
