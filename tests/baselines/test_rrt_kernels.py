"""The compiled RRT* growth loop (baselines._kernels.rrt) against the numpy reference.

Both backends must grow the same tree from the same generator state: the same nodes (bit for
bit), parents, depths, rewires and path, costs and keys to 1e-12 (``log``/``exp`` are the C
library's in the kernel, numpy's SIMD versions in the reference), and the generator left in the
same state. Whole PF-DWAA / PF-noDWAA episodes give the same metrics under both backends.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import acp_env
import baselines
from acp_env.backend import numba_available, use_backend
from acp_env.config import SensorConfig
from acp_env.maps import FloorPlan
from acp_env.rollout import run_episode
from acp_env.sensors import RFIDSensor
from baselines.policies import PLANNER_PROFILES
from baselines.rrt_star import NodeCost, PlanResult, RRTStarConfig, plan, point_clearance

pytestmark = pytest.mark.skipif(not numba_available(), reason="numba is not available")

FloatArray = npt.NDArray[np.float64]
SIGMA = 0.15  # [m]


@pytest.fixture(scope="module")
def floorplan() -> FloorPlan:
    return FloorPlan(acp_env.load_scenario("two_rooms").map)


def both(
    start: FloatArray,
    pos: FloatArray,
    w: FloatArray,
    floorplan: FloorPlan,
    sensor: RFIDSensor,
    radius: float,
    config: RRTStarConfig,
    seed: int,
) -> tuple[PlanResult, PlanResult]:
    """The plan of each backend from the same seed; also checks the generators end equal."""
    results, after = [], []
    for backend in ("numpy", "numba"):
        rng = np.random.default_rng(seed)
        with use_backend(backend):
            results.append(plan(start, pos, w, floorplan, sensor, SIGMA, radius, config, rng))
        after.append(rng.bit_generator.state)
    assert after[0] == after[1], "the backends consumed the generator differently"
    return results[0], results[1]


def assert_same_tree(ref: PlanResult, got: PlanResult) -> None:
    np.testing.assert_array_equal(got.nodes, ref.nodes)
    np.testing.assert_array_equal(got.parents, ref.parents)
    np.testing.assert_array_equal(got.depths, ref.depths)
    np.testing.assert_array_equal(got.path_indices, ref.path_indices)
    np.testing.assert_array_equal(got.path, ref.path)
    assert got.n_rewires == ref.n_rewires
    # 1e-12 relative, scaled by the conditioning of the weights' update: each of the d negative
    # readings along a node's path may lower a log-weight by up to |log 1e-6| ≈ 14 nats, and the
    # entropy is the small difference of the log mass and the mean log-weight, both that large;
    # accumulated costs and keys sum up to d of them.
    d = ref.depths.astype(np.float64)
    for name in ("costs", "accumulated", "keys"):
        want, have = getattr(ref, name), getattr(got, name)
        tol = 1e-12 * (1.0 + np.abs(want)) * (1.0 + 14.0 * d * d)
        bad = np.flatnonzero(~(np.abs(have - want) <= tol))
        assert not len(bad), f"{name} differ at {bad}: {have[bad]} vs {want[bad]}"


def particles(
    rng: np.random.Generator, n: int, kind: str, floorplan: FloorPlan
) -> tuple[FloatArray, FloatArray]:
    """Particles of one of several shapes: over the whole map, a dense patch, a few; always at
    least 3: with a single particle every entropy is 0 and keys tie up to rounding, which
    the two backends' ``log`` breaks differently (a known limit, in BENCHMARKS.md)."""
    n = max(n, 3)
    if kind == "map":
        pos = floorplan.sample_free(n, rng)
    elif kind == "patch":
        pos = rng.uniform(-1.5, 1.5, (n, 2)) + floorplan.sample_free(1, rng, True)[0]
    else:
        pos = floorplan.sample_free(max(n // 50, 3), rng)
    w = rng.random(len(pos)) ** 2
    if kind == "map" and n > 10:
        w[rng.random(len(pos)) < 0.2] = 0.0  # particles the allocation gave away
    return pos, w


configs = st.fixed_dictionaries(
    {
        "horizon": st.integers(1, 25),
        "step": st.sampled_from([0.5, 1.0]),
        "n_iterations": st.integers(1, 200),
        "particle_bias": st.sampled_from([0.0, 0.5, 1.0]),
        "particle_jitter": st.sampled_from([0.0, 0.5]),
        "node_cost": st.sampled_from([None, NodeCost(), NodeCost(10.0, 0.0, 0.05)]),
        "path_rule": st.sampled_from(["deepest", "least_cost"]),
        "horizon_rule": st.sampled_from(["depth_cap", "min_length"]),
    }
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**31),
    n=st.integers(0, 1000),
    kind=st.sampled_from(["map", "patch", "few"]),
    change=configs,
    occlusion=st.booleans(),
    rates=st.sampled_from([(0.0, 0.0), (0.05, 0.005), (0.3, 0.1)]),
    radius=st.sampled_from([0.0, 0.3, 0.6]),
)
def test_same_tree_as_the_reference(
    floorplan: FloorPlan,
    seed: int,
    n: int,
    kind: str,
    change: dict[str, Any],
    occlusion: bool,
    rates: tuple[float, float],
    radius: float,
) -> None:
    rng = np.random.default_rng(seed)
    pos, w = particles(rng, n, kind, floorplan)
    sensor = RFIDSensor(SensorConfig(fn=rates[0], fp=rates[1], occlusion=occlusion), floorplan)
    start = floorplan.sample_free(1, rng, accessible_only=True)[0]
    config = RRTStarConfig(near_radius=1.5 * change["step"], **change)
    assert_same_tree(*both(start, pos, w, floorplan, sensor, radius, config, seed))


@pytest.mark.parametrize("profile", sorted(PLANNER_PROFILES))
@pytest.mark.parametrize("seed", range(6))
def test_the_profiles_trees_are_the_references(
    floorplan: FloorPlan, profile: str, seed: int
) -> None:
    """The shipped profiles at the paper's K = 20 on two_rooms' own sensor (occlusion on)."""
    rng = np.random.default_rng(seed)
    sensor = RFIDSensor(acp_env.load_scenario("two_rooms").sensor, floorplan)
    pos, w = particles(rng, 1000, "map", floorplan)
    start = floorplan.sample_free(1, rng, accessible_only=True)[0]
    config = dataclasses.replace(PLANNER_PROFILES[profile].tree, horizon=20)
    assert_same_tree(*both(start, pos, w, floorplan, sensor, 0.3, config, seed))


def test_a_start_in_the_margin_and_readings_beyond_the_buffer(floorplan: FloorPlan) -> None:
    """A root inside the obstacle margin (the escape rule of edges_free) and a dense patch whose
    readings overflow the initial reading buffers (1 + 16 slots per node): the kernel asks for
    more room and resumes the same iteration."""
    rng = np.random.default_rng(3)
    sensor = RFIDSensor(SensorConfig(max_range=2.0, r50=1.0), floorplan)
    room = floorplan.free_rects[0]
    start = np.array([room.x0 + 0.1, 0.5 * (room.y0 + room.y1)])  # 0.1 m from a wall
    assert point_clearance(floorplan, start) < 0.3
    pos = start + rng.uniform(-1.5, 1.5, (3000, 2))
    w = rng.random(len(pos))
    config = RRTStarConfig(horizon=10, step=0.5, n_iterations=80)
    ref, got = both(start, pos, w, floorplan, sensor, 0.3, config, 5)
    assert_same_tree(ref, got)
    in_range = [len(sensor.in_range(node, pos)[0]) for node in ref.nodes[1:]]
    assert sum(in_range) > 1 + 16 * (config.n_iterations + 1)  # the buffers did overflow


def test_a_certain_detection_and_no_particle_mass(floorplan: FloorPlan) -> None:
    """The likelihood floor (a detection probability of 1) and zero weights (exploration)."""
    sensor = RFIDSensor(SensorConfig(r50=1.0, spread=0.01, max_range=1.2), floorplan)
    assert sensor.detection_probability(np.zeros(2), np.zeros((1, 2)))[0] == 1.0
    rng = np.random.default_rng(0)
    start = floorplan.sample_free(1, rng, True)[0]
    pos = start + rng.uniform(-1.0, 1.0, (200, 2))
    config = RRTStarConfig(horizon=6, n_iterations=120)
    assert_same_tree(*both(start, pos, rng.random(200), floorplan, sensor, 0.3, config, 1))
    assert_same_tree(*both(start, pos, np.zeros(200), floorplan, sensor, 0.3, config, 1))
    assert_same_tree(*both(start, pos[:0], np.zeros(0), floorplan, sensor, 0.3, config, 1))


@settings(max_examples=300, deadline=None)
@given(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.floats(allow_nan=True, allow_infinity=True, width=64),
)
def test_py_norm_is_cpythons_hypot(dx: float, dy: float) -> None:
    from baselines._kernels.rrt import _py_norm

    got, want = _py_norm(dx, dy), math.hypot(dx, dy)
    assert (math.isnan(got) and math.isnan(want)) or got == want


def test_py_norm_on_many_ordinary_and_subnormal_values() -> None:
    from baselines._kernels.rrt import _py_norm

    rng = np.random.default_rng(0)
    scale = rng.choice([1e-310, 1e-5, 1.0, 1e3, 1e300], (20000, 1))
    for dx, dy in rng.uniform(-3.0, 3.0, (20000, 2)) * scale:
        assert _py_norm(dx, dy) == math.hypot(dx, dy)


@pytest.mark.parametrize("n", [0, 1, 7, 8, 9, 127, 128, 129, 300, 1031, 4099])
def test_pairwise_sum_is_numpys_row_sum(n: int) -> None:
    from baselines._kernels.rrt import _pairwise_sum

    rows = np.random.default_rng(n).normal(size=(3, n)) * 10.0 ** np.arange(-3, 3, 2)[:, None]
    for row, want in zip(rows, rows.sum(axis=1), strict=True):
        assert _pairwise_sum(np.ascontiguousarray(row), n) == want


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    seed=st.integers(0, 2**32 - 1),
    n_particles=st.sampled_from([1, 7, 400]),
    bias=st.sampled_from([0.0, 0.25, 1.0]),
    massless=st.booleans(),
)
def test_block_samples_are_sample_points(
    floorplan: FloorPlan, seed: int, n_particles: int, bias: float, massless: bool
) -> None:
    from baselines import rrt_star
    from baselines._kernels import rrt

    data = np.random.default_rng(seed + 1)
    pos = floorplan.sample_free(n_particles, data)
    w = np.zeros(n_particles) if massless else data.random(n_particles) ** 3
    sensor = RFIDSensor(SensorConfig(), floorplan)
    config = dataclasses.replace(PLANNER_PROFILES["authors"].tree, particle_bias=bias)
    problem = rrt_star._problem(pos[0], pos, w, floorplan, sensor, SIGMA, 0.3, config)
    ref, got = np.random.default_rng(seed), np.random.default_rng(seed)
    for _ in range(3):  # blocks in a row: the generator must stay in step
        np.testing.assert_array_equal(
            rrt_star._draw_samples_compiled(rrt, problem, got), rrt_star._draw_samples(problem, ref)
        )
    assert got.bit_generator.state == ref.bit_generator.state


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 300))
def test_path_sums_are_the_references(seed: int, n: int) -> None:
    """On trees whose parents may come after their children (as after rewiring)."""
    from baselines import rrt_star
    from baselines._kernels import rrt

    rng = np.random.default_rng(seed)
    grown_parents = np.array([-1] + [int(rng.integers(k)) for k in range(1, n)], dtype=np.int64)
    label = np.concatenate([[0], 1 + rng.permutation(n - 1)])  # the root stays node 0
    parents = np.full(n, -1, dtype=np.int64)
    parents[label[1:]] = label[grown_parents[1:]]
    depths = np.zeros(n, dtype=np.int64)
    for k in range(1, n):  # grown order: a parent's depth is known before its child's
        depths[label[k]] = depths[label[grown_parents[k]]] + 1
    costs = rng.normal(size=n) * 10.0 ** rng.integers(-3, 3, n)
    np.testing.assert_array_equal(
        rrt.path_sums(parents, depths, costs), rrt_star._path_sums(parents, depths, costs)
    )


