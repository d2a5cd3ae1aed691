"""The evaluation benchmark suite: record shapes and arithmetic, and one real timed run."""

from __future__ import annotations

import math

import pytest

from acp_eval import bench

WALL = {("local", 1): 10.0, ("local", 2): 6.0, ("ray", 2): 9.0}  # [s] per configuration


def test_records_and_ratios(monkeypatch: pytest.MonkeyPatch) -> None:
    def fake_time_run(experiment: dict, backend: str, workers: int) -> tuple[float, int]:
        one_step = experiment["episode"]["max_time"] < 1.0
        return (1.5 if one_step else WALL[(backend, workers)]), 24

    monkeypatch.setattr(bench, "time_run", fake_time_run)
    monkeypatch.setattr(bench, "_ray_available", lambda: True)
    records = bench.run(quick=True)
    by = {(r["name"], r["params"].get("backend"), r["params"].get("workers")): r for r in records}
    for rec in records:
        assert set(rec) == {"name", "value", "unit", "params"}
        assert math.isfinite(rec["value"]) and rec["value"] > 0
    assert by[("eval_episodes_per_min", "local", 1)]["value"] == pytest.approx(24 * 6.0)
    assert by[("eval_episodes_per_min", "local", 2)]["unit"] == "1/min"
    assert by[("eval_scaling_2_over_1", None, None)]["value"] == pytest.approx(10 / 6)
    assert by[("eval_ray_overhead_ratio", None, 2)]["value"] == pytest.approx(9 / 6)
    assert by[("eval_startup_s", "ray", 2)]["value"] == 1.5
    monkeypatch.setattr(bench, "_ray_available", lambda: False)
    assert not any(r["params"].get("backend") == "ray" for r in bench.run(quick=True))


def test_a_real_timed_run() -> None:
    experiment = bench._workload(1, max_time_s=2.0)
    assert experiment["seeds"] == 1 and experiment["traces"] is False
    elapsed, n = bench.time_run(experiment, "local", 2)
    assert n == 2 and 0 < elapsed < 60
