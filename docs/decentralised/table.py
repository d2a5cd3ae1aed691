"""Print the README's decentralised-belief tables from ``acp eval`` results folders.

    python docs/decentralised/table.py runs/decentralised_quick runs/failures_quick
    python docs/decentralised/table.py --pivot runs/decentralised runs/decentralised_hospital
    python docs/decentralised/table.py --paired [--censored] runs/decentralised \
        runs/decentralised_hospital

One row per scenario label x method x grid point: episodes, done (cleared, or found in find
mode), completion time (mean over the episodes that completed), and the means of the network and
overlap metrics (``extra_metrics``). ``--pivot``: per scenario of all the folders, one row per
method x drop x latency and one column per ``comms.range``, each cell "done/n, mean completion
time [s], mean share of the map claimed twice" (the share where the method allocates).
``--paired``: per scenario and network, the per-seed differences of completion time between
methods (``PAIRS``), over the seeds where both completed: mean ± sample std [s], the number of
pairs and on how many the first method was faster, and per scenario all networks pooled with
an exact sign test; ``--paired --censored``: an episode that did not complete counts as its
simulated time (the episode limit), which makes the difference a bound in find mode.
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


def _rows(folder: Path) -> list[dict[str, object]]:
    """The ok rows of the folder's experiment (rows of an earlier, larger run of the folder are
    left out), ``extra_metrics`` merged in, with ``delivered_share`` of the messages sent."""
    with open(folder / "episodes.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    meta = folder / "meta.json"
    wanted = set(json.loads(meta.read_text()).get("episode_ids", [])) if meta.exists() else set()
    out: list[dict[str, object]] = []
    for row in rows:
        if row["status"] != "ok" or (wanted and row["episode_id"] not in wanted):
            continue
        extra = json.loads(row["extra_metrics"] or "{}")
        merged: dict[str, object] = {**row, **extra}
        sent = _number(extra.get("msgs_sent"))
        merged["delivered_share"] = (
            _number(extra.get("msgs_delivered")) / sent if sent else None  # type: ignore[operator]
        )
        out.append(merged)
    return out


def table(folder: Path) -> str:
    groups: dict[tuple[str, ...], list[dict[str, object]]] = defaultdict(list)
    rows = _rows(folder)
    grid = [c for c in rows[0] if str(c).startswith("comms.")] if rows else []
    for row in rows:
        groups[(str(row["scenario"]), str(row["method"]), *(str(row[c]) for c in grid))].append(row)
    present = [(k, h) for k, h in COLUMNS if any(k in r for g in groups.values() for r in g)]
    head = ["scenario", "method", *grid, "n", "done", "completion [s]", *(h for _, h in present)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key, group in sorted(groups.items()):
        times = [_number(r["completion_time_s"]) for r in group]
        cells = [*key, str(len(group)), f"{sum(t is not None for t in times)}/{len(group)}"]
        cells.append(_mean(times, 1))
        for name, _ in present:
            cells.append(_mean([_number(r.get(name)) for r in group]))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


RANGES = ["inf", "10.0", "5.0", "2.0"]


def pivot(folders: list[Path]) -> str:
    """Per scenario: method x drop x latency against ``comms.range`` (see the module doc)."""
    cells: dict[tuple[str, str, str, str], dict[str, list[dict[str, object]]]] = defaultdict(
        lambda: defaultdict(list)
    )
    for folder in folders:
        for r in _rows(folder):
            key = (
                str(r["scenario"]),
                str(r["method"]),
                str(r["comms.drop"]),
                str(r["comms.latency"]),
            )
            cells[key][str(r["comms.range"])].append(r)
    head = ["scenario", "method", "drop", "latency [s]", *(f"range {g}" for g in RANGES)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key, by_range in sorted(cells.items()):
        row = list(key)
        for g in RANGES:
            group = by_range.get(g, [])
            if not group:
                row.append("—")
                continue
            times = [_number(r["completion_time_s"]) for r in group]
            share = _mean([_number(r.get("mean_overlap_map_share")) for r in group])
            text = f"{sum(t is not None for t in times)}/{len(group)}, {_mean(times, 0)} s"
            row.append(text + (f", {share}" if share != "—" else ""))
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


PAIRS = [("pf_dwaa_own", "pf_nodwaa"), ("pf_dwaa_agreed", "pf_dwaa_own")]


def _sign_test(faster: int, slower: int) -> float:
    """Two-sided exact sign test p-value of ``faster`` against ``slower`` (ties left out)."""
    n = faster + slower
    tail = sum(math.comb(n, i) for i in range(min(faster, slower) + 1)) / 2**n
    return min(1.0, 2 * tail)


def _difference(diffs: list[float]) -> str:
    """ "mean ± std (pairs, faster)" of paired differences, "—" below two pairs."""
    if len(diffs) < 2:
        return "—"
    mean, std = statistics.fmean(diffs), statistics.stdev(diffs)
    return f"{mean:+.1f} ± {std:.1f} ({len(diffs)}, {sum(d < 0 for d in diffs)})"


def paired(folders: list[Path], censored: bool = False) -> str:
    """Per scenario x network: ``first - second`` completion time per seed for each of
    ``PAIRS``, then per scenario all its networks pooled with a sign test (see the module
    doc). ``censored``: an episode that did not complete counts as its simulated time (the
    limit), so every pair counts and the difference is a bound, not an estimate."""
    times: dict[tuple[str, ...], dict[str, dict[str, float | None]]] = defaultdict(
        lambda: defaultdict(dict)
    )
    for folder in folders:
        for r in _rows(folder):
            net = (
                str(r["scenario"]),
                *(str(r[f"comms.{k}"]) for k in ("range", "drop", "latency")),
            )
            t = _number(r["completion_time_s"])
            if t is None and censored:
                t = _number(r["sim_time_s"])
            times[net][str(r["method"])][str(r["seed"])] = t
    head = ["scenario", "range", "drop", "latency [s]"]
    head += [f"{a} − {b} [s] (pairs, {a} faster)" for a, b in PAIRS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    order = {g: i for i, g in enumerate(RANGES)}
    pooled: dict[tuple[str, int], list[float]] = defaultdict(list)
    for net in sorted(times, key=lambda n: (n[0], order.get(n[1], len(RANGES)), n[2:])):
        row = list(net)
        for k, (a, b) in enumerate(PAIRS):
            first, second = times[net].get(a, {}), times[net].get(b, {})
            diffs = [
                ta - tb
                for seed, ta in first.items()
                if ta is not None and (tb := second.get(seed)) is not None
            ]
            pooled[(net[0], k)].extend(diffs)
            row.append(_difference(diffs))
        lines.append("| " + " | ".join(row) + " |")
    for scenario in sorted({s for s, _ in pooled}):
        row = [scenario, "all", "all", "all"]
        for k in range(len(PAIRS)):
            diffs = pooled[(scenario, k)]
            faster, slower = sum(d < 0 for d in diffs), sum(d > 0 for d in diffs)
            p = f", sign test p = {_sign_test(faster, slower):.2g}" if faster + slower else ""
            row.append(_difference(diffs) + p)
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    if sys.argv[1:2] == ["--pivot"]:
        print(pivot([Path(a) for a in sys.argv[2:]]))
    elif sys.argv[1:2] == ["--paired"]:
        args = sys.argv[2:]
        censored = "--censored" in args
        print(paired([Path(a) for a in args if a != "--censored"], censored))
    else:
        for arg in sys.argv[1:]:
            print(f"{arg}:\n\n{table(Path(arg))}\n")
