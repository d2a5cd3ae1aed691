"""Paper V-A's completion time by the paper's own definition, for noPF-noDWAA.

The paper defines completion as "the time that the team of robots needs to be confident that
the target is not in the accessible zone". With one shared filter (PF-DWAA) that is the shared
filter's clearing, the project's yardstick for every method. noPF-noDWAA's robots have no common
belief: each is confident when its *own* filter clears. ``two_rooms_team_confident.yaml`` runs
noPF-noDWAA on past the shared filter's clearing (mode track, 1200 s) and records when the first
and the last robot's own filter cleared (``extra_metrics``). This script prints, seed by seed,
that run beside PF-DWAA's completion from ``two_rooms_methods`` (clear mode), checks that the
track run's shared clearing equals the clear-mode episode's completion (the same episodes up to
there), and compares PF-DWAA with the first confident robot seed by seed (a sign test: a robot
not confident by the limit counts as slower than a PF-DWAA run that completed).

    python docs/reproduction/team_confident.py runs/two_rooms_team_confident/episodes.csv \
        runs/two_rooms_methods/episodes.csv
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path

import numpy as np


def _rows(path: Path, method: str) -> dict[int, dict[str, str]]:
    """The ok rows of ``method`` on two_rooms in one episodes.csv, by seed."""
    with path.open(newline="") as handle:
        return {
            int(r["seed"]): r
            for r in csv.DictReader(handle)
            if r["status"] == "ok" and r["method"] == method and r["scenario"] == "two_rooms"
        }


def _time(value: object) -> float | None:
    if value in (None, "", "None", "nan"):
        return None
    number = float(value)  # type: ignore[arg-type]
    return None if math.isnan(number) else number


def _text(value: float | None, limit: float) -> str:
    return f"{value:.1f}" if value is not None else f"> {limit:.0f}"


def _mean(values: list[float]) -> str:
    if not values:
        return "—"
    std = float(np.std(values, ddof=1)) if len(values) > 1 else 0.0
    return f"{np.mean(values):.1f} ± {std:.1f} (n = {len(values)})"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("team_confident", type=Path, help="episodes.csv of the track run")
    parser.add_argument("methods", type=Path, help="episodes.csv with pf_dwaa and nopf_nodwaa")
    args = parser.parse_args(argv)
    track = _rows(args.team_confident, "nopf_nodwaa")
    clear = _rows(args.methods, "nopf_nodwaa")
    dwaa = _rows(args.methods, "pf_dwaa")
    print(
        "| seed | PF-DWAA completion [s] | noPF-noDWAA: shared filter clear [s] "
        "| first robot's own filter clear [s] | last robot's [s] |"
    )
    print("|---|---|---|---|---|")
    firsts, lasts, censored, faster = [], [], [], []
    for seed in sorted(track):
        row = track[seed]
        limit = float(row["sim_time_s"])  # the track run goes on to its time limit
        extra = json.loads(row["extra_metrics"] or "{}")
        first = _time(extra.get("own_belief_clear_time_s_first"))
        last = _time(extra.get("own_belief_clear_time_s_last"))
        shared = _time(row["clear_time_s"])
        if seed in clear:  # the same episode up to the shared clearing
            expected = _time(clear[seed]["completion_time_s"])
            if expected is not None and shared is not None and abs(shared - expected) > 1e-6:
                raise SystemExit(
                    f"seed {seed}: the track run cleared at {shared}, clear mode {expected}"
                )
        ours = _time(dwaa[seed]["completion_time_s"]) if seed in dwaa else None
        ours_text = _text(ours, 600) if seed in dwaa else "not run"
        if first is not None:
            firsts.append(first)
        censored.append(limit if first is None else first)
        if ours is not None:  # a first robot not confident by the limit is slower than ours
            faster.append(first is None or ours < first)
        if last is not None:
            lasts.append(last)
        print(
            f"| {seed} | {ours_text} | {_text(shared, limit)} | {_text(first, limit)} "
            f"| {_text(last, limit)} |"
        )
    print()
    print(f"first robot confident: {len(firsts)}/{len(track)} seeds, {_mean(firsts)} s")
    print(f"every robot confident: {len(lasts)}/{len(track)} seeds, {_mean(lasts)} s")
    print(
        f"first robot confident, mean over every seed, a seed without one counted at the limit "
        f"(a lower bound): {np.mean(censored):.1f} s"
    )
    if faster:
        from scipy.stats import binomtest

        wins = int(sum(faster))
        print(
            f"PF-DWAA completed before noPF-noDWAA's first confident robot on {wins} of "
            f"{len(faster)} seeds (sign test p = {binomtest(wins, len(faster)).pvalue:.2g})"
        )


if __name__ == "__main__":
    main()
