"""Tests of baselines.rrt_star: the entropy-based fixed-depth RRT* of paper III-B.

The map is two_rooms_end (40 x 8 m large room centred on the origin, a 2 x 2 m closed small room at
its right end), non-square, so a swapped x/y fails the directional tests.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import acp_env
from acp_env.belief import entropy_upper_bound
from acp_env.config import SensorConfig
from acp_env.maps import FloorPlan
from acp_env.sensors import RFIDSensor
from baselines.rrt_star import (
    PlanResult,
    RRTStarConfig,
    edges_free,
    near,
    nearest,
    plan,
    point_clearance,
    predicted_entropy,
    sample_points,
    steer,
)

FloatArray = npt.NDArray[np.float64]
RADIUS = 0.3  # [m], two_rooms_end robots
SIGMA = 0.15  # [m]
FINE = 0.005  # [m] spacing of the brute-force clearance checks (a tenth of a raster cell)


@pytest.fixture(scope="module")
def floorplan() -> FloorPlan:
    return FloorPlan(acp_env.load_scenario("two_rooms_end").map)


@pytest.fixture(scope="module")
def sensor(floorplan: FloorPlan) -> RFIDSensor:
    return RFIDSensor(acp_env.load_scenario("two_rooms_end").sensor, floorplan)


def uniform_large_room(rng: np.random.Generator, n: int) -> FloatArray:
    return np.column_stack([rng.uniform(-20.0, 20.0, n), rng.uniform(-4.0, 4.0, n)])


def patch(
    rng: np.random.Generator, n: int, x: tuple[float, float], y: tuple[float, float]
) -> FloatArray:
    return np.column_stack([rng.uniform(*x, n), rng.uniform(*y, n)])


def segment_points(a: FloatArray, b: FloatArray, spacing: float = FINE) -> FloatArray:
    n = max(math.ceil(math.dist(a, b) / spacing), 1) + 1
    return a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)


def root_path(result: PlanResult, k: int) -> list[int]:
    """Node indices root → k."""
    out = [k]
    while result.parents[out[-1]] >= 0:
        out.append(int(result.parents[out[-1]]))
    return out[::-1]


def assert_tree_collision_free(result: PlanResult, floorplan: FloorPlan, radius: float) -> None:
    """Every non-root node and every point of every edge keeps ``radius``; near a root in the
    margin the edge may not go deeper into it than the root is."""
    root = result.nodes[0]
    root_clear = float(floorplan.clearance_at(root[None])[0])
    assert np.all(floorplan.clearance_at(result.nodes[1:]) >= radius)
    for k in range(1, len(result.nodes)):
        a, b = result.nodes[result.parents[k]], result.nodes[k]
        pts = segment_points(a, b)
        clear = floorplan.clearance_at(pts)
        need = np.full(len(pts), radius)
        if result.parents[k] == 0 and root_clear < radius:
            need[np.hypot(*(pts - root).T) < radius] = root_clear
        assert np.all(clear >= need), f"edge {result.parents[k]} -> {k} clips an obstacle"


def assert_tree_shape(result: PlanResult, horizon: int) -> None:
    n = len(result.nodes)
    assert result.parents[0] == -1 and result.depths[0] == 0
    assert np.all(result.parents[1:] >= 0) and np.all(result.parents[1:] < n)
    assert np.array_equal(result.depths[1:], result.depths[result.parents[1:]] + 1)
    assert result.depths.max() <= horizon
    assert len(result.path) - 1 <= horizon
    assert np.array_equal(result.path, result.nodes[result.path_indices])
    assert result.path_indices[0] == 0
    assert np.array_equal(result.path_indices, root_path(result, int(result.path_indices[-1])))


def from_scratch(
    result: PlanResult, positions: FloatArray, weights: FloatArray, sensor: RFIDSensor, sigma: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Costs, accumulated costs and depths of every node recomputed along its root path."""
    n = len(result.nodes)
    log_lik = np.zeros((n, len(positions)))  # each node's own negative-reading log-likelihood
    for k in range(1, n):
        idx, values, rest = sensor.log_likelihood(result.nodes[k], positions, False)
        log_lik[k] = rest
        log_lik[k, idx] = values
    costs, acc, depths = np.zeros(n), np.zeros(n), np.zeros(n)
    for k in range(n):
        path = root_path(result, k)
        log_w = np.log(weights) + log_lik[path[1:]].sum(axis=0)
        costs[k] = entropy_upper_bound(np.exp(log_w - log_w.max()), sigma)
        depths[k] = len(path) - 1
    for k in range(n):
        acc[k] = costs[root_path(result, k)[1:]].sum()
    return costs, acc, depths


