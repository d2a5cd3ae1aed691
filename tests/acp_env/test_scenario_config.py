"""Tests of acp_env.config: shipped scenarios, dotted overrides, errors that name the bad field.

(Named test_scenario_config.py, not test_config.py: tests/ is not a package, so test files in
different folders need distinct basenames, and tests/train/test_config.py exists.)
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pydantic
import pytest

import acp_env
from acp_env.config import (
    ScenarioConfig,
    ScenarioError,
    apply_overrides,
    config_dir,
    list_scenarios,
    load_scenario,
)

SCENARIOS = list_scenarios()


def test_the_paper_scenarios_are_shipped() -> None:
    assert {"two_rooms", "two_rooms_slow", "corridor", "hospital"} <= set(SCENARIOS)
    assert acp_env.list_scenarios() == SCENARIOS


@pytest.mark.parametrize("name", SCENARIOS)
def test_every_shipped_scenario_loads_by_name_and_by_path(name: str) -> None:
    cfg = load_scenario(name)
    assert isinstance(cfg, ScenarioConfig)
    assert cfg.name == name
    assert len(cfg.robots.starts) >= cfg.robots.count
    assert load_scenario(config_dir() / "scenarios" / f"{name}.yaml") == cfg
    assert load_scenario(str(config_dir() / "scenarios" / f"{name}.yaml")) == cfg


def test_shipped_scenarios_carry_the_paper_numbers() -> None:
    two = load_scenario("two_rooms")  # paper V-A
    assert (two.robots.count, two.robots.max_speed, two.filter.n_particles) == (4, 2.0, 1000)
    assert two.filter.sigma == 0.15
    assert (two.coordination.p_ini, two.coordination.p_end) == ((-25.0, 0.0), (25.0, 0.0))
    assert two.episode.mode == "clear"
    assert [r.accessible for r in two.map.rooms] == [True, False]
    slow = load_scenario("two_rooms_slow")  # paper V-A, Fig. 6
    assert (slow.robots.max_speed, slow.filter.sigma, slow.filter.n_particles) == (1.0, 0.05, 2000)
    hospital = load_scenario("hospital")  # paper V-B
    assert (hospital.robots.count, hospital.sensor.fn, hospital.sensor.fp) == (3, 0.05, 0.005)
    assert hospital.coordination.p_ini == (-45.0, 0.0)
    corridor = load_scenario("corridor")  # paper V-C
    assert (corridor.robots.count, corridor.filter.n_particles, corridor.filter.sigma) == (
        2,
        5000,
        0.05,
    )
    assert corridor.coordination.p_ini == (3.85, -14.1)
    assert corridor.coordination.p_end == (3.85, -13.9)


def test_two_rooms_is_the_authors_map() -> None:
    """prueba.bmp at commit 610bc33 (0.05 m/pixel, origin (-20.475, -11.5)) and the robot poses
    of maiss_4robots.world; the numbers of issue 10 (rounded there to 0.01 m)."""
    for name in ("two_rooms", "two_rooms_slow"):
        cfg = load_scenario(name)
        large, small = cfg.map.rooms
        assert (large.name, large.accessible, small.name, small.accessible) == (
            "large",
            True,
            "small",
            False,
        )
        assert (large.x, large.y) == ((-20.075, 19.725), (-4.6, 3.0))  # pixel edges
        assert (small.x, small.y) == ((-2.425, -0.375), (3.3, 5.25))
        assert (large.x[1] - large.x[0], large.y[1] - large.y[0]) == pytest.approx((39.8, 7.6))
        assert (small.x[1] - small.x[0], small.y[1] - small.y[0]) == pytest.approx((2.05, 1.95))
        assert small.y[0] - large.y[1] == pytest.approx(cfg.map.wall_thickness) == 0.3
        assert large.x[0] < small.x[0] < small.x[1] < large.x[1]  # above the large room
        assert cfg.map.doors == []  # closed on every side
        assert cfg.robots.starts[:4] == [(12.0, -2.0), (-14.0, -4.0), (-0.5, 0.0), (-2.5, -2.0)]
        assert len(cfg.robots.starts) == 8
        assert cfg.target.start_rooms == ["small"] and cfg.sensor.occlusion
    plan = acp_env.parallel_env("two_rooms").unwrapped.floorplan
    points = np.array([[-1.4, 3.15], [-1.4, 4.3], [-1.4, 2.9], [19.7, -4.55], [19.8, 0.0]])
    assert plan.is_valid(points).tolist() == [False, True, True, True, False]
    assert plan.is_accessible(points).tolist() == [False, False, True, True, False]


def test_two_rooms_end_keeps_the_first_layout() -> None:
    """The layout two_rooms had before issue 10: the small room past the right end."""
    cfg = load_scenario("two_rooms_end")
    large, small = cfg.map.rooms
    assert (large.x, large.y, small.x, small.y) == (
        (-20.0, 20.0),
        (-4.0, 4.0),
        (20.3, 22.3),
        (-1.0, 1.0),
    )
    assert cfg.robots.starts[:4] == [(-18.0, -3.0), (-18.0, -1.0), (-18.0, 1.0), (-18.0, 3.0)]
    assert (cfg.filter.n_particles, cfg.filter.sigma, cfg.robots.max_speed) == (1000, 0.15, 2.0)
    assert cfg.map.doors == [] and cfg.sensor.occlusion


def test_configs_are_frozen() -> None:
    cfg = load_scenario("two_rooms")
    with pytest.raises(pydantic.ValidationError):
        cfg.robots.count = 3


# --------------------------------------------------------------------------- overrides


def test_dotted_override_changes_only_that_field() -> None:
    base = load_scenario("two_rooms")
    cfg = load_scenario("two_rooms", overrides={"robots.count": 3, "episode.mode": "find"})
    assert cfg.robots.count == 3
    assert cfg.episode.mode == "find"
    assert cfg.robots.model_copy(update={"count": 4}) == base.robots
    assert cfg.map == base.map and cfg.filter == base.filter
    assert load_scenario("two_rooms") == base  # the shipped data were not mutated


def test_double_underscore_separates_like_a_dot() -> None:
    assert load_scenario("two_rooms", overrides={"robots__count": 2}).robots.count == 2


def test_override_of_a_list_item_and_of_a_block_missing_from_the_yaml() -> None:
    cfg = load_scenario("two_rooms", overrides={"robots.starts.0": [0.0, 0.5]})
    assert cfg.robots.starts[0] == (0.0, 0.5)
    cfg = load_scenario("hospital", overrides={"reward.time": 0.5})  # no reward block in the yaml
    assert cfg.reward.time == 0.5


def test_overrides_on_a_config_and_on_a_mapping(small_scenario_data: dict[str, Any]) -> None:
    base = load_scenario("two_rooms")
    assert load_scenario(base) is base
    assert load_scenario(base, overrides={"filter.n_particles": 7}).filter.n_particles == 7
    cfg = load_scenario(small_scenario_data, overrides={"robots.count": 1})
    assert cfg.robots.count == 1 and cfg.name == "small"


def test_apply_overrides_deep_copies() -> None:
    data = {"robots": {"count": 4, "starts": [[0.0, 0.0]]}}
    out = apply_overrides(data, {"robots.count": 1, "robots.starts.0": [1.0, 1.0]})
    assert out == {"robots": {"count": 1, "starts": [[1.0, 1.0]]}}
    assert data == {"robots": {"count": 4, "starts": [[0.0, 0.0]]}}


def test_env_factories_take_dotted_and_underscored_overrides() -> None:
    assert acp_env.parallel_env("two_rooms", **{"robots.count": 2}).possible_agents == [
        "robot_0",
        "robot_1",
    ]
    assert acp_env.parallel_env("two_rooms", robots__count=3).n_robots == 3
    assert acp_env.env("two_rooms", robots__count=1).possible_agents == ["robot_0"]


# --------------------------------------------------------------------------- errors


BAD_OVERRIDES: list[tuple[str, dict[str, Any], list[str]]] = [
    ("typo key", {"robots.cont": 3}, ["robots.cont", "unknown key", "count", "max_speed"]),
    ("typo block", {"robotz.count": 3}, ["robotz", "unknown key", "robots"]),
    (
        "typo in a list item",
        {"map.rooms.0.acessible": False},
        ["map.rooms[0].acessible", "accessible"],
    ),
    ("wrong type", {"robots.count": "many"}, ["robots.count", "integer", "'many'"]),
    ("negative target sigma", {"target.sigma": -0.1}, ["target.sigma", ">= 0", "-0.1"]),
    ("negative filter sigma", {"filter.sigma": -1.0}, ["filter.sigma", "greater than 0", "-1.0"]),
    (
        "no particles",
        {"filter.n_particles": 0},
        ["filter.n_particles", "greater than or equal to 1"],
    ),
    ("no robots", {"robots.count": 0}, ["robots.count", "greater than or equal to 1"]),
    ("more robots than starts", {"robots.count": 9}, ["robots.starts has 8", "robots.count is 9"]),
    ("start in a wall", {"robots.starts.0": [-20.1, 0.0]}, ["robots.starts[0]", "accessible room"]),
    ("start in the inaccessible room", {"robots.starts.0": [-1.4, 4.3]}, ["robots.starts[0]"]),
    ("start outside the map", {"robots.starts.0": [0.0, 50.0]}, ["robots.starts[0]", "large"]),
    ("start within a radius of a wall", {"robots.starts.0": [-19.8, 0.0]}, ["robots.starts[0]"]),
    ("starts overlap", {"robots.starts.1": [12.0, -2.3]}, ["robots.starts[1] overlaps"]),
    ("NaN start", {"robots.starts.0": [math.nan, 0.0]}, ["robots.starts[0]", "finite"]),
    ("p_ini == p_end", {"coordination.p_end": [-25.0, 0.0]}, ["coordination", "p_ini and p_end"]),
    ("fn + fp >= 1", {"sensor.fn": 0.6, "sensor.fp": 0.4}, ["sensor", "fn + fp must be < 1"]),
    ("fn = 1", {"sensor.fn": 1.0}, ["sensor.fn", "less than 1"]),
    ("range below r50", {"sensor.max_range": 0.5}, ["sensor", "max_range", "r50"]),
    (
        "unknown room in a door",
        {"map.doors": [{"rooms": ["large", "attic"], "at": 0.0}]},
        ["doors[0].rooms", "unknown room 'attic'", "large"],
    ),
    (
        "door joins a room to itself",
        {"map.doors": [{"rooms": ["large", "large"], "at": 0.0}]},
        ["doors[0].rooms", "two different rooms"],
    ),
    (
        "door without its position",
        {"map.doors": [{"rooms": ["large", "small"]}]},
        ["map.doors[0].at", "Field required"],
    ),
    ("unknown start room", {"target.start_rooms": ["attic"]}, ["target.start_rooms", "attic"]),
    ("unknown mode", {"episode.mode": "hunt"}, ["episode.mode", "'clear', 'find' or 'track'"]),
    ("tiny room", {"map.rooms.1.x": [20.3, 20.5]}, ["room 'small'", "0.5 m"]),
    ("duplicate room", {"map.rooms.1.name": "large"}, ["unique", "large"]),
]


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [pytest.param(o, e, id=i) for i, o, e in BAD_OVERRIDES],
)
def test_bad_values_raise_a_scenario_error_naming_the_field(
    overrides: dict[str, Any], expected: list[str]
) -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario("two_rooms", overrides=overrides)
    message = str(info.value).replace("greater than or equal to 0", ">= 0")
    assert message.startswith("scenario 'two_rooms' is invalid:")
    for text in expected:
        assert text in message, f"{text!r} not in {message!r}"
    assert isinstance(info.value, ValueError)  # ScenarioError is a ValueError


def test_every_bad_field_is_reported_at_once() -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario("two_rooms", overrides={"filter.n_particles": 0, "target.sigma": -1.0})
    assert "filter.n_particles" in str(info.value) and "target.sigma" in str(info.value)


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        ({"robots.count.x": 1}, ["override 'robots.count.x'", "robots.count is a value"]),
        ({"robots.starts.9": [0.0, 0.0]}, ["'9' is not an index of robots.starts", "list of 8"]),
        ({"robots.starts.first": [0.0, 0.0]}, ["'first' is not an index"]),
    ],
)
def test_bad_override_paths(overrides: dict[str, Any], expected: list[str]) -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario("two_rooms", overrides=overrides)
    for text in expected:
        assert text in str(info.value)


def test_unknown_scenario_name_lists_the_shipped_ones() -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario("three_rooms")
    assert "unknown scenario 'three_rooms'" in str(info.value)
    assert "two_rooms" in str(info.value) and "hospital" in str(info.value)
    with pytest.raises(ScenarioError, match="unknown scenario"):
        acp_env.parallel_env("three_rooms")


def test_bad_scenario_files(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="not found"):
        load_scenario(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("map: [unclosed\n")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_scenario(bad)
    listing = tmp_path / "list.yaml"
    listing.write_text("- 1\n- 2\n")
    with pytest.raises(ScenarioError, match="must hold a mapping"):
        load_scenario(listing)
    missing = tmp_path / "missing_blocks.yaml"
    missing.write_text("name: empty\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(missing)
    assert "scenario 'empty'" in str(info.value)
    for block in ("map", "robots", "target"):
        assert f"  {block}: Field required" in str(info.value)
