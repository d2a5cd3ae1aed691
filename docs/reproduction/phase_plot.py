"""Belief mass left in the large room against time, per method, from several runs' traces.

The median over a method's episodes (an episode that ended holds its last value), on a log
scale, so that the sweep (down to ~50 %, the same for every method on two_rooms), the middle of
the search (50 % to 2 %, where the printed DWAA hands the closed room to some robots) and the end
game (2 % to the 1 % threshold) can all be read (REPRODUCTION.md, V-A).

    python docs/reproduction/phase_plot.py OUT.png RUN_DIR[:METHOD,...] ...
"""

from __future__ import annotations

import argparse
import csv
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

DT = 0.2  # [s] env step of two_rooms


def _curves(specs: list[str]) -> dict[str, list[np.ndarray]]:
    """Method -> list of (n_steps,) mass traces, from 'RUN_DIR[:METHOD,...]' specs."""
    out: dict[str, list[np.ndarray]] = defaultdict(list)
    for spec in specs:
        folder, _, wanted = spec.partition(":")
        keep = set(wanted.split(",")) if wanted else None
        with (Path(folder) / "episodes.csv").open(newline="") as handle:
            for row in csv.DictReader(handle):
                label = row["method"] + (
                    f" ({row['scenario']})" if row["scenario"] != "two_rooms" else ""
                )
                trace = Path(folder) / "traces" / f"{row['episode_id']}.npz"
                if row["status"] != "ok" or not trace.exists():
                    continue
                if keep is not None and row["method"] not in keep:
                    continue
                with np.load(trace) as data:
                    out[label].append(np.asarray(data["accessible_mass"], dtype=np.float64))
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("runs", nargs="+")
    parser.add_argument("--until", type=float, default=320.0, help="last time shown [s]")
    args = parser.parse_args(argv)
    steps = int(args.until / DT)
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for label, traces in sorted(_curves(args.runs).items()):
        padded = np.array(
            [np.pad(t[:steps], (0, max(0, steps - len(t))), mode="edge") for t in traces]
        )
        ax.plot(
            np.arange(steps) * DT, np.median(padded, axis=0), label=f"{label} (n={len(traces)})"
        )
    for level in (0.5, 0.02, 0.01):
        ax.axhline(level, color="grey", lw=0.6, ls=":")
    ax.set_yscale("log")
    ax.set_ylim(0.005, 1.05)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("belief mass in the large room (median)")
    ax.set_title("two_rooms: where the time goes (50 %, 2 %, 1 % dotted)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=130)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
