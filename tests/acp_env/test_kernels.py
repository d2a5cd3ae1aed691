"""The numba kernels against the numpy reference: the same results bit for bit.

Each test runs the same computation under both backends (``use_backend``) and compares exactly:
particles, resampling indices, readings, observations, rewards, infos and ``state()``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import erfc

import acp_env
from acp_env.backend import numba_available, use_backend
from acp_env.belief import ParticleFilter, systematic_resample
from acp_env.maps import FloorPlan
from acp_env.sensors import RFIDSensor

pytestmark = pytest.mark.skipif(not numba_available(), reason="numba is not available")


def _kernels() -> Any:
    from acp_env._kernels import env

    return env


@pytest.fixture(params=["one kernel", "three kernels"])
def pf_path(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """The compiled filter step both ways: ``pf_step`` (where numpy's log/exp are the C
    library's) and the three kernels with numpy's log/exp between them (everywhere else)."""
    kernels = _kernels()
    if request.param == "one kernel" and not kernels.libm_is_numpys():
        pytest.skip("numpy's log/exp are not the C library's on this CPU: pf_step is not used")
    monkeypatch.setattr(kernels._Libm, "same", request.param == "one kernel")
    return str(request.param)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-40.0, 40.0, allow_nan=False), min_size=1, max_size=50))
def test_erfc_is_scipys_bit_for_bit(values: list[float]) -> None:
    x = np.array([*values, -1.0, 1.0, 0.0, 8.0, -8.0, 27.0, -27.0, 0.999999, 1e-300])
    np.testing.assert_array_equal(_kernels().erfc_many(x), erfc(x))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 5000), st.integers(0, 2**32 - 1), st.sampled_from([1.0, 1e-3, 1e6]))
def test_pairwise_sum_is_numpys(n: int, seed: int, scale: float) -> None:
    a = np.random.default_rng(seed).random(n) * scale
    assert _kernels().pairwise_sum(a, 0, n) == a.sum()
    if n > 10:
        assert _kernels().pairwise_sum(a, 3, n - 7) == a[3 : n - 4].sum()


def _points(fp: FloorPlan, n: int, seed: int) -> np.ndarray:
    """Random points over the raster plus points exactly on rectangle edges and cell borders."""
    rng = np.random.default_rng(seed)
    lo = fp.origin - 0.5
    hi = fp.origin + np.array(fp.shape[::-1]) * fp.cell_size + 0.5
    pts = [lo + rng.random((n, 2)) * (hi - lo)]
    for r in fp.free_rects:
        ys = rng.uniform(r.y0 - 0.1, r.y1 + 0.1, 8)
        xs = rng.uniform(r.x0 - 0.1, r.x1 + 0.1, 8)
        for x in (r.x0, r.x1):
            pts.append(np.column_stack([np.full(8, x), ys]))
        for y in (r.y0, r.y1):
            pts.append(np.column_stack([xs, np.full(8, y)]))
    return np.concatenate(pts)


@pytest.mark.parametrize("scenario", ["two_rooms", "hospital", "corridor"])
def test_free_rect_index_matches(scenario: str) -> None:
    fp = acp_env.parallel_env(scenario).floorplan
    pts = _points(fp, 4000, 0)
    with use_backend("numpy"):
        ref = fp.free_rect_index(pts)
    with use_backend("numba"):
        got = fp.free_rect_index(pts)
    assert got.dtype == ref.dtype == np.int64
    np.testing.assert_array_equal(got, ref)


def test_free_rect_index_small_map(small_floorplan: FloorPlan) -> None:
    pts = _points(small_floorplan, 3000, 1)
    with use_backend("numpy"):
        ref = small_floorplan.free_rect_index(pts)
    with use_backend("numba"):
        np.testing.assert_array_equal(small_floorplan.free_rect_index(pts), ref)


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 3000), st.integers(0, 2**32 - 1), st.floats(0.0, 1.0, exclude_max=True))
def test_systematic_resample_same_indices(n: int, seed: int, u: float) -> None:
    rng = np.random.default_rng(seed)
    w = rng.random(n) ** 8
    w /= w.sum()

    class _Fixed:  # a generator whose one uniform draw is u
        def random(self) -> float:
            return u

    ref = systematic_resample(w, _Fixed())  # type: ignore[arg-type]
    np.testing.assert_array_equal(_kernels().systematic_resample(w, u), ref)


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 3000), st.integers(0, 2**32 - 1), st.floats(0.0, 1.0, exclude_max=True))
def test_normalise_then_resample_is_the_references(n: int, seed: int, u: float) -> None:
    rng = np.random.default_rng(seed)
    log_w = -30.0 * rng.random(n) ** 2
    shifted = log_w - log_w.max()
    positions, rects = rng.random((n, 2)), rng.integers(-1, 9, n)
    weights = np.exp(shifted)
    weights /= weights.sum()  # ParticleFilter._normalise_shifted

    class _Fixed:  # a generator whose one uniform draw is u
        def random(self) -> float:
            return u

    idx = systematic_resample(weights, _Fixed())  # type: ignore[arg-type]
    every_slot = np.arange(n)  # each particle's exponential given as it is
    got = _kernels().pf_normalise_resample(positions, rects, np.exp(shifted), every_slot, u)
    np.testing.assert_array_equal(got[0], positions[idx])
    np.testing.assert_array_equal(got[1], rects[idx])


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 400), st.integers(0, 2**32 - 1), st.booleans())
def test_distinct_exponentials_are_numpys_exp_of_every_particle(
    n: int, seed: int, uniform: bool
) -> None:
    """The posterior's ``(distinct, slot)``: ``exp(distinct)[slot]`` is ``exp(shifted)`` bit
    for bit, with one slot for the particles no pair reaches when they share a value."""
    rng = np.random.default_rng(seed)
    prior = np.full(n, -math.log(n)) if uniform else np.log(rng.random(n))
    point = np.unique(rng.integers(0, n, rng.integers(0, n + 1)))
    robot = np.zeros(point.size, np.int64)
    values = np.log(rng.random(point.size))
    readings = np.zeros(1, bool)
    log_rest = np.log(np.array([0.99, 0.01]))
    finite, shifted, distinct, slot = _kernels().pf_posterior(
        prior, robot, point, values, readings, 0.01, log_rest
    )
    assert finite
    np.testing.assert_array_equal(distinct[slot], shifted)
    np.testing.assert_array_equal(np.exp(distinct)[slot], np.exp(shifted))
    if uniform and point.size < n:
        assert distinct.size <= point.size + 1  # the particles out of range share one slot


def _sensor(scenario: str, **overrides: Any) -> tuple[RFIDSensor, FloorPlan]:
    env = acp_env.parallel_env(scenario, **overrides)
    return env.sensor, env.floorplan


@pytest.mark.parametrize(
    ("scenario", "overrides"),
    [
        ("two_rooms", {}),  # occlusion, fp = 0: positive readings rule out the far particles
        ("hospital", {}),  # fp, fn > 0, no occlusion
        ("corridor", {"sensor.max_range": 4.0, "sensor.r50": 2.5}),
    ],
)
def test_log_likelihood_many_matches(scenario: str, overrides: dict[str, Any]) -> None:
    sensor, fp = _sensor(scenario, **overrides)
    rng = np.random.default_rng(7)
    points = fp.sample_free(3000, rng)
    for trial in range(6):
        robots = points[rng.choice(len(points), 4)] + rng.normal(0, 0.3, (4, 2))
        readings = rng.random(4) < (0.2 + 0.15 * trial)
        with use_backend("numpy"):
            ref = sensor.log_likelihood_many(robots, readings, points)
        with use_backend("numba"):
            got = sensor.log_likelihood_many(robots, readings, points)
        np.testing.assert_array_equal(got, ref)


@pytest.mark.parametrize("scenario", ["two_rooms", "hospital"])
def test_sample_many_matches_sample(scenario: str) -> None:
    sensor, fp = _sensor(scenario)
    rng = np.random.default_rng(3)
    targets = fp.sample_free(200, rng)
    for target in targets:
        robots = target + rng.normal(0, 0.8, (5, 2))
        draw = np.random.default_rng(int(rng.integers(1 << 30)))
        state = draw.bit_generator.state
        ref = [sensor.sample(xy, target, draw) for xy in robots]  # the reference, one by one
        for backend in ("numpy", "numba"):
            draw.bit_generator.state = state
            with use_backend(backend):
                readings, detections = sensor.sample_many(robots, target, draw.random(5))
            assert readings.tolist() == [r for r, _ in ref]
            assert detections.tolist() == [d for _, d in ref]


def _pf_run(
    backend: str, scenario: str, steps: int, bit_generator: Any = np.random.PCG64, **overrides: Any
) -> list[tuple]:
    env = acp_env.parallel_env(scenario, **overrides)
    rng = np.random.Generator(bit_generator(11))
    with use_backend(backend):
        pf = ParticleFilter(env.floorplan, 1500, 0.15, rng, env.config.filter.resample)
        out = []
        for _ in range(steps):
            robots = pf.positions[:3] + rng.normal(0, 0.5, (3, 2))
            readings = rng.random(3) < 0.3
            pf.step(robots, readings, env.sensor, rng)
            out.append(
                (pf.positions.copy(), pf.log_weights.copy(), pf.weights.copy(), pf.last_collapse)
            )
    return out


@pytest.mark.parametrize(
    ("scenario", "overrides"),
    [
        ("two_rooms", {}),  # fp = 0: positive readings far from every particle collapse
        ("hospital", {"filter.resample": "ess"}),
    ],
)
@pytest.mark.parametrize("bit_generator", [np.random.PCG64, np.random.MT19937])
def test_particle_filter_steps_match(
    scenario: str, overrides: dict[str, Any], bit_generator: Any, pf_path: str
) -> None:
    """Also with a generator that is not PCG64 (its normals drawn by numpy) on both paths."""
    ref = _pf_run("numpy", scenario, 40, bit_generator, **overrides)
    got = _pf_run("numba", scenario, 40, bit_generator, **overrides)
    for (p0, lw0, w0, c0), (p1, lw1, w1, c1) in zip(ref, got, strict=True):
        np.testing.assert_array_equal(p1, p0)
        np.testing.assert_array_equal(lw1, lw0)
        np.testing.assert_array_equal(w1, w0)
        assert c1 == c0


@pytest.mark.parametrize(
    ("scenario", "overrides"),
    [("two_rooms", {}), ("hospital", {"filter.resample": "ess"})],
)
def test_pf_step_on_any_cpu_within_the_last_bits(
    scenario: str, overrides: dict[str, Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    """``pf_step`` forced on, also where numpy's ``log``/``exp`` are SIMD code (AVX-512) and
    not the C library's: the same particles and collapses, log-weights within 1e-12 (exactly
    equal where the two agree, :func:`test_particle_filter_steps_match`)."""
    monkeypatch.setattr(_kernels()._Libm, "same", True)
    ref = _pf_run("numpy", scenario, 40, **overrides)
    got = _pf_run("numba", scenario, 40, **overrides)
    for (p0, lw0, w0, c0), (p1, lw1, w1, c1) in zip(ref, got, strict=True):
        np.testing.assert_array_equal(p1, p0)
        np.testing.assert_allclose(lw1, lw0, rtol=0, atol=1e-12)
        np.testing.assert_allclose(w1, w0, rtol=1e-12, atol=0)
        assert c1 == c0


def _chase(env: Any, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Robots head for the true target (privileged), with noise: episodes with detections."""
    target = env.target_position
    actions = {}
    for i, agent in enumerate(env.agents):
        d = target - env.robot_positions[i]
        actions[agent] = np.clip(d / (np.hypot(*d) + 1e-9) + rng.normal(0, 0.4, 2), -1, 1)
    return actions


