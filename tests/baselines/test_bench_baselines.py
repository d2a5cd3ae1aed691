"""Tests of baselines.bench (the planners' records of ``acp bench``) and CLI smoke runs of the
planners through the real ``acp`` entry point (``python -m acp_env.cli``).
"""

from __future__ import annotations

import math
import subprocess
import sys
from importlib.metadata import entry_points
from pathlib import Path

import pytest

from baselines import bench

NAMES = {"allocate_us", "replan_ms", "episode_realtime_factor"}


@pytest.fixture(scope="module")
def records() -> list[dict]:
    return bench.run(quick=True)  # about 2 s


def test_records_have_the_documented_names_and_positive_values(records: list[dict]) -> None:
    assert {r["name"] for r in records} == NAMES
    units = {"allocate_us": "us", "replan_ms": "ms", "episode_realtime_factor": "x"}
    for r in records:
        assert set(r) == {"name", "value", "unit", "params"}
        assert isinstance(r["value"], float) and math.isfinite(r["value"]) and r["value"] > 0, r
        assert r["unit"] == units[r["name"]]


def test_allocate_records_cover_sizes_teams_and_variants(records: list[dict]) -> None:
    alloc = [r["params"] for r in records if r["name"] == "allocate_us"]
    keys = {(p["n_particles"], p["n_robots"], p["variant"]) for p in alloc}
    assert len(keys) == len(alloc)  # one record per setting
    assert keys == {
        (n, m, v) for n in (1000, 2000, 5000) for m in range(2, 9) for v in ("paper", "consistent")
    }


def test_replan_records_give_median_and_p95(records: list[dict]) -> None:
    replan = [r for r in records if r["name"] == "replan_ms"]
    by_setting: dict[tuple, dict[str, float]] = {}
    for r in replan:
        p = r["params"]
        assert p["n_robots"] == 4
        by_setting.setdefault((p["horizon"], p["n_particles"]), {})[p["stat"]] = r["value"]
    assert set(by_setting) == {(k, n) for k in (5, 20) for n in (1000, 2000)}
    for stats in by_setting.values():
        assert set(stats) == {"median", "p95"} and stats["p95"] >= stats["median"]


def test_realtime_record_runs_the_whole_episode(records: list[dict]) -> None:
    (r,) = [r for r in records if r["name"] == "episode_realtime_factor"]
    assert r["params"]["scenario"] == "two_rooms" and r["params"]["method"] == "pf_dwaa"
    assert r["params"]["sim_time_s"] == pytest.approx(20.0)
    assert r["value"] > 1.0  # PF-DWAA on two_rooms runs faster than real time


def test_the_suite_is_registered_for_acp_bench() -> None:
    (ep,) = [e for e in entry_points(group="acp_env.benchmarks") if e.name == "baselines"]
    assert ep.load() is bench.run


# ---------------------------------------------------------------------------- CLI smoke


def _acp(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "acp_env.cli", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def test_cli_render_writes_a_gif_of_pf_dwaa(tmp_path: Path) -> None:
    out = tmp_path / "x.gif"
    proc = _acp(
        "render",
        "two_rooms",
        "--method",
        "pf_dwaa",
        "--set",
        "episode.max_time=4",
        "--out",
        str(out),
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes()[:6] in (b"GIF87a", b"GIF89a")
    assert "mean_plan_ms" in proc.stdout and f"animation: {out}" in proc.stdout


def test_cli_demo_prints_the_planner_metrics(tmp_path: Path) -> None:
    proc = _acp("demo", "--no-gif", "--set", "episode.max_time=4", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "method pf_dwaa" in proc.stdout
    for key in (
        "sim_time_s",
        "mean_plan_ms",
        "p95_plan_ms",
        "n_plans",
        "max_overlap_particles",
        "unassigned_particles",
    ):
        assert key in proc.stdout
    assert list(tmp_path.iterdir()) == []  # --no-gif: nothing written


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (("--method", "no_such_method"), ["unknown policy 'no_such_method'", "pf_dwaa"]),
        (("--method", "pf_dwaa", "--option", "horizon=0"), ["horizon"]),
        (("--method", "pf_dwaa", "--option", "horizn=5"), ["policy 'pf_dwaa'", "horizn"]),
    ],
)
def test_cli_bad_method_or_option_is_one_clean_error(
    tmp_path: Path, args: tuple[str, ...], words: list[str]
) -> None:
    proc = _acp(
        "render",
        "two_rooms",
        *args,
        "--set",
        "episode.max_time=2",
        "--out",
        str(tmp_path / "y.gif"),
        cwd=tmp_path,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("acp render: error:"), proc.stderr
    assert "Traceback" not in proc.stderr
    for word in words:
        assert word in lines[0]
    assert not (tmp_path / "y.gif").exists()
