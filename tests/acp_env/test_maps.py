"""Tests of acp_env.maps: exact point tests, walls, doors, barriers, rasters, segments, sampling.

The hand-made map is ``small_map`` of tests/conftest.py (its drawing is there); the free
rectangles below are computed by hand from it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

import acp_env
from acp_env.config import MapConfig, ScenarioError, list_scenarios
from acp_env.maps import FloorPlan

T = 0.3  # wall thickness [m]
WEST = (0.0, 6.0, 0.0, 3.0)  # x0, x1, y0, y1 [m]
EAST = (6.3, 9.3, 0.0, 2.0)
CLOSET = (1.0, 2.5, 3.3, 4.3)  # not accessible
DOOR_WE = (6.0, 6.3, 1.1, 1.9)  # west-east door, robots pass
DOOR_WC = (1.45, 2.05, 3.0, 3.3)  # west-closet door: a robot-only barrier
FREE = [WEST, EAST, CLOSET, DOOR_WE, DOOR_WC]
ACCESSIBLE = [WEST, EAST, DOOR_WE]


def inside(points: np.ndarray, rects: list[tuple[float, float, float, float]]) -> np.ndarray:
    x, y = points[:, 0], points[:, 1]
    hit = np.zeros(len(points), dtype=bool)
    for x0, x1, y0, y1 in rects:
        hit |= (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
    return hit


# (point, valid, accessible, room index, -1 off the rooms, None for either of two)
HAND_POINTS = [
    ((3.0, 1.5), True, True, 0),  # west
    ((0.2, 2.9), True, True, 0),  # west, a corner
    ((7.5, 1.0), True, True, 1),  # east
    ((1.75, 3.8), True, False, 2),  # closet: valid, robots cannot go
    ((6.15, 1.5), True, True, -1),  # west-east doorway
    ((1.75, 3.15), True, False, -1),  # closet doorway: the robot-only barrier
    ((6.15, 0.5), False, False, -1),  # wall between west and east, away from the door
    ((6.15, 1.95), False, False, -1),  # door jamb just above the west-east door
    ((6.15, 2.5), False, False, -1),  # west's right wall above the east room
    ((7.5, 2.15), False, False, -1),  # east's top wall
    ((3.0, 3.15), False, False, -1),  # west's top wall
    ((1.3, 3.15), False, False, -1),  # west's top wall beside the closet door
    ((-0.1, 1.0), False, False, -1),  # west's left wall
    ((8.0, 2.6), False, False, -1),  # above east: inside the bounds, outside every room
    ((1.0, 7.5), False, False, -1),  # (7.5, 1.0) with swapped axes: outside the map
    ((-5.0, -5.0), False, False, -1),  # outside the map
    ((1e9, -1e9), False, False, -1),
    ((math.nan, 1.0), False, False, -1),
    ((1.0, math.nan), False, False, -1),
    ((math.inf, 1.0), False, False, -1),
    ((6.0, 1.5), True, True, None),  # west's edge at the doorway: west's or the door's
    ((9.3 - 1e-9, 1.0), True, True, 1),  # east's right edge (exactly on it may go either way)
    ((9.31, 1.0), False, False, -1),
]


def test_hand_made_points(small_floorplan: FloorPlan) -> None:
    pts = np.array([p for p, *_ in HAND_POINTS])
    valid = np.array([v for _, v, _, _ in HAND_POINTS])
    accessible = np.array([a for _, _, a, _ in HAND_POINTS])
    rooms = np.array([r for *_, r in HAND_POINTS])
    got_valid = small_floorplan.is_valid(pts)
    got_accessible = small_floorplan.is_accessible(pts)
    assert got_valid.shape == got_accessible.shape == (len(pts),)
    assert got_valid.dtype == np.bool_
    for k, (p, v, a, r) in enumerate(HAND_POINTS):
        assert got_valid[k] == v, f"is_valid{p}"
        assert got_accessible[k] == a, f"is_accessible{p}"
        if r is not None:
            assert small_floorplan.room_of(pts[k : k + 1])[0] == r, f"room_of{p}"
    known = rooms != None  # noqa: E711 - elementwise
    np.testing.assert_array_equal(small_floorplan.room_of(pts)[known], rooms[known].astype(int))
    np.testing.assert_array_equal(got_valid, valid)
    np.testing.assert_array_equal(got_accessible, accessible)


def test_point_queries_take_any_batch_shape(small_floorplan: FloorPlan) -> None:
    assert small_floorplan.is_valid(np.zeros((0, 2))).shape == (0,)
    assert small_floorplan.is_valid(np.array([3.0, 1.5])).tolist() == [True]


def test_point_tests_are_exact_against_the_rectangles(small_floorplan: FloorPlan) -> None:
    rng = np.random.default_rng(0)
    b = small_floorplan.bounds
    pts = np.column_stack(
        [rng.uniform(b.x0 - 1, b.x1 + 1, 50_000), rng.uniform(b.y0 - 1, b.y1 + 1, 50_000)]
    )
    np.testing.assert_array_equal(small_floorplan.is_valid(pts), inside(pts, FREE))
    np.testing.assert_array_equal(small_floorplan.is_accessible(pts), inside(pts, ACCESSIBLE))


def test_rectangle_edges_are_exact_within_a_micrometre(small_floorplan: FloorPlan) -> None:
    eps = 1e-6
    cases = [  # (inside, outside) of a free rectangle's edge that faces a wall
        ((eps, 1.5), (-eps, 1.5)),  # west, left
        ((3.0, 3.0 - eps), (3.0, 3.0 + eps)),  # west, top
        ((7.5, 2.0 - eps), (7.5, 2.0 + eps)),  # east, top
        ((6.15, 1.9 - eps), (6.15, 1.9 + eps)),  # door, upper jamb
        ((6.15, 1.1 + eps), (6.15, 1.1 - eps)),  # door, lower jamb
        ((1.45 + eps, 3.15), (1.45 - eps, 3.15)),  # closet door, left jamb
        ((2.5 - eps, 3.8), (2.5 + eps, 3.8)),  # closet, right
    ]
    ins = np.array([c[0] for c in cases])
    outs = np.array([c[1] for c in cases])
    assert small_floorplan.is_valid(ins).all()
    assert not small_floorplan.is_valid(outs).any()


def test_walls_have_the_configured_thickness(small_floorplan: FloorPlan) -> None:
    fp = small_floorplan
    assert fp.wall_thickness == T
    for w in fp.walls:
        assert min(w.x1 - w.x0, w.y1 - w.y0) == pytest.approx(T)
    in_wall = np.array([[-0.15, 1.5], [9.45, 1.0], [3.0, -0.15], [7.5, 2.15], [1.75, 4.45]])
    beyond = np.array([[-0.31, 1.5], [9.61, 1.0], [3.0, -0.31], [7.5, 2.31], [1.75, 4.61]])
    assert all(any(w.contains(p[None])[0] for w in fp.walls) for p in in_wall)
    assert not any(w.contains(p[None])[0] for w in fp.walls for p in beyond)
    # walls never overlap free space (they are cut at the doors)
    rng = np.random.default_rng(1)
    for w in fp.walls:
        u = rng.random((200, 2))
        pts = np.column_stack(
            [
                w.x0 + (0.02 + 0.96 * u[:, 0]) * (w.x1 - w.x0),
                w.y0 + (0.02 + 0.96 * u[:, 1]) * (w.y1 - w.y0),
            ]
        )
        assert not fp.is_valid(pts).any(), w
    # the doorways are open: no wall piece covers them
    for door in (DOOR_WE, DOOR_WC):
        centre = np.array([[0.5 * (door[0] + door[1]), 0.5 * (door[2] + door[3])]])
        assert not any(w.contains(centre)[0] for w in fp.walls)


def test_barriers_close_the_doors_of_inaccessible_rooms(small_floorplan: FloorPlan) -> None:
    fp = small_floorplan
    assert [(b.x0, b.x1, b.y0, b.y1) for b in fp.barriers] == [pytest.approx(DOOR_WC)]
    assert [d.robot_passable for d in fp.doors] == [True, False]
    assert fp.room_names == ["west", "east", "closet"]
    assert fp.room_accessible.tolist() == [True, True, False]


def test_areas_bounds_and_rasters(small_floorplan: FloorPlan) -> None:
    fp = small_floorplan
    areas = [(r[1] - r[0]) * (r[3] - r[2]) for r in FREE]
    assert fp.valid_area == pytest.approx(sum(areas))
    assert fp.accessible_area == pytest.approx(18.0 + 6.0 + 0.8 * 0.3)
    b = fp.bounds
    assert (b.x0, b.x1, b.y0, b.y1) == pytest.approx((-T, 9.3 + T, -T, 4.3 + T))
    rows, cols = fp.shape
    assert rows * 0.05 >= b.y1 - b.y0 - 1e-9 and (rows - 1) * 0.05 < b.y1 - b.y0  # rows are y
    assert cols * 0.05 >= b.x1 - b.x0 - 1e-9 and (cols - 1) * 0.05 < b.x1 - b.x0
    assert rows < cols
    for raster in (fp.valid, fp.accessible, fp.clearance):
        assert raster.shape == (rows, cols)
    centres = fp.cell_centers()
    assert centres.shape == (rows, cols, 2)
    np.testing.assert_allclose(centres[0, 0], fp.origin + 0.025)
    np.testing.assert_allclose(centres[3, 7], fp.origin + np.array([7.5, 3.5]) * 0.05)
    # a raster cell holds what its centre holds
    flat = centres.reshape(-1, 2)
    np.testing.assert_array_equal(fp.valid.reshape(-1), inside(flat, FREE))
    np.testing.assert_array_equal(fp.accessible.reshape(-1), inside(flat, ACCESSIBLE))
    # cells of known points, indexed (row = y, col = x)
    for (x, y), valid, accessible in [
        ((1.75, 3.8), True, False),
        ((8.0, 1.0), True, True),
        ((8.0, 2.6), False, False),
    ]:
        r, c = fp.world_to_cell(np.array([[x, y]]))
        assert (fp.valid[r[0], c[0]], fp.accessible[r[0], c[0]]) == (valid, accessible)
        assert int((y - fp.origin[1]) / 0.05) == r[0] and int((x - fp.origin[0]) / 0.05) == c[0]
    assert fp.valid.sum() * 0.05**2 == pytest.approx(fp.valid_area, rel=0.02)
    assert not (fp.accessible & ~fp.valid).any()


def test_clearance_is_the_distance_to_where_robots_cannot_be(small_floorplan: FloorPlan) -> None:
    fp = small_floorplan
    got = fp.clearance_at(np.array([[3.0, 1.5], [7.8, 0.8], [1.75, 3.8], [0.5, 2.0], [5.0, 2.7]]))
    # nearest obstacle: west's floor/ceiling 1.5 m; east's floor 0.8 m; inside the closet 0;
    # west's left wall 0.5 m; west's top wall 0.3 m
    np.testing.assert_allclose(got, [1.5, 0.8, 0.0, 0.5, 0.3], atol=0.051)
    assert fp.clearance.dtype == np.float32
    assert (fp.clearance[~fp.accessible] == 0).all()


def test_segments_free_rejects_jumps_through_walls(small_floorplan: FloorPlan) -> None:
    fp = small_floorplan
    starts = np.array(
        [
            [5.5, 0.5],  # west -> east across the 0.3 m wall, away from the door
            [5.98, 0.5],  # the same, barely longer than the wall is thick
            [5.5, 1.5],  # west -> east through the door
            [3.0, 2.8],  # west -> closet, across the top wall beside the door
            [1.75, 2.5],  # west -> closet through its door (free space, barrier or not)
            [3.0, 1.0],  # inside west
            [3.0, 1.0],  # into a wall
            [-1.0, 1.0],  # from outside the map
            [5.9, 2.9],  # west -> east diagonally, over the door's upper jamb
        ]
    )
    ends = np.array(
        [
            [6.8, 0.5],
            [6.32, 0.5],
            [6.8, 1.5],
            [1.75, 3.8],
            [1.75, 3.8],
            [5.0, 2.5],
            [3.0, 3.15],
            [1.0, 1.0],
            [6.6, 1.6],
        ]
    )
    expected = [False, False, True, False, True, True, False, False, False]
    assert fp.is_valid(ends[[0, 1, 2, 3, 4, 5, 8]]).all()  # both ends valid where it matters
    assert fp.segments_free(starts, ends).tolist() == expected
    assert fp.segments_free(starts[:1], ends[:1], spacing=0.01).tolist() == [False]


@pytest.mark.parametrize("accessible_only", [False, True])
def test_sample_free_is_uniform_over_free_space(
    small_floorplan: FloorPlan, accessible_only: bool
) -> None:
    fp = small_floorplan
    n = 100_000
    pts = fp.sample_free(n, np.random.default_rng(3), accessible_only=accessible_only)
    assert pts.shape == (n, 2) and pts.dtype == np.float64
    assert fp.is_valid(pts).all()
    if accessible_only:
        assert fp.is_accessible(pts).all()
    rects = ACCESSIBLE if accessible_only else FREE
    total = sum((r[1] - r[0]) * (r[3] - r[2]) for r in rects)
    for rect in rects:
        share = (rect[1] - rect[0]) * (rect[3] - rect[2]) / total
        frac = inside(pts, [rect]).mean()
        assert abs(frac - share) < 5 * math.sqrt(share * (1 - share) / n) + 1e-12, rect
    # uniform inside a room: the west room's left and right halves get equal shares
    west = pts[inside(pts, [WEST])]
    assert abs((west[:, 0] < 3.0).mean() - 0.5) < 0.01
    assert abs((west[:, 1] < 1.5).mean() - 0.5) < 0.01
    np.testing.assert_array_equal(
        pts, fp.sample_free(n, np.random.default_rng(3), accessible_only=accessible_only)
    )


@pytest.mark.parametrize("accessible_only", [False, True])
@pytest.mark.parametrize("n", [0, 1, 64, 1000])
def test_sample_free_draws_what_choice_then_random_draw(
    small_floorplan: FloorPlan, accessible_only: bool, n: int
) -> None:
    fp = small_floorplan
    sel = fp._free_accessible if accessible_only else np.ones(len(fp.free_rects), bool)
    idx = np.flatnonzero(sel)
    b = fp._free_bounds[idx]
    areas = (b[:, 1] - b[:, 0]) * (b[:, 3] - b[:, 2])
    for seed in range(20):
        old, new = np.random.default_rng(seed), np.random.default_rng(seed)
        bb = fp._free_bounds[idx[old.choice(len(idx), size=n, p=areas / areas.sum())]]
        u = old.random((n, 2))
        x = bb[:, 0] + u[:, 0] * (bb[:, 1] - bb[:, 0])
        expected = np.stack([x, bb[:, 2] + u[:, 1] * (bb[:, 3] - bb[:, 2])], axis=1)
        np.testing.assert_array_equal(fp.sample_free(n, new, accessible_only), expected)
        assert new.random() == old.random()


def _rooms_apart(gap: float) -> dict[str, Any]:
    return {
        "rooms": [
            {"name": "a", "x": [0.0, 4.0], "y": [0.0, 2.0]},
            {"name": "b", "x": [4.0 + gap, 7.0], "y": [0.0, 3.0]},
        ],
        "doors": [{"rooms": ["a", "b"], "at": 1.0, "width": 0.8}],
    }


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        ({"gap": 1.0}, ["map.doors[0] (a-b)", "1 m apart", "one to two wall thicknesses"]),
        ({"gap": 0.3, "at": 1.8}, ["map.doors[0] (a-b)", "opening y=[1.4, 2.2]", "y=[0, 2]"]),
        ({"gap": 0.3, "at": 0.3}, ["opening y=[-0.1, 0.7]", "shared wall"]),
        ({"gap": 0.1}, ["rooms 'a' and 'b'", "closer than the wall thickness"]),
        ({"gap": -1.0}, ["closer than the wall thickness"]),
        ({"gap": 0.3, "b_y": [2.3, 4.0]}, ["map.doors[0] (a-b)"]),  # diagonal neighbours
    ],
)
def test_bad_doors_and_rooms_raise_a_clear_error(
    change: dict[str, Any], expected: list[str]
) -> None:
    data = _rooms_apart(change["gap"])
    if "at" in change:
        data["doors"][0]["at"] = change["at"]
    if "b_y" in change:
        data["rooms"][1]["y"] = change["b_y"]
    with pytest.raises(ScenarioError) as info:
        FloorPlan(MapConfig.model_validate(data))
    for text in expected:
        assert text in str(info.value), str(info.value)


def test_doors_work_for_rooms_above_one_another() -> None:
    fp = FloorPlan(
        MapConfig.model_validate(
            {
                "rooms": [
                    {"name": "low", "x": [0.0, 5.0], "y": [0.0, 2.0]},
                    {"name": "high", "x": [1.0, 3.0], "y": [2.5, 6.0], "accessible": False},
                ],
                "doors": [{"rooms": ["high", "low"], "at": 2.0, "width": 1.0}],
                "wall_thickness": 0.5,
            }
        )
    )
    door = fp.doors[0]
    assert not door.vertical and not door.robot_passable
    assert (door.rect.x0, door.rect.x1, door.rect.y0, door.rect.y1) == (1.5, 2.5, 2.0, 2.5)
    pts = np.array([[2.0, 2.25], [1.2, 2.25], [2.0, 4.0], [4.0, 4.0]])
    assert fp.is_valid(pts).tolist() == [True, False, True, False]
    assert fp.is_accessible(pts).tolist() == [False, False, False, False]
    assert fp.segments_free(
        np.array([[2.0, 1.0], [1.2, 1.0]]), np.array([[2.0, 3.0], [1.2, 3.0]])
    ).tolist() == [True, False]


@pytest.mark.parametrize("name", list_scenarios())
def test_shipped_maps(name: str) -> None:
    env = acp_env.parallel_env(name)
    cfg, fp = env.config, env.floorplan
    assert acp_env.parallel_env(name, robots__count=1).floorplan is fp  # rasters built once per map
    starts = np.array(cfg.robots.starts)
    assert fp.is_accessible(starts).all()
    assert (fp.clearance_at(starts) >= cfg.robots.radius - 1e-6).all()
    assert not (fp.accessible & ~fp.valid).any()
    assert fp.valid.sum() * fp.cell_size**2 == pytest.approx(fp.valid_area, rel=0.02)
    inaccessible = [i for i, ok in enumerate(fp.room_accessible) if not ok]
    assert len(fp.barriers) == sum(
        1 for d in fp.doors if d.a in inaccessible or d.b in inaccessible
    )
    for door in fp.doors:  # every door joins its two rooms, and a segment through it is free
        centre = np.array(door.rect.center)
        across = np.array([1.0, 0.0]) if door.vertical else np.array([0.0, 1.0])
        ends = np.array([centre - 0.5 * across, centre + 0.5 * across])
        assert sorted(fp.room_of(ends).tolist()) == sorted([door.a, door.b])
        assert fp.is_valid(centre[None]).all()
        assert fp.segments_free(ends[:1] - 0.5 * across, ends[1:] + 0.5 * across).tolist() == [True]


def test_shared_floorplan_rasters_are_read_only() -> None:
    a = acp_env.parallel_env("two_rooms").unwrapped.floorplan
    b = acp_env.parallel_env("two_rooms", **{"robots.count": 2}).unwrapped.floorplan
    assert a is b  # envs on the same map share one floor plan
    for raster in (a.valid, a.accessible, a.clearance):
        with pytest.raises(ValueError, match="read-only"):
            raster[0, 0] = 1
