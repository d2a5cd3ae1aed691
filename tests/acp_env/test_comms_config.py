"""The belief, comms and failure blocks of a scenario: defaults, validation, clear errors."""

from __future__ import annotations

import math

import pytest

from acp_env.config import ScenarioError, config_dir, load_scenario


def test_defaults_are_the_paper_setting() -> None:
    cfg = load_scenario("two_rooms")
    assert cfg.belief.mode == "shared"
    assert cfg.comms.range == math.inf and cfg.comms.drop == 0.0 and cfg.comms.latency == 0.0
    assert cfg.comms.fusion == "readings"
    assert cfg.comms.hops == 1 and cfg.comms.liveness == "heard"  # direct links, plain timeout
    assert cfg.robots.failures == [] and cfg.robots.failure_rate == 0.0


def test_blocks_are_frozen() -> None:
    cfg = load_scenario("two_rooms", overrides={"belief.mode": "decentralised"})
    with pytest.raises(ValueError):
        cfg.comms.drop = 0.5  # type: ignore[misc]


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"belief.mode": "central"}, "belief.mode"),
        ({"comms.drop": 1.5}, "comms.drop"),
        ({"comms.range": 0.0}, "comms.range"),
        ({"comms.range": math.nan}, "comms.range"),
        ({"comms.latency": -1.0}, "comms.latency"),
        ({"comms.bandwidth": 0}, "comms.bandwidth"),
        ({"comms.fusion": "consensus"}, "comms.fusion"),
        ({"comms.hops": 0}, "comms.hops"),
        ({"comms.hops": 2.5}, "comms.hops"),
        ({"comms.liveness": "never"}, "comms.liveness"),
        ({"comms.cell": 0.0}, "comms.cell"),
        ({"comms.cell": 0.001}, "comms.cell = 0.001 m makes a"),
        ({"comms.speed": 1.0}, "expected one of: range, line_of_sight, period"),
        ({"belief.mode": "decentralised", "comms.period": 0.3}, "comms.period = 0.3 s must be"),
        ({"robots.failures": [{"robot": 4, "at_s": 1.0}]}, "robots.failures[0].robot = 4"),
        (
            {"robots.failures": [{"robot": 1, "at_s": 1.0}, {"robot": 1, "at_s": 2.0}]},
            "robot 1 is listed twice",
        ),
        ({"robots.failures": [{"robot": 1, "at_s": -1.0}]}, "robots.failures[0].at_s"),
        ({"robots.failures": [{"robot": 1}]}, "robots.failures[0].at_s"),
        ({"robots.failure_rate": -0.1}, "robots.failure_rate"),
    ],
)
def test_bad_values_name_the_field(overrides: dict, message: str) -> None:
    with pytest.raises(ScenarioError) as err:
        load_scenario("two_rooms", overrides=overrides)
    assert message in str(err.value)


def test_period_is_only_checked_in_decentralised_mode() -> None:
    """A shared-belief scenario never reads the comms block, so a dt change cannot break it."""
    cfg = load_scenario("two_rooms", overrides={"episode.dt": 0.3})
    assert cfg.comms.period == 0.2
    ok = load_scenario("two_rooms", overrides={"belief.mode": "decentralised", "comms.period": 1.0})
    assert ok.comms.period == 1.0


def test_infinite_range_from_yaml_text(tmp_path) -> None:
    text = (config_dir() / "scenarios" / "two_rooms.yaml").read_text()
    path = tmp_path / "s.yaml"
    path.write_text(text + "\nbelief: {mode: decentralised}\ncomms: {range: .inf, drop: 0.3}\n")
    cfg = load_scenario(path)
    assert cfg.comms.range == math.inf and cfg.comms.drop == 0.3
