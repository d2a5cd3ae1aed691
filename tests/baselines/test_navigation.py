"""Tests of baselines.navigation: grid routes, the straight-segment check and the path follower.

Maps: hospital (90 x 20 m, wards off a corridor, doors 1.0-1.2 m wide), corridor (2 x 20 m, along
y), two_rooms (one open 40 x 8 m room) and a small hand-made map (two accessible rooms of different
sizes, with or without a door), so that swapped axes or a route through a wall fail.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import acp_env
from acp_env.config import MapConfig
from acp_env.maps import FloorPlan
from baselines.navigation import GridRoutes, PathFollower, segment_clear

FloatArray = npt.NDArray[np.float64]
RADIUS = 0.3  # [m], the robots of every shipped scenario


def _floorplan(scenario: str) -> FloorPlan:
    return acp_env.parallel_env(scenario).unwrapped.floorplan


def _length(route: FloatArray) -> float:
    return float(np.hypot(*np.diff(route, axis=0).T).sum())


# ---------------------------------------------------------------------------- GridRoutes


@pytest.mark.parametrize("scenario", ["hospital", "corridor"])
def test_routes_between_random_points_are_collision_free_grid_paths(scenario: str) -> None:
    floorplan = _floorplan(scenario)
    routes = GridRoutes(floorplan, RADIUS)
    rng = np.random.default_rng(7)
    points = floorplan.sample_free(60, rng, accessible_only=True)
    n_multi_leg = 0
    for a, b in zip(points[0::2], points[1::2], strict=True):
        route = routes.route(a, b)
        s, g = routes.nearest_free(a), routes.nearest_free(b)
        assert route.ndim == 2 and route.shape[1] == 2
        # from the free cell nearest the start to the free cell nearest the goal
        np.testing.assert_array_equal(route[0], routes.centers[s])
        np.testing.assert_array_equal(route[-1], routes.centers[g])
        # every waypoint is a free cell: the robot fits there with the margin
        assert np.all(floorplan.clearance_at(route) >= RADIUS)
        assert np.all(floorplan.is_accessible(route))
        # consecutive waypoints are 8-neighbours on the grid (no jumps, no repeats)
        steps = np.abs(np.diff(route, axis=0))
        assert np.all(np.isclose(steps, 0.0) | np.isclose(steps, routes.cell))
        assert np.all(steps.max(axis=1) > 0.5 * routes.cell)
        # and every leg is straight-line free for the robot (no corner cutting past a wall)
        for p, q in itertools.pairwise(route):
            assert segment_clear(floorplan, p, q, RADIUS), (p, q)
        # the route is no shorter than the straight line, and its length is the Dijkstra distance
        length = _length(route)
        assert length >= math.dist(route[0], route[-1]) - 1e-9
        assert length == pytest.approx(routes.distances_from(a)[g], rel=1e-9, abs=1e-9)
        n_multi_leg += len(route) > 2
    assert n_multi_leg >= 20  # the points are spread: most routes are real routes


def test_hospital_route_between_wards_goes_through_the_doors() -> None:
    floorplan = _floorplan("hospital")
    routes = GridRoutes(floorplan, RADIUS)
    start, goal = np.array([3.0, 5.0]), np.array([3.0, -5.0])  # ward n4 -> ward s4, across x=3
    assert not segment_clear(floorplan, start, goal, RADIUS)
    route = routes.route(start, goal)
    # the wards' doors to the corridor are at x = 7.35 (1.2 m wide) in the walls 1.5 < |y| < 1.8:
    # where the route crosses the walls' mid-lines y = +-1.65, it is in a door
    for wall_y in (1.65, -1.65):
        a, b = route[:-1], route[1:]
        crossing = (a[:, 1] - wall_y) * (b[:, 1] - wall_y) <= 0
        assert crossing.sum() == 1
        t = (wall_y - a[crossing, 1]) / (b[crossing, 1] - a[crossing, 1])
        x = a[crossing, 0] + t * (b[crossing, 0] - a[crossing, 0])
        assert abs(float(x[0]) - 7.35) < 0.6 - RADIUS
    assert _length(route) > math.dist(start, goal) + 3.0  # a real detour


def test_route_in_open_space_has_the_octile_length() -> None:
    """In one open room an 8-connected shortest route is the octile distance between the cells."""
    routes = GridRoutes(_floorplan("two_rooms"), RADIUS)
    start, goal = np.array([-15.0, -2.0]), np.array([-4.0, 3.0])
    route = routes.route(start, goal)
    dx, dy = np.abs(route[-1] - route[0])
    octile = max(dx, dy) + (math.sqrt(2) - 1) * min(dx, dy)
    assert _length(route) == pytest.approx(octile, rel=1e-9)
    assert dx > 10 and dy > 4  # x and y differ: a swapped axis gives another length


def _two_room_map(with_door: bool) -> FloorPlan:
    """West 6 x 3 m and east 3 x 2 m, both accessible, a 0.8 m door at y = 1.5 or none."""
    doors = [{"rooms": ["west", "east"], "at": 1.5, "width": 0.8}] if with_door else []
    return FloorPlan(
        MapConfig.model_validate(
            {
                "wall_thickness": 0.3,
                "cell_size": 0.05,
                "rooms": [
                    {"name": "west", "x": [0.0, 6.0], "y": [0.0, 3.0], "accessible": True},
                    {"name": "east", "x": [6.3, 9.3], "y": [0.0, 2.0], "accessible": True},
                ],
                "doors": doors,
            }
        )
    )


def test_unreachable_goal_gives_the_goal_alone() -> None:
    """Documented: ``route`` returns just ``goal`` when no route exists; distances are inf."""
    routes = GridRoutes(_two_room_map(with_door=False), RADIUS)
    west, east = np.array([2.0, 1.5]), np.array([8.0, 1.0])
    goal_cell = routes.nearest_free(east)
    assert routes.centers[goal_cell][0] > 6.3  # the goal's cell is free, in the east room
    route = routes.route(west, east)
    np.testing.assert_array_equal(route, east.reshape(1, 2))
    d = routes.distances_from(west)
    assert np.isinf(d[goal_cell])
    assert np.isfinite(d[routes.nearest_free(np.array([5.0, 2.0]))])  # same room: reachable
    # with the door, the same goal is reachable through it
    through = GridRoutes(_two_room_map(with_door=True), RADIUS).route(west, east)
    assert len(through) > 2 and through[-1][0] > 6.3


def test_no_free_cell_raises() -> None:
    routes = GridRoutes(_floorplan("corridor"), radius=1.5)  # wider than the 2 m corridor
    assert not routes.free.any()
    with pytest.raises(ValueError, match="no grid cell is free"):
        routes.nearest_free(np.array([3.85, -14.0]))


# ---------------------------------------------------------------------------- segment_clear


def test_segment_clear_rejects_walls_and_accepts_open_space() -> None:
    floorplan = _floorplan("hospital")
    # corridor (y in [-1.5, 1.5]) into ward n4 at x = 3: its door is at x = 7.35
    assert not segment_clear(floorplan, np.array([3.0, 0.0]), np.array([3.0, 5.0]), RADIUS)
    assert segment_clear(floorplan, np.array([7.35, 0.0]), np.array([7.35, 5.0]), RADIUS)
    assert segment_clear(floorplan, np.array([-20.0, 0.0]), np.array([20.0, 0.0]), RADIUS)
    # the 1.2 m door is too narrow for a robot of radius 0.7 m
    assert not segment_clear(floorplan, np.array([7.35, 0.0]), np.array([7.35, 5.0]), 0.7)
    # along the corridor, but closer to its wall than the radius
    assert not segment_clear(floorplan, np.array([-20.0, 1.4]), np.array([20.0, 1.4]), RADIUS)


def test_segment_clear_through_a_door() -> None:
    floorplan = _two_room_map(with_door=True)
    west, east = np.array([3.0, 1.5]), np.array([8.0, 1.5])  # through the 0.8 m door at y=1.5
    assert segment_clear(floorplan, west, east, RADIUS)
    assert not segment_clear(floorplan, west - [0, 1.0], east - [0, 1.0], RADIUS)  # wall
    assert not segment_clear(floorplan, west, east, 0.45)  # the door is too narrow
    assert segment_clear(floorplan, np.array([1.0, 1.0]), np.array([5.0, 2.0]), RADIUS)


# ---------------------------------------------------------------------------- PathFollower


def _drive(
    follower: PathFollower, start: FloatArray, speed: float, dt: float, n_steps: int
) -> tuple[list[FloatArray], list[int], list[FloatArray]]:
    """A kinematic point that moves at ``speed`` [m/s] along the follower's commands."""
    position = np.asarray(start, dtype=np.float64)
    positions, remaining, commands = [], [], []
    for _ in range(n_steps):
        command = follower.command(position, dt)
        commands.append(command)
        remaining.append(follower.remaining)
        position = position + speed * dt * command
        positions.append(position)
    return positions, remaining, commands