# ---------------------------------------------------------------------------- helpers


def sample_points_with_choice(
    floorplan: FloorPlan,
    n: int,
    rng: np.random.Generator,
    positions: FloatArray,
    probabilities: FloatArray,
    bias: float,
    jitter: float,
) -> FloatArray:
    """The samples as first written: one generator call per quantity, ``choice`` with ``p``."""
    u = rng.random(n)
    points = floorplan.sample_free(n, rng, accessible_only=True)
    if len(positions) and bias > 0:
        picks = rng.choice(len(positions), size=n, p=probabilities)
        offsets = rng.normal(0.0, jitter, size=(n, 2))
        biased = u < bias
        points[biased] = positions[picks[biased]] + offsets[biased]
    return points


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(0, 130),
    n_particles=st.sampled_from([0, 1, 5, 300]),
    bias=st.sampled_from([0.0, 0.3, 1.0]),
)
def test_sample_points_draw_what_one_call_per_quantity_draws(
    floorplan: FloorPlan, seed: int, n: int, n_particles: int, bias: float
) -> None:
    data = np.random.default_rng(seed + 1)
    positions = uniform_large_room(data, n_particles)
    weights = data.random(n_particles) ** 4
    probabilities = weights / weights.sum() if n_particles else weights
    old, new = np.random.default_rng(seed), np.random.default_rng(seed)
    expected = sample_points_with_choice(floorplan, n, old, positions, probabilities, bias, 0.2)
    got = sample_points(floorplan, n, new, positions, probabilities, bias, 0.2)
    np.testing.assert_array_equal(got, expected)
    assert new.random() == old.random()  # the same number of draws


def test_steer_clips_to_step_and_keeps_direction() -> None:
    a, b = np.array([1.0, -2.0]), np.array([4.0, 2.0])  # 5 m apart
    x = steer(a, b, 1.0)
    assert math.dist(a, x) == pytest.approx(1.0)
    assert np.allclose((x - a) / 1.0, (b - a) / 5.0)
    assert np.array_equal(steer(a, b, 6.0), b)


def test_nearest_respects_the_mask_and_breaks_ties_low() -> None:
    nodes = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 2.0], [0.0, 1.0]])
    point = np.array([1.0, 1.0])
    assert nearest(nodes, point, np.array([True, True, True, True])) == 3
    assert nearest(nodes, point, np.array([True, True, True, False])) == 0  # 0, 1, 2 tie
    assert nearest(nodes, point, np.zeros(4, dtype=bool)) == -1


def test_near_returns_sorted_indices_within_the_radius() -> None:
    nodes = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    assert near(nodes, np.array([0.0, 0.0]), 1.0).tolist() == [0, 2]
    assert near(nodes, np.array([0.0, 0.0]), math.sqrt(2.0)).tolist() == [0, 2, 3]


def test_point_clearance_matches_the_raster_lookup(floorplan: FloorPlan) -> None:
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(-25.0, 25.0, 500), rng.uniform(-6.0, 6.0, 500)])
    expected = floorplan.clearance_at(pts)
    assert [point_clearance(floorplan, p) for p in pts] == expected.tolist()


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-19.9, 19.9), st.floats(-3.9, 3.9), st.floats(0.0, 2 * math.pi), st.floats(0.01, 3.0)
)
def test_edges_free_agrees_with_brute_force(
    floorplan: FloorPlan, x: float, y: float, heading: float, length: float
) -> None:
    a = np.array([x, y])
    b = np.clip(
        a + length * np.array([math.cos(heading), math.sin(heading)]), [-19.9, -3.9], [19.9, 3.9]
    )
    ca, cb = point_clearance(floorplan, a), point_clearance(floorplan, b)
    if ca < RADIUS:  # only the root may start in the margin; its escape rule is tested below
        return
    free = edges_free(floorplan, a[None], b[None], RADIUS, 0.025, np.array([ca]), np.array([cb]))[0]
    fine = bool(np.all(floorplan.clearance_at(segment_points(a, b)) >= RADIUS))
    assert free == fine


