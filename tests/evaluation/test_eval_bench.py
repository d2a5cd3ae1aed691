"""The evaluation benchmark suite returns well-formed records (Ray left out: test_eval_ray)."""

from __future__ import annotations

import math

import pytest

from acp_env.evaluation import bench


def test_quick_suite_records(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(bench, "_ray_available", lambda: False)
    monkeypatch.setattr(bench, "_workload", lambda n_seeds: _small())
    records = bench.run(quick=True)
    names = [r["name"] for r in records]
    assert names == ["eval_episodes_per_min", "eval_episodes_per_min", "eval_scaling_2_over_1"]
    for rec in records:
        assert set(rec) == {"name", "value", "unit", "params"}
        assert math.isfinite(rec["value"]) and rec["value"] > 0
    assert [r["params"]["workers"] for r in records[:2]] == [1, 2]
    assert records[0]["unit"] == "1/min" and records[2]["unit"] == "ratio"


def _small() -> dict[str, object]:
    return {
        "name": "bench-test",
        "scenarios": [
            {
                "name": "two_rooms",
                "overrides": {
                    "robots.count": 2,
                    "filter.n_particles": 200,
                    "episode.max_time": 4.0,
                },
            }
        ],
        "methods": [{"name": "random"}],
        "seeds": 4,
        "snapshot": {"enabled": False},
    }