def _episode_metrics(method: str, profile: str, backend: str) -> dict[str, Any]:
    overrides = {"episode.max_time": 12.0, "filter.n_particles": 400}
    with use_backend(backend):
        env = acp_env.parallel_env("two_rooms", overrides=overrides)
        policy = baselines.make_policy(method, env, horizon=10, seed=3, profile=profile)
        result = run_episode(env, policy, seed=3)
    return {k: v for k, v in result.metrics.items() if "plan_ms" not in k and "wall" not in k}


@pytest.mark.parametrize(
    ("method", "profile"), [("pf_dwaa", "authors"), ("pf_nodwaa", "authors"), ("pf_dwaa", "acp")]
)
def test_whole_episodes_are_the_same_under_both_backends(method: str, profile: str) -> None:
    ref = _episode_metrics(method, profile, "numpy")
    got = _episode_metrics(method, profile, "numba")
    assert got == ref


def test_the_registered_warm_up_compiles_every_planner_kernel() -> None:
    """``acp_env.backend.warmup`` runs the ``acp_env.warmups`` entry point of baselines, which
    compiles every public kernel of baselines._kernels (the env package knows nothing of it)."""
    from importlib.metadata import entry_points

    from acp_env import backend
    from baselines._kernels import allocation, rrt

    assert "baselines" in {ep.name for ep in entry_points(group=backend.WARMUP_GROUP)}
    parts = backend.warmup()["parts"]
    assert {"allocation", "rrt_planner", "env_step"} <= parts.keys()
    for module in (allocation, rrt):
        kernels = [getattr(module, n) for n in dir(module) if hasattr(getattr(module, n), "stats")]
        public = [k for k in kernels if k.py_func.__name__[0] != "_"]
        assert public
        assert [k.py_func.__name__ for k in public if not k.signatures] == []
