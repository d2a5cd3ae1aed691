"""The V-A methods table of REPRODUCTION.md from one or more ``episodes.csv`` files.

One row per (scenario, method) over the episodes that ran (status ok): the seeds, how many
cleared, completion time mean ± std (min–max) over those that cleared, robot–robot and
robot–wall contacts, the belief mass left in the large room at the end, plan time per robot,
and, for private beliefs (noPF-noDWAA), the mass the least and the most sure robot's own belief
still put in the large room at the end (``extra_metrics``). Where the run saved traces
(``traces/EPISODE_ID.npz``), over the episodes that cleared: when the large room's mass first
fell below 50 % (from then on the closed room holds most of the belief), the time from there to
2 % (the rest of the sweep) and from 2 % to completion (the end game).
Rows of the same (scenario, method, seed) in several files must agree (episodes are
deterministic); the first is kept.

    python docs/reproduction/va_table.py runs/two_rooms_dwaa_variants/episodes.csv ...
    python docs/reproduction/va_table.py --paired pf_dwaa nopf_nodwaa runs/*/episodes.csv

``--paired A B``: instead of the table, A against B on the seeds both cleared in scenario
``two_rooms``: in how many A was faster, the median and mean of A − B, and the Wilcoxon
signed-rank test's p-value.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np

HALF = 0.5  # large-room mass below which the closed room holds most of the belief
SWEPT = 0.02  # large-room mass at which the sweep is over and the end game begins


def _seeds(seeds: list[int]) -> str:
    """'0–4, 7' style ranges of sorted seeds."""
    out: list[str] = []
    ordered = sorted(seeds)
    start = prev = ordered[0]
    for s in [*ordered[1:], None]:
        if s is not None and s == prev + 1:
            prev = s
            continue
        out.append(f"{start}" if start == prev else f"{start}–{prev}")
        if s is not None:
            start = prev = s
    return ", ".join(out)


def _stats(values: list[float], digits: int = 1) -> str:
    if not values:
        return "—"
    mean = sum(values) / len(values)
    if len(values) == 1:
        return f"{mean:.{digits}f}"
    std = math.sqrt(sum((v - mean) ** 2 for v in values) / (len(values) - 1))
    return f"{mean:.{digits}f} ± {std:.{digits}f}"


def _number(text: str) -> float | None:
    return float(text) if text not in ("", "None", "nan") else None


def _crossings(folder: Path, episode_id: str) -> tuple[float, float] | None:
    """[s] when the episode's large-room mass first fell below :data:`HALF` and :data:`SWEPT`,
    from its trace (None without a trace or if it never did)."""
    trace = folder / "traces" / f"{episode_id}.npz"
    if not trace.exists():
        return None
    with np.load(trace) as data:
        times = []
        for level in (HALF, SWEPT):
            below = np.flatnonzero(data["accessible_mass"] < level)
            if not below.size:
                return None
            times.append(float(data["time_s"][below[0]]))
        return times[0], times[1]


def _paired(rows: dict[tuple[str, str], dict[int, dict[str, str]]], a: str, b: str) -> None:
    """Print A against B, seed by seed, over the two_rooms seeds both cleared."""
    from scipy.stats import wilcoxon

    first, second = rows[("two_rooms", a)], rows[("two_rooms", b)]
    pairs = [
        (x, y)
        for seed in sorted(set(first) & set(second))
        if (x := _number(first[seed]["completion_time_s"])) is not None
        and (y := _number(second[seed]["completion_time_s"])) is not None
    ]
    diff = np.array([x - y for x, y in pairs])
    print(
        f"{a} - {b} on {len(pairs)} seeds both cleared: {a} faster on {int((diff < 0).sum())}, "
        f"median {np.median(diff):+.1f} s, mean {diff.mean():+.1f} s, "
        f"Wilcoxon signed-rank p = {wilcoxon(diff).pvalue:.2f}"
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("csv", nargs="+", type=Path)
    parser.add_argument("--paired", nargs=2, metavar=("A", "B"), help="compare two methods")
    args = parser.parse_args(argv)
    rows: dict[tuple[str, str], dict[int, dict[str, str]]] = defaultdict(dict)
    for path in args.csv:
        with path.open(newline="") as handle:
            for row in csv.DictReader(handle):
                if row["status"] != "ok":
                    continue
                row["_folder"] = str(path.parent)
                rows[(row["scenario"], row["method"])].setdefault(int(row["seed"]), row)
    if args.paired:
        _paired(rows, *args.paired)
        return
    print(
        "| scenario | method | seeds | cleared | completion time [s], mean ± std (min–max) "
        "| robot–robot contacts | robot–wall contacts | large-room mass left at the end "
        "| plan time per robot [ms] | own beliefs' large-room mass at the end, min / max "
        "| below 50 % at [s] | 50 % to 2 % [s] | end game: 2 % to cleared [s] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for (scenario, method), by_seed in rows.items():
        episodes = list(by_seed.values())
        times = [
            float(r["completion_time_s"])
            for r in episodes
            if _number(r["completion_time_s"]) is not None
        ]
        span = f" ({min(times):.1f}–{max(times):.1f})" if times else ""
        own = [json.loads(r["extra_metrics"] or "{}") for r in episodes]
        own_min = [
            o["own_belief_accessible_mass_min"]
            for o in own
            if o.get("own_belief_accessible_mass_min") is not None
        ]
        own_max = [
            o["own_belief_accessible_mass_max"]
            for o in own
            if o.get("own_belief_accessible_mass_max") is not None
        ]
        own_text = (
            f"{_stats(own_min, 2)} / {_stats(own_max, 2)} (n={len(own_min)})" if own_min else "—"
        )
        plan = [v for r in episodes if (v := _number(r["mean_plan_ms"])) is not None]
        halves, sweeps, ends = [], [], []
        for r in episodes:
            done = _number(r["completion_time_s"])
            crossed = _crossings(Path(r["_folder"]), r["episode_id"])
            if done is not None and crossed is not None:
                halves.append(crossed[0])
                sweeps.append(crossed[1] - crossed[0])
                ends.append(done - crossed[1])
        print(
            f"| {scenario} | {method} | {_seeds(list(by_seed))} | {len(times)}/{len(episodes)} "
            f"| {_stats(times)}{span} "
            f"| {_stats([float(r['collisions_robot_robot']) for r in episodes])} "
            f"| {_stats([float(r['collisions_robot_wall']) for r in episodes])} "
            f"| {_stats([float(r['final_accessible_mass']) for r in episodes], 3)} "
            f"| {_stats(plan)} | {own_text} "
            f"| {_stats(halves)} | {_stats(sweeps)} | {_stats(ends)} |"
        )


if __name__ == "__main__":
    main()
