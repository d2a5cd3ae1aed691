"""The ``train`` benchmark suite: record shape, on a tiny budget."""

from __future__ import annotations

from typing import Any

import pytest

import train.bench
from train.bench import measure, run

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")


def test_measure_on_a_tiny_budget() -> None:
    m = measure(0, n_rollouts=2, n_steps=4, config="smoke")
    assert m["agent_steps_per_s"] > 0 and m["rollout_agent_steps_per_s"] > 0
    assert 0 < m["update_fraction"] < 1 and m["vecenv_agent_steps_per_s"] > 0
    assert m["slots"] == 8 and m["n_steps"] == 4


def test_run_returns_acp_bench_records(monkeypatch: pytest.MonkeyPatch) -> None:
    def fake(workers: int, **kw: Any) -> dict[str, float]:
        return {
            "agent_steps_per_s": 3000.0 + workers,
            "rollout_agent_steps_per_s": 5000.0,
            "update_fraction": 0.5,
            "vecenv_agent_steps_per_s": 8000.0,
            "copies": 16,
            "slots": 64,
            "n_steps": 128,
            "n_epochs": 2,
            "batch_size": 1024,
        }

    monkeypatch.setattr(train.bench, "measure", fake)
    records = run(quick=True)
    assert all(set(r) == {"name", "value", "unit", "params"} for r in records)
    main = [r for r in records if r["name"] == "train_agent_steps_per_s"]
    assert [r["params"]["workers"] for r in main] == [0, 1, 2]
    assert main[2]["value"] == 3002.0 and main[2]["params"]["n_robots"] == 4