def test_edges_free_lets_a_root_in_the_margin_escape_but_not_dive(floorplan: FloorPlan) -> None:
    root = np.array([-19.8, 0.0])  # 0.2 m from the left wall: inside the 0.3 m margin
    c0 = point_clearance(floorplan, root)
    assert c0 < RADIUS
    away, along, into = np.array([-18.8, 0.0]), np.array([-19.8, 1.0]), np.array([-19.9, 0.0])
    ends = np.array([away, along, into])
    cl = np.array([point_clearance(floorplan, p) for p in ends])
    free = edges_free(
        floorplan, np.repeat(root[None], 3, axis=0), ends, RADIUS, 0.025, np.full(3, c0), cl
    )
    assert free.tolist() == [True, False, False]


# ---------------------------------------------------------------------------- the planner


@pytest.mark.parametrize("seed", range(4))
def test_tree_and_path_are_collision_free_and_within_the_horizon(
    floorplan: FloorPlan, sensor: RFIDSensor, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    pos = uniform_large_room(rng, 500)
    start = np.array([rng.uniform(-19.0, 19.0), rng.uniform(-3.5, 3.5)])
    cfg = RRTStarConfig(horizon=6, n_iterations=200)
    result = plan(start, pos, np.ones(500), floorplan, sensor, SIGMA, RADIUS, cfg, rng)
    assert np.array_equal(result.path[0], start)
    assert_tree_shape(result, cfg.horizon)
    assert_tree_collision_free(result, floorplan, RADIUS)
    assert result.depths.max() == cfg.horizon  # 200 samples reach 6 steps in this room


@settings(max_examples=20, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.floats(-19.5, 19.5),
    st.floats(-3.5, 3.5),
    st.integers(1, 8),
    st.floats(0.3, 2.0),
)
def test_any_plan_is_collision_free_and_depth_limited(
    floorplan: FloorPlan,
    sensor: RFIDSensor,
    seed: int,
    x: float,
    y: float,
    horizon: int,
    step: float,
) -> None:
    rng = np.random.default_rng(seed)
    pos = patch(rng, 100, (x - 3.0, x + 3.0), (-4.0, 4.0))
    cfg = RRTStarConfig(horizon=horizon, step=step, n_iterations=60)
    result = plan(
        np.array([x, y]), pos, rng.random(100), floorplan, sensor, SIGMA, RADIUS, cfg, rng
    )
    assert_tree_shape(result, horizon)
    assert_tree_collision_free(result, floorplan, RADIUS)
    assert np.all(np.isfinite(result.costs)) and np.all(np.isfinite(result.accumulated))


def test_path_heads_for_a_far_particle_patch(floorplan: FloorPlan, sensor: RFIDSensor) -> None:
    rng = np.random.default_rng(1)
    pos = patch(rng, 300, (17.5, 19.5), (-1.0, 1.0))  # far right end of the large room
    centre = np.array([18.5, 0.0])
    start = np.array([-18.0, 0.0])
    cfg = RRTStarConfig(horizon=30, step=1.5, n_iterations=300)  # 30 · 1.5 m > 36.5 m away
    for seed in range(2):
        result = plan(
            start,
            pos,
            np.ones(300),
            floorplan,
            sensor,
            SIGMA,
            RADIUS,
            cfg,
            np.random.default_rng(seed),
        )
        assert math.dist(result.path[-1], centre) < math.dist(start, centre) - 30.0
        assert result.costs[result.path_indices[-1]] < result.costs[0]  # it reads the patch


@pytest.mark.parametrize(
    ("start", "box", "axis", "sign"),
    [
        ((0.0, 0.0), ((5.0, 7.0), (-1.0, 1.0)), 0, 1.0),  # patch to the right
        ((0.0, 0.0), ((-7.0, -5.0), (-1.0, 1.0)), 0, -1.0),  # to the left
        ((0.0, -3.0), ((-1.0, 1.0), (2.5, 3.5)), 1, 1.0),  # up: only 8 m of room that way
    ],
)
def test_path_goes_through_the_particles_rather_than_away(
    floorplan: FloorPlan,
    sensor: RFIDSensor,
    start: tuple[float, float],
    box: tuple[tuple[float, float], tuple[float, float]],
    axis: int,
    sign: float,
) -> None:
    rng = np.random.default_rng(3)
    pos = patch(rng, 200, *box)
    cfg = RRTStarConfig(horizon=8, step=1.0, n_iterations=300)
    result = plan(np.array(start), pos, np.ones(200), floorplan, sensor, SIGMA, RADIUS, cfg, rng)
    moved = result.path[-1] - np.array(start)
    assert sign * moved[axis] > 3.0
    centre = np.array([np.mean(box[0]), np.mean(box[1])])
    assert np.min(np.hypot(*(result.path - centre).T)) < sensor.max_range


def test_same_seed_same_tree_bit_for_bit(floorplan: FloorPlan, sensor: RFIDSensor) -> None:
    pos = uniform_large_room(np.random.default_rng(5), 800)
    w = np.random.default_rng(6).random(800)
    cfg = RRTStarConfig(horizon=10, n_iterations=150)
    start = np.array([-5.0, 1.0])
    a = plan(start, pos, w, floorplan, sensor, SIGMA, RADIUS, cfg, np.random.default_rng(7))
    b = plan(start, pos, w, floorplan, sensor, SIGMA, RADIUS, cfg, np.random.default_rng(7))
    c = plan(start, pos, w, floorplan, sensor, SIGMA, RADIUS, cfg, np.random.default_rng(8))
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y)
    assert not np.array_equal(a.nodes[1:5], c.nodes[1:5])


