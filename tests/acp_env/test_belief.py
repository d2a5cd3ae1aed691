"""Tests of acp_env.belief: Bayes updates by hand, eq. 2, systematic resampling, walls, collapse.

Analytic cases use the small map of tests/conftest.py (west room x 0..6, y 0..3; east room
x 6.3..9.3, y 0..2; closet x 1..2.5, y 3.3..4.3, inaccessible) and a handful of particles.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from acp_env.belief import ParticleFilter, entropy_upper_bound, systematic_resample
from acp_env.config import FilterConfig, MapConfig, SensorConfig
from acp_env.maps import FloorPlan
from acp_env.sensors import RFIDSensor

R50, SPREAD, MAX_RANGE = 0.64, 0.197, 1.2


def p_true(d: float, fn: float = 0.0, fp: float = 0.0) -> float:
    p = 0.5 * math.erfc((d - R50) / (math.sqrt(2.0) * SPREAD)) if d < MAX_RANGE else 0.0
    return fp + (1 - fp - fn) * p


def make_sensor(fn: float = 0.0, fp: float = 0.0) -> RFIDSensor:
    return RFIDSensor(SensorConfig(r50=R50, spread=SPREAD, max_range=MAX_RANGE, fn=fn, fp=fp))


ROBOT = np.array([3.0, 1.5])
# particles at 0.2 m, 0.64 m, 1.0 m and 4.5 m (out of range) from ROBOT
PARTICLES = np.array([[3.2, 1.5], [3.0, 2.14], [2.0, 1.5], [7.5, 1.5]])
DISTANCES = [0.2, 0.64, 1.0, 4.5]
PRIOR = np.array([0.1, 0.2, 0.3, 0.4])


def pf_with(
    floorplan: FloorPlan,
    positions: np.ndarray,
    weights: np.ndarray | None = None,
    sigma: float = 0.15,
    **kwargs: object,
) -> ParticleFilter:
    pf = ParticleFilter(
        floorplan, n_particles=len(positions), sigma=sigma, rng=np.random.default_rng(0), **kwargs
    )  # type: ignore[arg-type]
    pf.set_particles(positions, weights)
    return pf


def normalised(w: list[float] | np.ndarray) -> np.ndarray:
    w = np.asarray(w, dtype=np.float64)
    return w / w.sum()


# --------------------------------------------------------------------------- Bayes by hand


@pytest.mark.parametrize(("fn", "fp"), [(0.0, 0.0), (0.05, 0.005), (0.2, 0.1)])
@pytest.mark.parametrize("reading", [False, True])
def test_one_reading_gives_the_bayes_posterior(
    small_floorplan: FloorPlan, reading: bool, fn: float, fp: float
) -> None:
    pf = pf_with(small_floorplan, PARTICLES, PRIOR)
    pf.update(ROBOT[None], [reading], make_sensor(fn, fp))
    lik = [p_true(d, fn, fp) if reading else 1 - p_true(d, fn, fp) for d in DISTANCES]
    np.testing.assert_allclose(pf.weights, normalised(PRIOR * lik), rtol=1e-12, atol=1e-300)
    assert pf.last_collapse is None
    np.testing.assert_array_equal(pf.positions, PARTICLES)  # update does not move particles


def test_a_positive_reading_without_false_positives_zeroes_the_far_particle(
    small_floorplan: FloorPlan,
) -> None:
    pf = pf_with(small_floorplan, PARTICLES, PRIOR)
    pf.update(ROBOT[None], [True], make_sensor())
    assert pf.weights[3] == 0.0
    ratio = pf.weights / PRIOR  # the likelihood, up to a constant: falls with the distance
    assert ratio[0] > ratio[1] > ratio[2] > 0


def test_several_robots_multiply_their_likelihoods(small_floorplan: FloorPlan) -> None:
    robots = np.array([[3.0, 1.5], [2.5, 1.5], [7.0, 1.5]])
    readings = [False, True, True]
    fn, fp = 0.05, 0.01
    pf = pf_with(small_floorplan, PARTICLES, PRIOR)
    pf.update(robots, readings, make_sensor(fn, fp))
    lik = np.ones(len(PARTICLES))
    for robot, z in zip(robots, readings, strict=True):
        for j, x in enumerate(PARTICLES):
            p = p_true(float(np.hypot(*(x - robot))), fn, fp)
            lik[j] *= p if z else 1 - p
    np.testing.assert_allclose(pf.weights, normalised(PRIOR * lik), rtol=1e-12)
    # the same as one robot at a time
    seq = pf_with(small_floorplan, PARTICLES, PRIOR)
    for robot, z in zip(robots, readings, strict=True):
        seq.update(robot[None], [z], make_sensor(fn, fp))
    np.testing.assert_allclose(seq.weights, pf.weights, rtol=1e-12)


def test_update_checks_its_inputs(small_floorplan: FloorPlan) -> None:
    pf = pf_with(small_floorplan, PARTICLES)
    with pytest.raises(ValueError, match="2 robot positions but 1 readings"):
        pf.update(np.zeros((2, 2)), [True], make_sensor())


def test_weights_stay_in_log_space(small_floorplan: FloorPlan) -> None:
    """Hundreds of negative readings on a particle next to the robot underflow linear weights."""
    pf = pf_with(small_floorplan, PARTICLES[:2])
    for _ in range(300):
        pf.update(ROBOT[None], [False], make_sensor())
    ratio = (1 - p_true(0.2)) / (1 - p_true(0.64))
    expected_log_ratio = 300 * math.log(ratio)  # about -1700: exp() underflows
    assert pf.log_weights[0] - pf.log_weights[1] == pytest.approx(expected_log_ratio, rel=1e-9)
    assert np.isfinite(pf.log_weights).all()
    assert pf.weights.tolist() == [0.0, 1.0]


# --------------------------------------------------------------------------- eq. 2, mass


def test_entropy_is_eq_2(small_floorplan: FloorPlan) -> None:
    sigma = 0.15
    pf = pf_with(small_floorplan, PARTICLES, PRIOR, sigma=sigma)
    by_hand = sum(
        w * (-math.log(w) + 0.5 * math.log((2 * math.pi * math.e) ** 2 * sigma**4)) for w in PRIOR
    )
    assert pf.entropy() == pytest.approx(by_hand, rel=1e-12)
    shannon = -sum(w * math.log(w) for w in PRIOR)
    assert pf.entropy() == pytest.approx(shannon + math.log(2 * math.pi * math.e * sigma**2))
    # unnormalised weights are normalised; zero weights add nothing
    assert entropy_upper_bound(np.array([2.0, 0.0, 2.0]), 0.5) == pytest.approx(
        math.log(2) + math.log(2 * math.pi * math.e * 0.25)
    )
    with pytest.raises(ValueError, match="positive sum"):
        entropy_upper_bound(np.zeros(3), 0.5)


def test_mass_in_and_accessible_mass(small_floorplan: FloorPlan) -> None:
    # west, east, closet (inaccessible), closet doorway (inaccessible)
    pf = pf_with(
        small_floorplan, np.array([[3.0, 1.5], [7.5, 1.0], [1.75, 3.8], [1.75, 3.15]]), PRIOR
    )
    assert pf.mass_in(np.array([True, False, True, False])) == pytest.approx(0.4)
    assert pf.mass_in(np.zeros(4, dtype=bool)) == 0.0
    assert pf.accessible_mass() == pytest.approx(0.3)
    with pytest.raises(ValueError, match=r"mask must be \(4,\)"):
        pf.mass_in(np.ones(3, dtype=bool))
    np.testing.assert_allclose(pf.mean(), PRIOR @ pf.positions)


def test_set_particles_rejects_bad_input(small_floorplan: FloorPlan) -> None:
    pf = pf_with(small_floorplan, PARTICLES)
    with pytest.raises(ValueError, match="not in free space"):
        pf.set_particles(np.array([[3.0, 1.5], [6.15, 0.5]]))  # the second is in a wall
    with pytest.raises(ValueError, match="weights"):
        pf.set_particles(PARTICLES, np.array([1.0, -1.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match="weights"):
        pf.set_particles(PARTICLES, np.zeros(4))
    with pytest.raises(ValueError, match="weights"):
        pf.set_particles(PARTICLES, np.array([1.0, np.nan, 1.0, 1.0]))
    with pytest.raises(ValueError, match=r"\(N, 2\)"):
        pf.set_particles(np.zeros((3, 3)))


def test_init_is_uniform_over_valid_space(small_floorplan: FloorPlan) -> None:
    n = 40_000
    pf = ParticleFilter(small_floorplan, n_particles=n, sigma=0.15, rng=np.random.default_rng(5))
    assert pf.positions.shape == (n, 2)
    assert small_floorplan.is_valid(pf.positions).all()
    np.testing.assert_allclose(pf.weights, 1.0 / n)
    share = 1.5 / small_floorplan.valid_area  # the closet, where robots cannot go
    frac = (small_floorplan.room_of(pf.positions) == 2).mean()
    assert abs(frac - share) < 5 * math.sqrt(share * (1 - share) / n)
    with pytest.raises(ValueError, match="n_particles"):
        ParticleFilter(small_floorplan, n_particles=0)
    with pytest.raises(ValueError, match="sigma"):
        ParticleFilter(small_floorplan, n_particles=10, sigma=0.0)


# --------------------------------------------------------------------------- resampling


@pytest.mark.parametrize("seed", range(5))
def test_systematic_resampling_of_a_single_heavy_particle(seed: int) -> None:
    rng = np.random.default_rng(seed)
    assert systematic_resample(np.array([0.0, 1.0, 0.0]), rng).tolist() == [1, 1, 1]
    assert systematic_resample(np.array([1.0, 0.0, 0.0]), rng).tolist() == [0, 0, 0]
    assert systematic_resample(np.array([0.0, 0.0, 1.0]), rng).tolist() == [2, 2, 2]


def test_resample_copies_the_heavy_particle(small_floorplan: FloorPlan) -> None:
    pts = np.array([[1.0, 1.0], [7.5, 1.0], [4.0, 2.0]])
    pf = pf_with(small_floorplan, pts, np.array([0.0, 1.0, 0.0]))
    assert pf.resample(np.random.default_rng(0)) is True
    np.testing.assert_array_equal(pf.positions, np.repeat(pts[1:2], 3, axis=0))
    np.testing.assert_allclose(pf.weights, 1 / 3)
    assert pf.accessible_mass() == pytest.approx(1.0)


class _FixedUniform:
    """A stand-in generator whose ``random()`` returns a chosen value."""

    def __init__(self, u: float) -> None:
        self.u = u

    def random(self) -> float:
        return self.u


@pytest.mark.parametrize(
    ("u", "expected"), [(0.1, [0, 0, 1]), (0.5, [0, 0, 1]), (1.0 - 1e-12, [0, 1, 1])]
)
def test_resampling_round_off_guard(u: float, expected: list[int]) -> None:
    """The cumulative sum ends below 1: every probe still finds a particle of positive weight."""
    rng = _FixedUniform(u)
    weights = np.array([0.25, 0.25, 0.25, 0.25 - 1e-9])
    assert systematic_resample(weights, rng).tolist() == [0, 1, 2, 3]  # type: ignore[arg-type]
    weights = np.array([0.5, 0.5 - 1e-9, 0.0])  # the last particle has no weight
    idx = systematic_resample(weights, rng)  # type: ignore[arg-type]
    assert idx.tolist() == expected  # never the weightless last particle


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(0.0, 1.0), min_size=1, max_size=60).filter(lambda w: sum(w) > 1e-6),
    st.integers(0, 2**32 - 1),
)
def test_systematic_resampling_counts_are_floor_or_ceil(weights: list[float], seed: int) -> None:
    w = normalised(weights)
    n = len(w)
    idx = systematic_resample(w, np.random.default_rng(seed))
    assert idx.shape == (n,) and idx.min() >= 0 and idx.max() < n
    assert (np.diff(idx) >= 0).all()
    counts = np.bincount(idx, minlength=n)
    assert (np.abs(counts - n * w) < 1 + 1e-9).all()
    assert (counts[w == 0] == 0).all()


def test_ess_mode_resamples_only_when_degenerate(small_floorplan: FloorPlan) -> None:
    pf = pf_with(small_floorplan, PARTICLES, resample="ess", ess_threshold=0.5)
    before = pf.positions.copy()
    assert pf.effective_sample_size() == pytest.approx(4.0)
    assert pf.resample(np.random.default_rng(0)) is False
    np.testing.assert_array_equal(pf.positions, before)
    pf.set_particles(PARTICLES, np.array([0.97, 0.01, 0.01, 0.01]))
    assert pf.effective_sample_size() < 2.0
    assert pf.resample(np.random.default_rng(0)) is True
    np.testing.assert_allclose(pf.weights, 0.25)


# --------------------------------------------------------------------------- predict vs walls


def test_predict_never_crosses_a_wall_without_a_door() -> None:
    """Two rooms 0.3 m apart with no door: no particle can ever reach the other room."""
    fp = FloorPlan(
        MapConfig.model_validate(
            {
                "rooms": [
                    {"name": "a", "x": [0.0, 4.0], "y": [0.0, 2.0]},
                    {"name": "b", "x": [4.3, 8.3], "y": [0.0, 3.0]},
                ]
            }
        )
    )
    rng = np.random.default_rng(7)
    start = np.column_stack([rng.uniform(3.7, 4.0, 500), rng.uniform(0.0, 2.0, 500)])
    pf = pf_with(fp, start, sigma=0.4)
    moved = 0
    for _ in range(200):
        before = pf.positions.copy()
        pf.predict(rng)
        moved += int((pf.positions != before).any(axis=1).sum())
        assert (fp.room_of(pf.positions) == 0).all()
    assert moved > 200 * 500 * 0.3  # most moves are accepted: the walk is not frozen


def _length_inside(starts: np.ndarray, ends: np.ndarray, rect: tuple[float, ...]) -> np.ndarray:
    """Length of each segment inside an axis-aligned rectangle (Liang-Barsky clipping)."""
    x0, x1, y0, y1 = rect
    d = ends - starts
    t0, t1 = np.zeros(len(starts)), np.ones(len(starts))
    with np.errstate(divide="ignore", invalid="ignore"):
        for p, q in (
            (-d[:, 0], starts[:, 0] - x0),
            (d[:, 0], x1 - starts[:, 0]),
            (-d[:, 1], starts[:, 1] - y0),
            (d[:, 1], y1 - starts[:, 1]),
        ):
            r = q / p
            t0 = np.where(p < 0, np.maximum(t0, r), t0)
            t1 = np.where(p > 0, np.minimum(t1, r), t1)
            t1 = np.where((p == 0) & (q < 0), -1.0, t1)
    return np.maximum(t1 - t0, 0.0) * np.hypot(d[:, 0], d[:, 1])


def test_predict_moves_cross_walls_only_through_doors(small_floorplan: FloorPlan) -> None:
    """Segment by segment: a jump across the 0.3 m wall away from the door would spend at least
    0.3 m inside it. An accepted move may only clip a door jamb: by less than its own length if
    it is shorter than the wall is thick (no inner samples), else by at most one sample spacing
    (half the wall thickness)."""
    fp = small_floorplan
    rng = np.random.default_rng(11)
    start = np.column_stack([rng.uniform(5.6, 6.0, 2000), rng.uniform(0.0, 3.0, 2000)])
    pf = pf_with(fp, start, sigma=0.5)
    crossed = 0
    for _ in range(60):
        before = pf.positions.copy()
        pf.predict(rng)
        after = pf.positions
        assert fp.is_valid(after).all()
        in_wall = np.zeros(len(after))
        for w in fp.walls:
            in_wall = np.maximum(in_wall, _length_inside(before, after, (w.x0, w.x1, w.y0, w.y1)))
        long = np.hypot(*(after - before).T) >= fp.wall_thickness
        assert in_wall.max() < fp.wall_thickness
        assert in_wall[long].max(initial=0.0) <= 0.5 * fp.wall_thickness + 1e-9
        crossed += int(((before[:, 0] <= 6.0) & (after[:, 0] >= 6.3)).sum())
    assert crossed > 0  # the door is used


def test_predict_with_a_particle_in_a_door_rect(small_floorplan: FloorPlan) -> None:
    pf = pf_with(small_floorplan, np.array([[6.15, 1.5]] * 500), sigma=0.3)
    rng = np.random.default_rng(0)
    for _ in range(20):
        pf.predict(rng)
        assert small_floorplan.is_valid(pf.positions).all()
    rooms = set(small_floorplan.room_of(pf.positions).tolist())
    assert {0, 1} <= rooms  # spread to both sides


# --------------------------------------------------------------------------- collapse


def test_collapse_without_a_generator_keeps_the_prior(small_floorplan: FloorPlan) -> None:
    east = np.array([[7.0, 1.0], [8.0, 0.5], [9.0, 1.5]])
    pf = pf_with(small_floorplan, east, np.array([0.2, 0.3, 0.5]))
    pf.update(ROBOT[None], [True], make_sensor(fp=0.0))  # positive where no particle is
    assert pf.last_collapse == "skip"
    assert pf.n_collapses == 1
    np.testing.assert_allclose(pf.weights, [0.2, 0.3, 0.5])
    pf.update(ROBOT[None], [False], make_sensor())
    assert pf.last_collapse is None


def test_collapse_reinitialises_and_applies_the_reading(small_floorplan: FloorPlan) -> None:
    east = np.array([[7.0, 1.0], [8.0, 0.5], [9.0, 1.5]] * 100)
    pf = pf_with(small_floorplan, east)
    pf.update(ROBOT[None], [True], make_sensor(fp=0.0), rng=np.random.default_rng(1))
    assert pf.last_collapse == "reinit"
    assert pf.positions.shape == (300, 2)
    assert small_floorplan.is_valid(pf.positions).all()
    w = pf.weights
    assert np.isfinite(w).all() and w.sum() == pytest.approx(1.0)
    near = np.hypot(*(pf.positions - ROBOT).T) < MAX_RANGE
    assert near.any() and w[~near].sum() == 0.0  # the reading was applied to the new set


def test_contradicting_readings_are_skipped(small_floorplan: FloorPlan) -> None:
    """Two robots 4.5 m apart both read True with fp = 0: no target position explains both."""
    pf = ParticleFilter(small_floorplan, n_particles=500, rng=np.random.default_rng(2))
    prior = pf.positions.copy()
    pf.step(
        np.array([[3.0, 1.5], [7.5, 1.5]]),
        np.array([True, True]),
        make_sensor(),
        np.random.default_rng(3),
    )
    assert pf.last_collapse == "skip"
    assert np.isfinite(pf.weights).all() and pf.weights.sum() == pytest.approx(1.0)
    assert small_floorplan.is_valid(pf.positions).all()
    assert not np.array_equal(pf.positions, prior)  # predict and resample still ran


# --------------------------------------------------------------------------- properties


FAR_APART = np.array([[0.5, 0.5], [5.5, 2.5], [9.0, 1.5]])  # readers 4-8.5 m from each other


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    robots_seed=st.integers(0, 2**32 - 1),
    n_robots=st.integers(1, 5),
    far_apart=st.booleans(),
    mode=st.sampled_from(["random", "all_true", "all_false"]),
    fn=st.floats(0.0, 0.5),
    fp=st.one_of(st.just(0.0), st.floats(0.0, 0.45)),
    n_steps=st.integers(1, 8),
    with_rng=st.booleans(),
)
def test_filter_invariants_hold_for_any_readings(
    small_floorplan: FloorPlan,
    robots_seed: int,
    n_robots: int,
    far_apart: bool,
    mode: str,
    fn: float,
    fp: float,
    n_steps: int,
    with_rng: bool,
) -> None:
    """Weights finite and normalised, particles valid, also for readings no target explains
    (all positive with fp = 0 at readers far apart: every hypothesis is ruled out)."""
    rng = np.random.default_rng(robots_seed)
    robots = (
        FAR_APART if far_apart else small_floorplan.sample_free(n_robots, rng, accessible_only=True)
    )
    sensor = make_sensor(fn, fp)
    pf = ParticleFilter(small_floorplan, n_particles=200, sigma=0.3, rng=rng)
    for _ in range(n_steps):
        if mode == "random":
            readings = rng.random(len(robots)) < 0.5
        else:
            readings = np.full(len(robots), mode == "all_true")
        pf.predict(rng)
        pf.update(robots, readings, sensor, rng if with_rng else None)
        w = pf.weights
        assert np.isfinite(w).all() and not np.isnan(pf.log_weights).any()
        assert w.sum() == pytest.approx(1.0, abs=1e-9)
        assert pf.last_collapse in (None, "reinit", "skip")
        if far_apart and mode == "all_true" and fp == 0.0:
            assert pf.last_collapse == "skip"
        assert math.isfinite(pf.entropy()) and math.isfinite(pf.spatial_entropy())
        assert 0.0 <= pf.accessible_mass() <= 1.0 + 1e-9
        pf.resample(rng)
        assert small_floorplan.is_valid(pf.positions).all()
        assert pf.positions.shape == (200, 2)


def test_the_filter_needs_an_explicit_generator_or_seed(small_floorplan: FloorPlan) -> None:
    with pytest.raises(ValueError, match="needs rng"):
        ParticleFilter(small_floorplan, n_particles=10)
    a = ParticleFilter(small_floorplan, n_particles=10, rng=7)
    b = ParticleFilter(small_floorplan, n_particles=10, rng=np.random.default_rng(7))
    np.testing.assert_array_equal(a.positions, b.positions)


def test_from_config_is_the_constructor_with_the_filter_block(small_floorplan: FloorPlan) -> None:
    config = FilterConfig(n_particles=64, sigma=0.3, resample="ess", ess_threshold=0.4)
    pf = ParticleFilter.from_config(config=config, floorplan=small_floorplan, rng=11)
    ref = ParticleFilter(small_floorplan, 64, 0.3, np.random.default_rng(11), "ess", 0.4)
    assert (pf.n_particles, pf.sigma, pf.resample_mode, pf.ess_threshold) == (64, 0.3, "ess", 0.4)
    np.testing.assert_array_equal(pf.positions, ref.positions)
    with pytest.raises(TypeError, match="config must be a FilterConfig"):
        ParticleFilter.from_config(
            config={"n_particles": 10},  # type: ignore[arg-type]
            floorplan=small_floorplan,
            rng=0,
        )
    with pytest.raises(TypeError):  # keyword-only: no argument order to get wrong
        ParticleFilter.from_config(config, small_floorplan, 0)  # type: ignore[misc]