def test_follower_reaches_the_waypoints_in_order_then_stops() -> None:
    path = np.array([[2.0, 0.0], [2.0, 1.0], [-1.0, 1.5], [-1.0, -2.0]])
    follower = PathFollower(tolerance=0.2)
    follower.set_path(path)
    assert not follower.done and follower.remaining == 4
    positions, remaining, commands = _drive(follower, np.zeros(2), speed=1.0, dt=0.1, n_steps=200)
    assert follower.done and follower.remaining == 0
    assert remaining == sorted(remaining, reverse=True)  # never goes back
    # each waypoint k was reached (within tolerance) before waypoint k+1 was aimed at
    reached = [
        positions[j - 1] for j in range(1, len(remaining)) if remaining[j] < remaining[j - 1]
    ]
    assert len(reached) == 4
    for point, waypoint in zip(reached, path, strict=True):
        assert math.dist(point, waypoint) <= 0.2 + 1e-9
    # unit commands while following, zero once done
    norms = np.hypot(*np.array(commands).T)
    done_at = remaining.index(0)
    np.testing.assert_allclose(norms[:done_at], 1.0, rtol=1e-12)
    np.testing.assert_array_equal(norms[done_at:], 0.0)
    np.testing.assert_array_equal(follower.command(positions[-1], 0.1), np.zeros(2))