def test_fewer_iterations_build_the_same_tree_so_far(
    floorplan: FloorPlan, sensor: RFIDSensor
) -> None:
    pos = uniform_large_room(np.random.default_rng(0), 500)
    start = np.array([0.0, 0.0])
    runs = [
        plan(
            start,
            pos,
            np.ones(500),
            floorplan,
            sensor,
            SIGMA,
            RADIUS,
            RRTStarConfig(horizon=10, n_iterations=k),
            np.random.default_rng(2),
        )
        for k in (70, 150)
    ]
    short, long = runs
    assert np.array_equal(short.nodes, long.nodes[: len(short.nodes)])


@pytest.mark.parametrize(("fn", "fp"), [(0.0, 0.0), (0.05, 0.005)])
def test_stored_costs_match_a_from_scratch_recomputation_after_every_rewire(
    floorplan: FloorPlan, fn: float, fp: float
) -> None:
    sensor = RFIDSensor(SensorConfig(fn=fn, fp=fp), floorplan)
    rng = np.random.default_rng(11)
    pos = patch(rng, 300, (-4.0, 4.0), (-3.0, 3.0))
    w = rng.random(300) + 0.1
    start = np.array([-1.0, 0.5])
    seen_rewires, moved_subtree = 0, False
    previous: PlanResult | None = None
    for k in range(1, 151):  # the tree after k iterations, i.e. after every rewire
        cfg = RRTStarConfig(horizon=20, step=0.8, n_iterations=k)
        result = plan(
            start, pos, w, floorplan, sensor, SIGMA, RADIUS, cfg, np.random.default_rng(4)
        )
        if previous is not None and result.n_rewires > previous.n_rewires:
            seen_rewires += 1
            costs, acc, depths = from_scratch(result, pos, w, sensor, SIGMA)
            np.testing.assert_allclose(result.costs, costs, rtol=0, atol=1e-9)
            np.testing.assert_allclose(result.accumulated, acc, rtol=0, atol=1e-9)
            assert np.array_equal(result.depths, depths)
            old = len(previous.nodes)
            changed = np.flatnonzero(result.parents[:old] != previous.parents)
            moved_subtree |= any(np.any(result.parents == q) for q in changed)
        previous = result
    assert seen_rewires >= 10
    assert moved_subtree  # some rewire moved a node with children: a real subtree recompute


@pytest.mark.parametrize(("seed", "horizon"), [(1, 3), (2, 4), (5, 6), (27, 4)])
def test_rewires_never_push_a_subtree_past_the_horizon(
    floorplan: FloorPlan, sensor: RFIDSensor, seed: int, horizon: int
) -> None:
    # Growth prefers the route that has gained more information, often a deeper one, so
    # rewiring keeps trying to move subtrees down; without the depth check of rewire() each of
    # these cases ends with a node at depth horizon + 1 (and most seeds do).
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 30))
    pos = patch(rng, n, (-3.0, 3.0), (-3.0, 3.0))
    w = rng.random(n)
    cfg = RRTStarConfig(horizon=horizon, step=1.0, n_iterations=150)
    result = plan(
        np.zeros(2), pos, w, floorplan, sensor, SIGMA, RADIUS, cfg, np.random.default_rng(seed)
    )
    assert_tree_shape(result, horizon)
    costs, acc, _ = from_scratch(result, pos, w, sensor, SIGMA)
    np.testing.assert_allclose(result.costs, costs, rtol=0, atol=1e-9)
    np.testing.assert_allclose(result.accumulated, acc, rtol=0, atol=1e-9)


