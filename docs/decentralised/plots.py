"""The decentralised-belief figures of the README from ``acp eval`` results folders (issue 15).

    python docs/decentralised/plots.py runs/decentralised [runs/decentralised_hospital ...] \
        [--failures runs/failures] --out docs/decentralised

The folders of the decentralised sweep, the failures run (optional) and the output folder.
Writes, into the output folder, per scenario of the sweep:

* ``completion_vs_range_SCENARIO.png``: completion time [s] (clear mode: cleared; find mode:
  the first true detection) against ``comms.range``, one line per method × (drop, latency); an
  episode that did not complete counts as the episode limit (the value is then a lower bound),
  and each point is labelled with the completed share k/n;
* ``overlap_vs_range_SCENARIO.png``: the share of the accessible map two robots claim at once
  (``mean_overlap_map_share``, mean over a run's allocation rounds), same lines;

and with ``--failures``:

* ``completion_after_failure.png``: completion time per failure scenario (none, one, two
  robots failing at 60 s; shared and decentralised beliefs), bars with the cleared share.

Matplotlib's object API only; means over seeds, error bars ± one standard deviation.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import statistics
from collections import defaultdict
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

RANGES = ["inf", "10.0", "5.0", "2.0"]


def rows_of(folder: Path) -> list[dict[str, Any]]:
    """The ok rows of ``folder/episodes.csv`` that belong to its experiment, extras merged."""
    with open(folder / "episodes.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["status"] == "ok"]
    meta = json.loads((folder / "meta.json").read_text())
    wanted = set(meta.get("episode_ids", [])) or {r["episode_id"] for r in rows}
    out = []
    for r in rows:
        if r["episode_id"] in wanted:
            out.append({**r, **json.loads(r["extra_metrics"] or "{}")})
    return out


def number(value: Any) -> float | None:
    if value in (None, ""):
        return None
    x = float(value)
    return None if math.isnan(x) else x


def censored_time(row: dict[str, Any]) -> float:
    """Completion time [s], the episode's simulated length when it did not clear."""
    t = number(row["completion_time_s"])
    return t if t is not None else float(row["sim_time_s"])


def mean_sd(values: list[float]) -> tuple[float, float]:
    return statistics.fmean(values), statistics.stdev(values) if len(values) > 1 else 0.0


def sweep(rows: list[dict[str, Any]], metric: str, ylabel: str, out: Path, censor: bool) -> None:
    lines: dict[str, dict[str, list[dict[str, Any]]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        key = f"{r['method']}, drop {r['comms.drop']}, latency {r['comms.latency']} s"
        lines[key][r["comms.range"]].append(r)
    # a colour per network (drop, latency), a line style per method
    methods = sorted({str(r["method"]) for r in rows})
    networks = sorted({(str(r["comms.drop"]), str(r["comms.latency"])) for r in rows})
    fig = Figure(figsize=(7.0, 3.6))
    ax = fig.add_subplot()
    for k, (name, points) in enumerate(sorted(lines.items())):
        sample = next(iter(points.values()))[0]
        colour = f"C{networks.index((str(sample['comms.drop']), str(sample['comms.latency'])))}"
        style = ["-", "--", ":", "-."][methods.index(str(sample["method"])) % 4]
        xs, ys, es, labels = [], [], [], []
        for x, rng in enumerate(RANGES):
            group = points.get(rng, [])
            if censor:
                values = [censored_time(r) for r in group]
            else:
                values = [v for v in (number(r.get(metric)) for r in group) if v is not None]
            if not values:
                continue
            m, sd = mean_sd(values)
            xs.append(x + (k - len(lines) / 2) * 0.03)
            ys.append(m)
            es.append(sd)
            cleared = sum(number(r["completion_time_s"]) is not None for r in group)
            labels.append(f"{cleared}/{len(group)}")
        line = ax.errorbar(
            xs, ys, yerr=es, fmt="o", ls=style, color=colour, capsize=2, lw=1, ms=3, label=name
        )
        if censor:
            for px, py, text in zip(xs, ys, labels, strict=True):
                ax.annotate(
                    text,
                    (px, py),
                    fontsize=5,
                    color=line[0].get_color(),
                    xytext=(2, 2),
                    textcoords="offset points",
                )
    ax.set_xticks(range(len(RANGES)), ["inf" if r == "inf" else f"{float(r):g}" for r in RANGES])
    ax.set_xlabel("comms.range [m]")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=5, ncol=2)
    fig.tight_layout()
    fig.savefig(out, dpi=200)


def failures(rows: list[dict[str, Any]], out: Path) -> None:
    groups: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        groups[r["scenario"]].append(r)
    order = [
        s
        for s in ("shared_none", "shared_one", "shared_two", "dec_none", "dec_one", "dec_two")
        if s in groups
    ]
    fig = Figure(figsize=(5.0, 3.0))
    ax = fig.add_subplot()
    for x, name in enumerate(order):
        values = [censored_time(r) for r in groups[name]]
        m, sd = mean_sd(values)
        ax.bar(x, m, yerr=sd, capsize=2, color="C0" if name.startswith("shared") else "C1")
        cleared = sum(number(r["completion_time_s"]) is not None for r in groups[name])
        ax.annotate(
            f"{cleared}/{len(values)}",
            (x, m),
            ha="center",
            fontsize=6,
            xytext=(0, 3),
            textcoords="offset points",
        )
    ax.set_xticks(range(len(order)), order, fontsize=6)
    ax.set_ylabel("completion time [s]\n(not cleared: the 600 s limit)")
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    fig.savefig(out, dpi=200)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweeps", nargs="+", type=Path, help="results folders of the sweep")
    parser.add_argument("--failures", type=Path, help="results folder of failures.yaml")
    parser.add_argument("--out", type=Path, required=True, help="folder the figures go to")
    args = parser.parse_args(argv)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    by_scenario: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for folder in args.sweeps:
        for r in rows_of(folder):
            by_scenario[r["scenario"]].append(r)
    for scenario, rows in sorted(by_scenario.items()):
        sweep(
            rows,
            "completion_time_s",
            f"{scenario}: completion time [s]\n(not completed: the limit)",
            out / f"completion_vs_range_{scenario}.png",
            censor=True,
        )
        sweep(
            rows,
            "mean_overlap_map_share",
            f"{scenario}: map claimed twice [share]",
            out / f"overlap_vs_range_{scenario}.png",
            censor=False,
        )
    if args.failures is not None:
        failures(rows_of(args.failures), out / "completion_after_failure.png")


if __name__ == "__main__":
    main()