def test_follower_skips_a_first_waypoint_at_the_robot() -> None:
    follower = PathFollower(tolerance=0.3)
    follower.set_path(np.array([[0.1, 0.0], [0.0, 3.0]]))
    command = follower.command(np.zeros(2), 0.2)
    assert follower.remaining == 1
    np.testing.assert_allclose(command, [0.0, 1.0])


def test_follower_empty_or_flat_paths() -> None:
    follower = PathFollower()
    assert follower.done  # no path yet
    np.testing.assert_array_equal(follower.command(np.zeros(2), 0.2), np.zeros(2))
    follower.set_path(np.array([4.0, -3.0]))  # one point as (2,)
    assert follower.path.shape == (1, 2) and follower.remaining == 1
    np.testing.assert_allclose(follower.command(np.zeros(2), 0.2), [0.8, -0.6])


def test_follower_is_stuck_after_stuck_time_without_progress() -> None:
    follower = PathFollower(tolerance=0.2, stuck_time=1.0, stuck_progress=0.2)
    follower.set_path(np.array([[5.0, 0.0]]))
    blocked = np.zeros(2)  # a robot pushed against a wall: it never moves
    dt = 0.25
    follower.command(blocked, dt)  # the first call records the distance
    for _ in range(3):
        follower.command(blocked, dt)
        assert not follower.stuck()
    follower.command(blocked, dt)  # 4 x 0.25 s = stuck_time without progress
    assert follower.stuck()
    follower.set_path(np.array([[5.0, 0.0]]))  # a new plan clears it
    assert not follower.stuck()


def test_follower_slow_progress_is_not_stuck() -> None:
    """Closing 0.1 m a step with stuck_progress 0.2 m: progress every other step, never stuck."""
    follower = PathFollower(tolerance=0.2, stuck_time=0.5, stuck_progress=0.2)
    follower.set_path(np.array([[20.0, 0.0]]))
    _, _, _ = _drive(follower, np.zeros(2), speed=0.5, dt=0.2, n_steps=100)
    assert not follower.stuck() and not follower.done
    # while the same follower held still would be stuck within stuck_time
    follower.set_path(np.array([[20.0, 0.0]]))
    for _ in range(5):
        follower.command(np.zeros(2), 0.2)
    assert follower.stuck()


@settings(max_examples=60, deadline=None)
@given(
    path=st.lists(st.tuples(st.floats(-10, 10), st.floats(-10, 10)), min_size=0, max_size=6),
    position=st.tuples(st.floats(-10, 10), st.floats(-10, 10)),
    tolerance=st.floats(0.05, 1.0),
)
def test_follower_commands_are_unit_or_zero(
    path: list[tuple[float, float]], position: tuple[float, float], tolerance: float
) -> None:
    follower = PathFollower(tolerance=tolerance)
    follower.set_path(np.array(path, dtype=np.float64).reshape(-1, 2))
    for _ in range(3):
        command = follower.command(np.array(position), 0.2)
        assert command.shape == (2,) and np.all(np.isfinite(command))
        norm = math.hypot(*command)
        assert norm == pytest.approx(0.0, abs=0.0) or norm == pytest.approx(1.0, rel=1e-12)
        assert (norm == 0.0) == follower.done