def test_node_cost_is_eq2_after_negative_readings_along_the_path(
    floorplan: FloorPlan, sensor: RFIDSensor
) -> None:
    rng = np.random.default_rng(2)
    pos = patch(rng, 150, (-2.0, 2.0), (-2.0, 2.0))
    w = rng.random(150)
    cfg = RRTStarConfig(horizon=5, step=0.7, n_iterations=80)
    result = plan(np.array([-1.5, 0.0]), pos, w, floorplan, sensor, SIGMA, RADIUS, cfg, rng)
    assert result.costs[0] == pytest.approx(entropy_upper_bound(w, SIGMA), abs=1e-12)
    k = int(result.path_indices[-1])
    path = root_path(result, k)
    assert len(path) >= 4
    by_hand = w.copy()
    for node in path[1:]:  # no false positives: P(z = False | x) = 1 − P(z = True | x)
        by_hand *= 1.0 - sensor.detection_probability(result.nodes[node], pos)
    assert result.costs[k] == pytest.approx(entropy_upper_bound(by_hand, SIGMA), abs=1e-9)
    assert result.costs[k] < result.costs[0] - 0.05  # the readings did clear something
    assert result.accumulated[k] == pytest.approx(result.costs[path[1:]].sum(), abs=1e-9)
    assert result.costs[k] == pytest.approx(
        predicted_entropy(result.nodes[path[1:]], pos, w, sensor, SIGMA), abs=1e-9
    )


def test_path_is_the_least_accumulated_cost_among_the_deepest_nodes(
    floorplan: FloorPlan, sensor: RFIDSensor
) -> None:
    rng = np.random.default_rng(9)
    pos = uniform_large_room(rng, 1000)
    result = plan(
        np.array([2.0, -1.0]),
        pos,
        np.ones(1000),
        floorplan,
        sensor,
        SIGMA,
        RADIUS,
        RRTStarConfig(horizon=7, n_iterations=200),
        rng,
    )
    deepest = np.flatnonzero(result.depths == result.depths.max())
    leaf = int(result.path_indices[-1])
    assert leaf in deepest
    assert result.accumulated[leaf] == result.accumulated[deepest].min()


def test_weights_need_not_be_normalised(floorplan: FloorPlan, sensor: RFIDSensor) -> None:
    rng = np.random.default_rng(4)
    pos = uniform_large_room(rng, 400)
    w = rng.random(400)
    cfg = RRTStarConfig(horizon=6, n_iterations=100)
    a, b = (
        plan(
            np.zeros(2),
            pos,
            scale * w,
            floorplan,
            sensor,
            SIGMA,
            RADIUS,
            cfg,
            np.random.default_rng(0),
        )
        for scale in (1.0, 8.0)  # a power of two: the normalised weights are bit-identical
    )
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y)


def test_predicted_entropy_without_waypoints_is_eq2(sensor: RFIDSensor) -> None:
    w = np.random.default_rng(0).random(50)
    pos = np.zeros((50, 2))
    assert predicted_entropy(np.zeros((0, 2)), pos, w, sensor, SIGMA) == pytest.approx(
        entropy_upper_bound(w, SIGMA), abs=1e-12
    )


@pytest.mark.parametrize("weights", ["none", "zero"])
def test_no_particle_mass_gives_an_exploration_path(
    floorplan: FloorPlan, sensor: RFIDSensor, weights: str
) -> None:
    pos = (
        np.zeros((0, 2)) if weights == "none" else uniform_large_room(np.random.default_rng(0), 50)
    )
    w = np.zeros(len(pos))
    start = np.array([-10.0, 0.0])
    cfg = RRTStarConfig(horizon=5, n_iterations=150)
    result = plan(start, pos, w, floorplan, sensor, SIGMA, RADIUS, cfg, np.random.default_rng(0))
    assert_tree_shape(result, 5)
    assert len(result.path) == 6
    assert np.all(result.costs == 0.0) and np.all(result.accumulated == 0.0)
    deepest = result.nodes[result.depths == 5]
    assert math.dist(result.path[-1], start) == np.hypot(*(deepest - start).T).max()


