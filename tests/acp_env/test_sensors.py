"""Tests of acp_env.sensors: the erfc profile, fn/fp rates, sampling frequencies, occlusion."""

from __future__ import annotations

import math

import numpy as np
import pytest

from acp_env.config import SensorConfig
from acp_env.maps import FloorPlan
from acp_env.sensors import RFIDSensor

R50, SPREAD, MAX_RANGE = 0.64, 0.197, 1.2  # [m]


def p_ideal(d: float) -> float:
    """The paper's profile, by hand."""
    return 0.5 * math.erfc((d - R50) / (math.sqrt(2.0) * SPREAD)) if d < MAX_RANGE else 0.0


def sensor(
    fn: float = 0.0, fp: float = 0.0, occlusion: bool = False, floorplan: FloorPlan | None = None
) -> RFIDSensor:
    cfg = SensorConfig(
        r50=R50, spread=SPREAD, max_range=MAX_RANGE, fn=fn, fp=fp, occlusion=occlusion
    )
    return RFIDSensor(cfg, floorplan)


DISTANCES = [0.0, 0.2, 0.5, 0.64, 0.8, 1.0, 1.19, 1.2, 1.5, 10.0]


def test_profile_matches_the_erfc_model() -> None:
    got = sensor().profile(np.array(DISTANCES))
    np.testing.assert_allclose(got, [p_ideal(d) for d in DISTANCES], rtol=1e-12, atol=0)
    assert got[DISTANCES.index(0.64)] == pytest.approx(0.5)
    assert 0.02 < got[DISTANCES.index(1.0)] < 0.05  # "p ≈ 0.03 at 1 m" (DESIGN.md, Fig. 4)
    assert got[DISTANCES.index(0.0)] > 0.999
    assert (got[DISTANCES.index(1.2) :] == 0).all()  # nothing from max_range on
    assert (np.diff(got) <= 0).all()


@pytest.mark.parametrize(("fn", "fp"), [(0.0, 0.0), (0.05, 0.005), (0.3, 0.2)])
def test_detection_probability_with_rates_is_isotropic(fn: float, fp: float) -> None:
    robot = np.array([3.0, 1.5])
    s = sensor(fn, fp)
    for angle in (0.0, 0.7, math.pi / 2, 2.5, -2.0):
        direction = np.array([math.cos(angle), math.sin(angle)])
        pts = robot + np.array(DISTANCES)[:, None] * direction
        expected = [fp + (1 - fp - fn) * p_ideal(d) for d in DISTANCES]
        np.testing.assert_allclose(
            s.detection_probability(robot, pts), expected, rtol=1e-12, atol=1e-15
        )


def test_log_likelihood_agrees_with_detection_probability() -> None:
    s = sensor(fn=0.05, fp=0.01)
    robot = np.array([3.0, 1.5])
    pts = np.random.default_rng(0).uniform([1.0, 0.0], [5.0, 3.0], (500, 2))
    p = s.detection_probability(robot, pts)
    for reading, lik in ((True, p), (False, 1.0 - p)):
        idx, values, rest = s.log_likelihood(robot, pts, reading)
        full = np.full(len(pts), rest)
        full[idx] = values
        np.testing.assert_allclose(np.exp(full), lik, rtol=1e-12)
        assert rest == pytest.approx(math.log(0.01 if reading else 0.99))
        assert (np.hypot(*(pts[idx] - robot).T) < MAX_RANGE).all()
        assert len(idx) == int((np.hypot(*(pts - robot).T) < MAX_RANGE).sum())


@pytest.mark.parametrize(
    ("fn", "fp", "distance"),
    [(0.0, 0.0, 0.64), (0.1, 0.05, 0.64), (0.05, 0.005, 0.9), (0.2, 0.1, 3.0)],
)
def test_sample_frequencies_match_the_probability(fn: float, fp: float, distance: float) -> None:
    s = sensor(fn, fp)
    rng = np.random.default_rng(42)
    robot, target = np.array([0.0, 0.0]), np.array([0.0, distance])
    n = 20_000
    draws = np.array([s.sample(robot, target, rng) for _ in range(n)])
    p_tag = (1 - fp - fn) * p_ideal(distance)
    for frac, p in ((draws[:, 0].mean(), p_tag + fp), (draws[:, 1].mean(), p_tag)):
        assert abs(frac - p) <= 5 * math.sqrt(p * (1 - p) / n) + 1e-12
    assert not (draws[:, 1] & ~draws[:, 0]).any()  # a true detection is a positive reading


