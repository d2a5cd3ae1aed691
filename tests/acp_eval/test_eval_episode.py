"""One episode in a worker: the row, the trace, errors as rows, the door-guarding metric."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import acp_env
from acp_env.maps import FloorPlan
from acp_eval.config import load_experiment
from acp_eval.episode import TraceRecorder, guard_rooms, guards_distinct_doors, run_spec
from acp_eval.results import METRIC_COLUMNS, SPEC_COLUMNS
from acp_eval.specs import EpisodeSpec, expand


def floorplan(name: str) -> FloorPlan:
    return FloorPlan(acp_env.load_scenario(name).map)


def tiny_spec(**options: object) -> EpisodeSpec:
    config = load_experiment(
        {
            "scenarios": [
                {
                    "name": "two_rooms",
                    "overrides": {
                        "robots.count": 2,
                        "episode.max_time": 4.0,
                        "filter.n_particles": 200,
                    },
                }
            ],
            "methods": [{"name": "random", **options}],
            "seeds": 1,
            "traces": True,
        }
    ).config
    return expand(config, ".")[0]


def test_guarding_distinct_doors_in_the_corridor() -> None:
    fp = floorplan("corridor")  # room_a's door at (5.0, -20), room_b's at (2.7, -8)
    at_doors = np.array([[4.4, -20.0], [3.3, -8.0]])
    assert guards_distinct_doors(fp, at_doors, 3.0) == 1.0
    assert guards_distinct_doors(fp, at_doors[::-1], 3.0) == 1.0
    assert guards_distinct_doors(fp, np.array([[4.4, -20.0], [4.0, -19.0]]), 3.0) == 0.0
    assert guards_distinct_doors(fp, np.array([[4.4, -20.0], [3.8, -14.0]]), 3.0) == 0.0
    assert guards_distinct_doors(fp, at_doors, 0.5) == 0.0  # too far for a 0.5 m radius
    rooms = guard_rooms(fp, at_doors, 3.0)
    assert [fp.room_names[r] for r in rooms if r is not None] == ["room_a", "room_b"]


def test_guarding_is_not_applicable_without_enough_closed_rooms() -> None:
    assert math.isnan(guards_distinct_doors(floorplan("corridor"), np.array([[4.4, -20.0]]), 3))
    assert math.isnan(guards_distinct_doors(floorplan("two_rooms"), np.zeros((2, 2)), 3.0))
    assert math.isnan(guards_distinct_doors(floorplan("hospital"), np.zeros((3, 2)), 3.0))


def test_run_spec_returns_a_full_row_and_a_trace() -> None:
    spec = tiny_spec()
    outcome = run_spec(spec)
    row = outcome.row
    assert row["status"] == "ok" and row["message"] == ""
    assert set(SPEC_COLUMNS) <= set(row)
    assert set(METRIC_COLUMNS) <= set(row)
    assert row["episode_id"] == spec.episode_id and row["n_robots"] == 2
    assert row["steps"] == 20 and row["success"] == 0  # 4 s at 0.2 s, not cleared
    assert json.loads(row["options"]) == {} and "episode.max_time" in json.loads(row["overrides"])
    trace = outcome.trace
    assert trace is not None
    assert set(trace) == {"time_s", "entropy", "accessible_mass", "detections"}
    assert len(trace["time_s"]) == 21  # the reset, then every step
    assert trace["time_s"][0] == 0.0 and np.all(np.diff(trace["time_s"]) > 0)
    assert trace["accessible_mass"][-1] == pytest.approx(row["final_accessible_mass"])


def test_run_spec_is_reproducible() -> None:
    a, b = run_spec(tiny_spec()).row, run_spec(tiny_spec()).row
    for key in ("final_entropy", "collisions_robot_wall", "team_return", "steps"):
        assert a[key] == b[key]


def test_a_failing_episode_becomes_an_error_row() -> None:
    outcome = run_spec(tiny_spec(hold_s=-1.0))
    assert outcome.row["status"] == "error"
    assert "hold_s must be > 0" in outcome.row["message"]
    assert "\n" not in outcome.row["message"]
    assert outcome.row["method"] == "random" and outcome.trace is None


def test_trace_recorder_finds_the_clear_time() -> None:
    class FakeEnv:
        sim_time = 0.0

    env, rec = FakeEnv(), TraceRecorder(clear_threshold=0.1)
    for t, mass in [(0.0, 1.0), (0.2, 0.5), (0.4, 0.05), (0.6, 0.2)]:
        env.sim_time = t
        rec(
            env,
            {
                "robot_0": {"accessible_mass": mass, "entropy": 1.0, "detected": t == 0.2},
                "robot_1": {"accessible_mass": mass, "entropy": 1.0, "detected": False},
            },
        )
    assert rec.clear_time_s == 0.4
    assert rec.arrays()["detections"].tolist() == [0, 1, 0, 0]
