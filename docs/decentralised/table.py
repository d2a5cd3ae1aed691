"""Print the README's decentralised-belief tables from an ``acp eval`` results folder.

    python docs/decentralised/table.py runs/decentralised_quick runs/failures_quick

One row per scenario label x method x grid point: episodes, cleared, completion time (mean over
the cleared ones), and the means of the network and overlap metrics (``extra_metrics``).
"""

from __future__ import annotations

import csv
import json
import math
import statistics
import sys
from collections import defaultdict
from pathlib import Path

COLUMNS = [
    ("completion_after_failure_s", "cleared after failure [s]"),
    ("max_overlap_particles", "max overlap [oracle particles]"),
    ("mean_overlap_map_share", "map claimed twice [mean share]"),
    ("delivered_share", "delivered [share of sent]"),
    ("msgs_late", "late msgs"),
    ("msgs_relayed", "relayed msgs"),
    ("oosm_replayed_steps", "replayed PF steps"),
]


def _number(value: object) -> float | None:
    if value in (None, ""):
        return None
    x = float(value)  # type: ignore[arg-type]
    return None if math.isnan(x) else x


def _mean(values: list[float | None], digits: int = 2) -> str:
    kept = [v for v in values if v is not None]
    return f"{statistics.fmean(kept):.{digits}f}" if kept else "—"


def table(folder: Path) -> str:
    groups: dict[tuple[str, ...], list[dict[str, object]]] = defaultdict(list)
    with open(folder / "episodes.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    meta = folder / "meta.json"  # rows of an earlier, larger run of the folder are left out
    wanted = set(json.loads(meta.read_text()).get("episode_ids", [])) if meta.exists() else set()
    if wanted:
        rows = [r for r in rows if r["episode_id"] in wanted]
    grid = [c for c in rows[0] if c.startswith("comms.")] if rows else []
    for row in rows:
        if row["status"] != "ok":
            continue
        extra = json.loads(row["extra_metrics"] or "{}")
        merged: dict[str, object] = {**row, **extra}
        sent = _number(extra.get("msgs_sent"))
        merged["delivered_share"] = (
            _number(extra.get("msgs_delivered")) / sent if sent else None  # type: ignore[operator]
        )
        groups[(row["scenario"], row["method"], *(row[c] for c in grid))].append(merged)
    present = [(k, h) for k, h in COLUMNS if any(k in r for g in groups.values() for r in g)]
    head = ["scenario", "method", *grid, "n", "cleared", "completion [s]", *(h for _, h in present)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key, group in sorted(groups.items()):
        times = [_number(r["completion_time_s"]) for r in group]
        cells = [*key, str(len(group)), f"{sum(t is not None for t in times)}/{len(group)}"]
        cells.append(_mean(times, 1))
        for name, _ in present:
            cells.append(_mean([_number(r.get(name)) for r in group]))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    for arg in sys.argv[1:]:
        print(f"{arg}:\n\n{table(Path(arg))}\n")