def test_wall_occlusion_leaves_only_false_positives(small_floorplan: FloorPlan) -> None:
    fp_rate = 0.1
    occluded = sensor(fp=fp_rate, occlusion=True, floorplan=small_floorplan)
    open_air = sensor(fp=fp_rate)
    # reader in the west room, tags 0.9 m away in the east room: behind the wall / through the door
    robots = [np.array([5.7, 0.5]), np.array([5.7, 1.5])]
    tags = np.array([[6.6, 0.5], [6.6, 1.5]])
    behind, through = (
        occluded.detection_probability(robots[0], tags[:1]),
        occluded.detection_probability(robots[1], tags[1:]),
    )
    assert behind[0] == fp_rate
    assert through[0] == pytest.approx(fp_rate + (1 - fp_rate) * p_ideal(0.9))
    assert open_air.detection_probability(robots[0], tags[:1])[0] == pytest.approx(through[0])
    rng = np.random.default_rng(0)
    draws = np.array([occluded.sample(robots[0], tags[0], rng) for _ in range(5000)])
    assert not draws[:, 1].any()  # the tag is never seen through the wall
    assert abs(draws[:, 0].mean() - fp_rate) < 5 * math.sqrt(fp_rate * (1 - fp_rate) / 5000)
    idx, values, _ = occluded.log_likelihood(robots[0], tags, True)
    full = dict(zip(idx.tolist(), np.exp(values).tolist(), strict=True))
    assert full[0] == pytest.approx(fp_rate)


def test_occlusion_needs_the_floorplan() -> None:
    with pytest.raises(ValueError, match="floorplan"):
        sensor(occlusion=True)


# ---------------------------------------------------------------------------- presets

# The authors' detection image (config/sensormodel.png, 65 x 65 grey levels, commit 610bc33 of
# jmisrbackup/monarch_active_perception), mean over the pixels whose centre lies within half a
# pixel of each distance when read at the filter's 0.06 m per pixel: the preset's targets.
AUTHORS_IMAGE = {0.5: 0.974, 1.2: 0.549, 2.0: 0.025}
# The same image at the paper's scale (Fig. 4: 2 x 2 m): 0.5 m is 16 pixels from the centre,
# grey level 0.76 along the axes; 1.2 m and 2.0 m lie outside the inscribed disc (1 m): 0.
PAPER_IMAGE = {0.5: 0.76, 1.2: 0.0, 2.0: 0.0}


@pytest.mark.parametrize(
    ("preset", "image"), [("authors_code", AUTHORS_IMAGE), ("paper", PAPER_IMAGE)]
)
def test_preset_detection_probabilities(preset: str, image: dict[float, float]) -> None:
    s = RFIDSensor(SensorConfig(preset=preset))  # type: ignore[arg-type]
    got = s.detection_probability(np.zeros(2), np.array([[d, 0.0] for d in image]))
    np.testing.assert_allclose(got, list(image.values()), atol=0.01)


def test_the_preset_sets_the_shape_and_explicit_fields_replace_it() -> None:
    authors = SensorConfig(preset="authors_code", fn=0.05)
    assert (authors.r50, authors.spread, authors.max_range) == (1.248, 0.386, 2.758)
    assert authors.fn == 0.05
    assert SensorConfig() == SensorConfig(preset="paper")
    assert (SensorConfig().r50, SensorConfig().max_range) == (0.64, 1.2)
    mixed = SensorConfig(preset="authors_code", max_range=2.0)
    assert (mixed.r50, mixed.max_range) == (1.248, 2.0)


def test_a_preset_survives_a_dump_and_can_be_changed_on_a_loaded_scenario() -> None:
    import acp_env

    cfg = acp_env.load_scenario("two_rooms")
    assert cfg.sensor.preset == "paper"
    assert acp_env.load_scenario(cfg.model_dump(mode="json")) == cfg
    changed = acp_env.load_scenario(cfg, {"sensor.preset": "authors_code"})
    assert (changed.sensor.r50, changed.sensor.max_range) == (1.248, 2.758)
    assert changed.sensor.occlusion is True  # the other fields stay
    kept = acp_env.load_scenario("two_rooms", {"sensor.r50": 0.7})
    assert acp_env.load_scenario(kept.model_dump(mode="json")).sensor.r50 == 0.7


def test_an_unknown_preset_names_the_field_and_the_choices() -> None:
    import acp_env

    with pytest.raises(
        acp_env.ScenarioError, match=r"sensor.preset: Input should be 'paper' or 'authors_code'"
    ):
        acp_env.load_scenario("two_rooms", {"sensor.preset": "authors"})


def test_visible_from_one_reader_is_line_of_sight() -> None:
    import acp_env

    floorplan = acp_env.parallel_env("two_rooms").unwrapped.floorplan
    s = sensor(occlusion=True, floorplan=floorplan)
    rng = np.random.default_rng(0)
    points = rng.uniform([-21.0, -5.0], [21.0, 6.0], (2000, 2))
    for robot in ([-1.4, 2.5], [-1.4, 4.3], [0.0, 0.0], [-1.4, 3.15], [19.6, -4.5]):
        xy = np.array(robot)
        expected = s.line_of_sight(np.broadcast_to(xy, points.shape), points)
        assert np.array_equal(s._visible(xy, points), expected)