def _episode(backend: str, scenario: str, seed: int, steps: int, **overrides: Any) -> list[Any]:
    with use_backend(backend):
        env = acp_env.parallel_env(scenario, **overrides)
        obs, infos = env.reset(seed=seed)
        record: list[Any] = [(obs, infos, env.state().copy())]
        rng = np.random.default_rng(seed)
        for _ in range(steps):
            obs, rewards, terms, truncs, infos = env.step(_chase(env, rng))
            record.append(
                (
                    obs,
                    rewards,
                    terms,
                    truncs,
                    infos,
                    env.state().copy(),
                    env.belief.positions.copy(),
                    env.belief.log_weights.copy(),
                )
            )
            if not env.agents:
                break
    return record


def _assert_same(a: Any, b: Any, where: str) -> None:
    if isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            _assert_same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, tuple | list):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _assert_same(x, y, f"{where}[{i}]")
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype, where
        np.testing.assert_array_equal(a, b, err_msg=where)
    elif isinstance(a, float) and math.isnan(a):
        assert math.isnan(b), where
    else:
        assert a == b, where
        assert type(a) is type(b), where


@pytest.mark.parametrize(
    ("scenario", "seed", "overrides", "positives"),
    [
        # the paper's map: walls occlude, the target hides in the small room (no positives)
        ("two_rooms", 0, {}, False),
        (  # fp = 0 and many positive readings
            "two_rooms",
            1,
            {"sensor.occlusion": False, "sensor.max_range": 3.0, "sensor.r50": 2.0},
            True,
        ),
        ("two_rooms", 2, {"filter.resample": "ess", "sensor.fp": 0.01, "sensor.fn": 0.1}, True),
        ("hospital", 0, {"episode.mode": "track"}, True),
        ("corridor", 1, {"filter.n_particles": 600}, False),
    ],
)
def test_whole_episodes_match(
    scenario: str, seed: int, overrides: dict[str, Any], positives: bool, pf_path: str
) -> None:
    """Whole episodes under both backends: obs, rewards, terminations, infos, state, particles."""
    ref = _episode("numpy", scenario, seed, 150, **overrides)
    got = _episode("numba", scenario, seed, 150, **overrides)
    assert len(got) == len(ref)
    _assert_same(got, ref, scenario)
    readings = sum(info["reading"] for step in ref[1:] for info in step[4].values())
    assert (readings > 0) == positives


