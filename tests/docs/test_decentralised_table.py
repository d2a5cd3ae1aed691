"""The README's decentralised tables (docs/decentralised/table.py) on a tiny results folder."""

from __future__ import annotations

import csv
import importlib.util
import json
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[2]
FIELDS = ["episode_id", "status", "scenario", "method", "seed", "completion_time_s",
          "sim_time_s", "extra_metrics", "comms.range", "comms.drop", "comms.latency"]  # fmt: skip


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
                "sim_time_s": 600.0 if t is None else t,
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
    pooled = lines[-1]  # seeds 0, 1 at inf and seed 0 at 5 m: -30, +10, +50
    assert pooled.startswith("| two_rooms | all |")
    assert "+10.0 ± 40.0 (3, 1), sign test p = 1" in pooled


def test_censored_pairs_count_an_episode_that_did_not_complete_as_its_limit(
    tmp_path: Path,
) -> None:
    times = {
        ("pf_dwaa_own", "inf", 0): 100.0, ("pf_nodwaa", "inf", 0): 130.0,
        ("pf_dwaa_own", "inf", 1): None, ("pf_nodwaa", "inf", 1): 500.0,  # own: 600 s
        ("pf_dwaa_own", "inf", 2): 90.0, ("pf_nodwaa", "inf", 2): None,  # nodwaa: 600 s
    }  # fmt: skip
    table = _table()
    folder = _folder(tmp_path, times)
    inf = next(line for line in table.paired([folder]).splitlines() if "| inf |" in line)
    assert "-30.0 ± " not in inf and "(1, 1)" not in inf  # one pair only: no difference
    censored = table.paired([folder], censored=True).splitlines()
    inf = next(line for line in censored if "| inf |" in line)
    # -30, +100, -510 -> mean -146.7; 3 pairs, own faster on 2
    assert "-146.7 ± " in inf and "(3, 2)" in inf
    assert "sign test p = 1" in censored[-1]  # 2 faster, 1 slower: p = 1


def test_the_sign_test_is_exact_and_two_sided() -> None:
    sign_test = _table()._sign_test
    assert sign_test(10, 0) == 2 / 2**10
    assert sign_test(0, 10) == sign_test(10, 0)
    assert abs(sign_test(8, 2) - 2 * (1 + 10 + 45) / 2**10) < 1e-15
    assert sign_test(5, 5) == 1.0


def test_pivot_counts_completed_episodes_and_reports_the_claimed_twice_share(
    tmp_path: Path,
) -> None:
    times = {("pf_dwaa_own", "inf", 0): 100.0, ("pf_dwaa_own", "inf", 1): None}
    text = _table().pivot([_folder(tmp_path, times)])
    row = next(line for line in text.splitlines() if "pf_dwaa_own" in line)
    assert "1/2, 100 s, 0.50" in row
    assert row.rstrip(" |").endswith("—")  # range 2.0 did not run
