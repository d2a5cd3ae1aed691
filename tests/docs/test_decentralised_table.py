"""The README's decentralised tables (docs/decentralised/table.py) on a tiny results folder."""

from __future__ import annotations

import csv
import importlib.util
import json
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[2]
FIELDS = ["episode_id", "status", "scenario", "method", "seed", "completion_time_s",
          "extra_metrics", "comms.range", "comms.drop", "comms.latency"]  # fmt: skip


def _table() -> ModuleType:
    spec = importlib.util.spec_from_file_location("dec_table", ROOT / "docs/decentralised/table.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _folder(tmp_path: Path, times: dict[tuple[str, str, int], float | None]) -> Path:
    """A results folder with one ok row per (method, range, seed) at drop 0, latency 0."""
    with open(tmp_path / "episodes.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, FIELDS)
        writer.writeheader()
        for (method, rng, seed), t in times.items():
            writer.writerow({
                "episode_id": f"{method}-{rng}-{seed}", "status": "ok", "scenario": "two_rooms",
                "method": method, "seed": seed, "completion_time_s": "" if t is None else t,
                "extra_metrics": json.dumps({"mean_overlap_map_share": 0.5}),
                "comms.range": rng, "comms.drop": 0.0, "comms.latency": 0.0,
            })  # fmt: skip
    return tmp_path


def test_paired_differences_are_per_seed_over_the_seeds_both_methods_completed(
    tmp_path: Path,
) -> None:
    times = {
        ("pf_dwaa_own", "inf", 0): 100.0, ("pf_nodwaa", "inf", 0): 130.0,
        ("pf_dwaa_own", "inf", 1): 110.0, ("pf_nodwaa", "inf", 1): 100.0,
        ("pf_dwaa_own", "inf", 2): None, ("pf_nodwaa", "inf", 2): 50.0,  # own did not clear
        ("pf_dwaa_own", "5.0", 0): 200.0, ("pf_nodwaa", "5.0", 0): 150.0,
    }  # fmt: skip
    lines = _table().paired([_folder(tmp_path, times)]).splitlines()
    inf = next(line for line in lines if "| inf |" in line)
    # seeds 0 and 1: -30 and +10 -> mean -10, sample std 28.28; 2 pairs, own faster on 1
    assert "-10.0 ± 28.3 (2, 1)" in inf
    five = next(line for line in lines if "| 5.0 |" in line)
    assert five.split("|")[5].strip() == "—"  # one pair: no std
    assert lines.index(inf) < lines.index(five)  # ranges in the README's order


def test_pivot_counts_completed_episodes_and_reports_the_claimed_twice_share(
    tmp_path: Path,
) -> None:
    times = {("pf_dwaa_own", "inf", 0): 100.0, ("pf_dwaa_own", "inf", 1): None}
    text = _table().pivot([_folder(tmp_path, times)])
    row = next(line for line in text.splitlines() if "pf_dwaa_own" in line)
    assert "1/2, 100 s, 0.50" in row
    assert row.rstrip(" |").endswith("—")  # range 2.0 did not run