@pytest.mark.parametrize("scenario", ["two_rooms", "hospital"])
@pytest.mark.parametrize("cell", [0.5, 1.0, 2.5])
def test_belief_summaries_match(scenario: str, cell: float, pf_path: str) -> None:
    """``summaries`` (one kernel) is ``accessible_mass`` and ``spatial_entropy`` of numpy, with
    the entropy's sum in the kernel (``pf_path`` "one kernel": the C library's ``log`` is
    numpy's) or in numpy."""
    env = acp_env.parallel_env(scenario)
    rng = np.random.default_rng(5)
    pf = ParticleFilter(env.floorplan, 1500, 0.15, rng)
    pf.set_particles(pf.positions, rng.random(1500) ** 6)
    with use_backend("numpy"):
        expected = (pf.accessible_mass(), pf.spatial_entropy(cell))
    with use_backend("numba"):
        assert pf.summaries(cell) == expected
        assert (pf.accessible_mass(), pf.spatial_entropy(cell)) == expected


def test_collapse_recovery_matches(pf_path: str) -> None:
    """A positive reading no particle explains (fp = 0): the numpy recovery, on both backends."""
    results = []
    for backend in ("numpy", "numba"):
        with use_backend(backend):
            env = acp_env.parallel_env("two_rooms")
            rng = np.random.default_rng(4)
            pf = ParticleFilter(env.floorplan, 800, 0.15, rng)
            robot = pf.positions[:1].copy()
            far = np.hypot(*(pf.positions - robot).T) > 3.0  # no particle within range
            pf.set_particles(pf.positions[far])
            pf.step(robot, np.array([True]), env.sensor, rng)
            results.append((pf.last_collapse, pf.positions.copy(), pf.weights.copy()))
    assert results[0][0] in ("reinit", "skip")
    assert results[0][0] == results[1][0]
    np.testing.assert_array_equal(results[0][1], results[1][1])
    np.testing.assert_array_equal(results[0][2], results[1][2])


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-5, 5, allow_nan=False), st.floats(-5, 5, allow_nan=False)),
        min_size=4,
        max_size=4,
    )
)
def test_velocities_match(actions: list[tuple[float, float]]) -> None:
    env = acp_env.parallel_env("two_rooms")
    env.reset(seed=0)
    joint = {a: np.array(actions[i]) for i, a in enumerate(env.agents)}
    with use_backend("numpy"):
        ref = env._velocities(joint)
    with use_backend("numba"):
        got = env._velocities(joint)
    np.testing.assert_array_equal(got, ref)


