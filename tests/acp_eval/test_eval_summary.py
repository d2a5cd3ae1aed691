"""Summary statistics and tables, and the plots, on hand-made results."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from acp_eval.plots import plot_all
from acp_eval.results import EpisodeLog, columns_for, load_rows
from acp_eval.summary import group_rows, metric_stats, parameter_columns, write_summary


def test_student_t_interval() -> None:
    st = metric_stats(np.array([1.0, 2.0, 3.0, 4.0, np.nan]))
    assert st.n == 4 and st.mean == 2.5 and st.median == 2.5
    assert st.std == pytest.approx(np.std([1, 2, 3, 4], ddof=1))
    half = 3.182446305284263 * st.std / 2.0  # t(0.975, 3) * s / sqrt(4)
    assert (st.ci95_low, st.ci95_high) == pytest.approx((2.5 - half, 2.5 + half))


def test_wilson_interval_for_rates() -> None:
    st = metric_stats(np.array([1.0] * 8 + [0.0] * 2), binary=True)
    assert st.mean == 0.8
    assert (st.ci95_low, st.ci95_high) == pytest.approx((0.4901625, 0.9433178), abs=1e-6)
    all_ok = metric_stats(np.ones(5), binary=True)
    assert all_ok.ci95_high == pytest.approx(1.0) and all_ok.ci95_low < 1.0


def test_degenerate_groups() -> None:
    assert metric_stats(np.array([])).n == 0 and math.isnan(metric_stats(np.array([])).mean)
    one = metric_stats(np.array([7.0]))
    assert one.mean == 7.0 and math.isnan(one.std) and math.isnan(one.ci95_low)


def make_results(out: Path) -> None:
    """A sweep: 2 methods x horizon 5/10 x robots 1/2 x 3 seeds, one error, one not completed."""
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    with EpisodeLog(out / "episodes.csv", columns_for(["robots.count", "horizon"])) as log:
        for method in ("pf_dwaa", "pf_nodwaa"):
            for horizon in (5, 10):
                for m in (1, 2):
                    for seed in range(3):
                        done = not (method == "pf_nodwaa" and seed == 2)
                        row = {
                            "episode_id": f"{method}-{horizon}-{m}-{seed}",
                            "status": "ok",
                            "scenario": "two_rooms",
                            "method": method,
                            "policy": method,
                            "mode": "clear",
                            "seed": seed,
                            "n_robots": m,
                            "horizon": horizon,
                            "robots.count": m,
                            "success": done,
                            "completion_time_s": (100 / m + horizon + rng.normal())
                            if done
                            else math.nan,
                            "mean_plan_ms": horizon * 1.5,
                            "collisions_robot_robot": m - 1,
                        }
                        if method == "pf_dwaa" and horizon == 10 and m == 2 and seed == 0:
                            row = {
                                **row,
                                "status": "error",
                                "message": "boom",
                                "completion_time_s": None,
                                "success": None,
                            }
                        log.write(row)


def test_summary_tables(tmp_path: Path) -> None:
    make_results(tmp_path)
    header, rows = load_rows(tmp_path)
    params = parameter_columns(header, rows)
    assert params == ["horizon", "robots.count"]
    groups = group_rows(rows, params)
    assert len(groups) == 2 * 2 * 2
    assert [(g.params["horizon"], g.params["robots.count"], g.method) for g in groups[:3]] == [
        (5, 1, "pf_dwaa"),
        (5, 1, "pf_nodwaa"),
        (5, 2, "pf_dwaa"),
    ]
    csv_path, md_path = write_summary(tmp_path)
    with csv_path.open() as f:
        table = list(csv.DictReader(f))
    assert len(table) == 8
    first = table[0]
    assert first["n"] == "3" and first["n_error"] == "0" and float(first["success_rate"]) == 1.0
    for stat in ("n", "mean", "std", "median", "ci95_low", "ci95_high"):
        assert f"completion_time_s_{stat}" in first
    broken = next(
        t
        for t in table
        if t["method"] == "pf_dwaa" and t["horizon"] == "10" and t["robots.count"] == "2"
    )
    assert (broken["n"], broken["n_error"]) == ("2", "1")
    partial = next(t for t in table if t["method"] == "pf_nodwaa")
    assert float(partial["success_rate"]) == pytest.approx(2 / 3)
    assert partial["completion_time_s_n"] == "2"  # averaged over the completed episodes
    md = md_path.read_text()
    assert "## two_rooms — mode `clear`" in md and "| pf_nodwaa | 5 | 1 | 3 | 2/3 |" in md
    assert "(+1 errors)" in md


def test_plots_of_a_sweep(tmp_path: Path) -> None:
    make_results(tmp_path)
    names = {p.name for p in plot_all(tmp_path)}
    assert names == {
        "completion_time_vs_horizon_two_rooms_clear.png",
        "completion_time_vs_robots_two_rooms_clear.png",
    }
    for name in names:
        assert (tmp_path / "plots" / name).stat().st_size > 10_000