@pytest.mark.parametrize("start", [(-19.85, 0.0), (0.0, 3.8), (-20.1, 0.0)])
def test_a_start_inside_the_margin_is_the_root_and_does_not_crash(
    floorplan: FloorPlan, sensor: RFIDSensor, start: tuple[float, float]
) -> None:
    xy = np.array(start)
    assert point_clearance(floorplan, xy) < RADIUS
    pos = uniform_large_room(np.random.default_rng(1), 300)
    result = plan(
        xy,
        pos,
        np.ones(300),
        floorplan,
        sensor,
        SIGMA,
        RADIUS,
        RRTStarConfig(horizon=4, n_iterations=150),
        np.random.default_rng(1),
    )
    assert np.array_equal(result.path[0], xy)
    assert_tree_shape(result, 4)
    if point_clearance(floorplan, xy) > 0:  # inside the wall itself nothing can be promised
        assert len(result.path) > 1
        assert_tree_collision_free(result, floorplan, RADIUS)


def test_a_certain_detection_does_not_collapse_the_weights(floorplan: FloorPlan) -> None:
    sharp = RFIDSensor(SensorConfig(r50=1.0, spread=0.01, max_range=1.2), floorplan)
    assert sharp.detection_probability(np.zeros(2), np.zeros((1, 2)))[0] == 1.0
    pos = patch(np.random.default_rng(0), 40, (-0.3, 0.3), (-0.3, 0.3))
    result = plan(
        np.array([-1.0, 0.0]),
        pos,
        np.ones(40),
        floorplan,
        sharp,
        SIGMA,
        RADIUS,
        RRTStarConfig(horizon=5, step=0.5, n_iterations=100),
        np.random.default_rng(0),
    )
    assert np.all(np.isfinite(result.costs)) and np.all(np.isfinite(result.accumulated))


# ---------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"horizon": 0}, "horizon must be >= 1"),
        ({"horizon": -3}, "horizon must be >= 1"),
        ({"horizon": 2.5}, "horizon must be an int"),
        ({"step": 0.0}, "step must be a finite float > 0"),
        ({"step": math.nan}, "step must be a finite float > 0"),
        ({"near_radius": 0.5}, "near_radius must be finite and >= step"),
        ({"n_iterations": 0}, "n_iterations must be >= 1"),
        ({"particle_bias": 1.5}, "particle_bias must be in"),
        ({"particle_jitter": -1.0}, "particle_jitter must be finite and >= 0"),
        ({"edge_check_spacing": 0.0}, "edge_check_spacing must be finite and > 0"),
    ],
)
def test_bad_config_is_rejected_with_the_field_named(change: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        RRTStarConfig(**change)


def test_config_is_frozen_and_has_the_documented_defaults() -> None:
    cfg = RRTStarConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.horizon = 3  # type: ignore[misc]
    assert (cfg.horizon, cfg.step, cfg.n_iterations, cfg.radius_near) == (20, 1.0, 300, 1.5)
    assert dataclasses.replace(cfg, step=2.0).radius_near == 3.0


@pytest.mark.parametrize(
    ("argument", "value", "message"),
    [
        ("start_xy", np.array([math.nan, 0.0]), "start_xy must be a finite"),
        ("start_xy", np.zeros(3), "start_xy must be a finite"),
        (
            "particle_positions",
            np.array([[0.0, math.nan]] * 3),
            "particle_positions must be finite",
        ),
        ("particle_positions", np.zeros((3, 3)), r"particle_positions must be \(N, 2\)"),
        ("particle_weights", np.array([1.0, math.nan, 1.0]), "particle_weights must be finite"),
        (
            "particle_weights",
            np.array([1.0, -1.0, 1.0]),
            "particle_weights must be finite and >= 0",
        ),
        ("particle_weights", np.ones(4), r"particle_weights must be \(3,\)"),
        ("sigma", math.nan, "sigma must be a finite float > 0"),
        ("sigma", 0.0, "sigma must be a finite float > 0"),
        ("radius", -0.1, "radius must be a finite float >= 0"),
    ],
)
def test_bad_input_is_rejected_with_the_argument_named(
    floorplan: FloorPlan, sensor: RFIDSensor, argument: str, value: object, message: str
) -> None:
    kwargs: dict[str, object] = {
        "start_xy": np.zeros(2),
        "particle_positions": np.zeros((3, 2)),
        "particle_weights": np.ones(3),
        "floorplan": floorplan,
        "sensor": sensor,
        "sigma": SIGMA,
        "radius": RADIUS,
        "config": RRTStarConfig(n_iterations=5),
        "rng": np.random.default_rng(0),
    }
    kwargs[argument] = value
    with pytest.raises(ValueError, match=message):
        plan(**kwargs)  # type: ignore[arg-type]