def test_non_finite_action_error_on_both_backends() -> None:
    env = acp_env.parallel_env("two_rooms")
    env.reset(seed=0)
    joint = {a: np.array([0.1, 0.2]) for a in env.agents}
    joint["robot_2"] = np.array([np.nan, 0.0])
    for backend in ("numpy", "numba"):
        with (
            use_backend(backend),
            pytest.raises(ValueError, match="action of robot_2 is not finite"),
        ):
            env.step(joint)


def test_fused_step_respects_overrides() -> None:
    """A subclass that overrides update() gets its own update, not the fused kernels."""
    calls = []

    class Counting(ParticleFilter):
        def update(self, *args: Any, **kwargs: Any) -> None:
            calls.append(1)
            super().update(*args, **kwargs)

    env = acp_env.parallel_env("two_rooms")
    with use_backend("numba"):
        pf = Counting(env.floorplan, 100, 0.15, np.random.default_rng(0))
        pf.step(pf.positions[:1], np.array([False]), env.sensor, np.random.default_rng(1))
    assert calls == [1]


def test_a_cpu_where_numpys_log_differs_keeps_the_three_kernel_step(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Where numpy's SIMD ``log`` differs from the C library's in the last bit (AVX-512),
    ``libm_is_numpys`` is False and the filter does not use ``pf_step``."""
    kernels = _kernels()
    real = kernels.log_exp

    def one_ulp_off(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        logs, exps = real(x, y)
        return np.nextafter(logs, np.inf), exps

    monkeypatch.setattr(kernels, "log_exp", one_ulp_off)
    monkeypatch.setattr(kernels._Libm, "same", None)
    assert kernels.libm_is_numpys() is False
    calls: list[object] = []
    monkeypatch.setattr(kernels, "pf_step", lambda *args: calls.append(args))
    env = acp_env.parallel_env("two_rooms")
    env.reset(seed=0)
    env.step({a: np.zeros(2, np.float32) for a in env.agents})
    assert calls == []
