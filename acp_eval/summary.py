"""``summary.csv`` and ``summary.md``: statistics per (scenario, method, mode, grid point).

For every metric of :data:`~acp_eval.results.METRIC_COLUMNS`, over the ``ok`` episodes
of a group where the metric is defined (finite): ``n``, ``mean``, ``std`` (sample, ddof = 1),
``median`` and a 95 % confidence interval of the mean — Student's t for continuous metrics, the
Wilson score interval for the 0/1 ones (``success``, ``guards_distinct_doors``). So a completion
time is averaged over the episodes that completed; ``success_rate`` (completed within
``max_time``, or detected, in ``track`` mode) says how many did.

``summary.csv`` columns: the group keys, ``n`` (ok episodes), ``n_error``, ``success_rate``, then
``<metric>_n``, ``_mean``, ``_std``, ``_median``, ``_ci95_low``, ``_ci95_high`` per metric.
``summary.md`` shows the main metrics as mean ± CI half-width, one table per scenario and mode.
"""

from __future__ import annotations

import csv
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from acp_eval.results import (
    METRIC_COLUMNS,
    experiment_rows,
    format_cell,
    grid_columns,
)

__all__ = [
    "BINARY_METRICS",
    "Group",
    "MetricStats",
    "group_rows",
    "metric_stats",
    "parameter_columns",
    "student_t95",
    "summary_table",
    "write_summary",
]

BINARY_METRICS = frozenset({"success", "guards_distinct_doors"})
STATS = ("n", "mean", "std", "median", "ci95_low", "ci95_high")
_Z95 = 1.959963984540054

# (column, heading, unit, decimals) for summary.md; a column without data is left out
MD_METRICS: tuple[tuple[str, str, str, int], ...] = (
    ("completion_time_s", "completion", "s", 1),
    ("first_detection_time_s", "first detection", "s", 1),
    ("clear_time_s", "cleared", "s", 1),
    ("tracking_error_m", "tracking error", "m", 2),
    ("guards_distinct_doors", "distinct doors", "", 2),
    ("collisions_robot_robot", "robot-robot coll.", "", 1),
    ("collisions_robot_wall", "robot-wall coll.", "", 1),
    ("max_overlap_particles", "max overlap", "particles", 1),
    ("unassigned_particles", "unassigned", "particles", 1),
    ("mean_plan_ms", "plan time", "ms", 1),
    ("final_entropy", "final entropy", "nats", 2),
    ("wall_time_s", "wall time", "s", 1),
)


@dataclass
class MetricStats:
    """Statistics of one metric over one group (NaN where undefined)."""

    n: int = 0
    mean: float = math.nan
    std: float = math.nan
    median: float = math.nan
    ci95_low: float = math.nan
    ci95_high: float = math.nan

    @property
    def half_width(self) -> float:
        return 0.5 * (self.ci95_high - self.ci95_low)


@dataclass
class Group:
    """The rows of one (scenario, method, mode, grid point)."""

    scenario: str
    method: str
    policy: str
    mode: str
    params: dict[str, Any]
    rows: list[dict[str, Any]] = field(default_factory=list)

    @property
    def ok(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r["status"] == "ok"]

    def values(self, metric: str) -> NDArray[np.float64]:
        """The finite values of ``metric`` over the ok rows."""
        x = np.array([r[metric] for r in self.ok], dtype=np.float64)
        return x[np.isfinite(x)]

    def stats(self, metric: str) -> MetricStats:
        return metric_stats(self.values(metric), binary=metric in BINARY_METRICS)


def student_t95(dof: int) -> float:
    """The 0.975 quantile of Student's t with ``dof`` degrees of freedom."""
    from scipy import stats

    return float(stats.t.ppf(0.975, dof))


def metric_stats(values: NDArray[np.float64], binary: bool = False) -> MetricStats:
    """n, mean, std, median and the 95 % CI of the mean of finite ``values``.

    ``binary``: values in {0, 1}; the CI is Wilson's score interval (defined for n >= 1).
    """
    x = np.asarray(values, dtype=np.float64)
    x = x[np.isfinite(x)]
    n = len(x)
    if n == 0:
        return MetricStats()
    mean, median = float(x.mean()), float(np.median(x))
    std = float(x.std(ddof=1)) if n > 1 else math.nan
    if binary:
        z2 = _Z95**2
        centre = (mean + z2 / (2 * n)) / (1 + z2 / n)
        half = _Z95 * math.sqrt(mean * (1 - mean) / n + z2 / (4 * n * n)) / (1 + z2 / n)
        low, high = centre - half, centre + half
    elif n > 1:
        half = student_t95(n - 1) * std / math.sqrt(n)
        low, high = mean - half, mean + half
    else:
        low = high = math.nan
    return MetricStats(n, mean, std, median, low, high)


def _sort_key(value: Any) -> tuple[int, float, str]:
    if isinstance(value, bool) or value is None:
        return (2, 0.0, json.dumps(value))
    if isinstance(value, int | float):
        return (0, float(value), "")
    return (1, 0.0, json.dumps(value, sort_keys=True, default=str))


def parameter_columns(header: Sequence[str], rows: Sequence[dict[str, Any]]) -> list[str]:
    """The columns that tell groups apart besides scenario, method and mode.

    ``horizon`` (a grid key of that name lands in this column) when any row has one, then the
    grid columns of the header.
    """
    has_horizon = any(
        isinstance(r.get("horizon"), float) and math.isfinite(r["horizon"]) for r in rows
    )
    return (["horizon"] if has_horizon else []) + grid_columns(header)


def _param(value: Any) -> Any:
    """NaN (a blank cell) becomes None, so that it groups and sorts."""
    if isinstance(value, float) and math.isnan(value):
        return None
    if isinstance(value, float) and value.is_integer():
        return int(value)
    return value


def group_rows(rows: Sequence[dict[str, Any]], grid: Sequence[str]) -> list[Group]:
    """Rows grouped by (scenario, method, mode, values of the ``grid`` columns), stably ordered.

    Order: scenarios and methods as they first appear, grid values ascending, modes as they
    first appear.
    """
    groups: dict[str, Group] = {}
    first: dict[tuple[str, str], int] = {}
    for row in rows:
        for column in ("scenario", "method", "mode"):
            first.setdefault((column, row[column]), len(first))
        params = {k: _param(row.get(k)) for k in grid}
        key = json.dumps(
            [row["scenario"], row["method"], row["mode"], params], sort_keys=True, default=str
        )
        if key not in groups:
            groups[key] = Group(row["scenario"], row["method"], row["policy"], row["mode"], params)
        groups[key].rows.append(row)
    return sorted(
        groups.values(),
        key=lambda g: (
            first[("scenario", g.scenario)],
            first[("mode", g.mode)],
            tuple(_sort_key(g.params[k]) for k in grid),
            first[("method", g.method)],
        ),
    )


def summary_table(
    groups: Sequence[Group], grid: Sequence[str]
) -> tuple[list[str], list[list[Any]]]:
    """The header and rows of ``summary.csv``."""
    header = ["scenario", "method", "policy", "mode", *grid, "n", "n_error", "success_rate"]
    header += [f"{m}_{s}" for m in METRIC_COLUMNS for s in STATS]
    table: list[list[Any]] = []
    for g in groups:
        line: list[Any] = [
            g.scenario,
            g.method,
            g.policy,
            g.mode,
            *(g.params[k] for k in grid),
            len(g.ok),
            len(g.rows) - len(g.ok),
            g.stats("success").mean,
        ]
        for metric in METRIC_COLUMNS:
            st = g.stats(metric)
            line += [getattr(st, s) for s in STATS]
        table.append(line)
    return header, table


def _pm(st: MetricStats, decimals: int, n_ok: int) -> str:
    """``mean ± half-width``, with ``(k/n)`` when defined in only k of the n ok episodes."""
    if st.n == 0:
        return "—"
    text = f"{st.mean:.{decimals}f}"
    if not math.isnan(st.half_width):
        text += f" ± {st.half_width:.{decimals}f}"
    return text + (f" ({st.n}/{n_ok})" if st.n < n_ok else "")


def _param_text(value: Any) -> str:
    return (
        "—"
        if value is None
        else (json.dumps(value) if isinstance(value, list | dict) else str(value))
    )


def _markdown(groups: Sequence[Group], grid: Sequence[str], title: str) -> str:
    lines = [
        f"# {title}",
        "",
        "Mean ± half-width of the 95 % confidence interval (Student t; Wilson for rates) "
        "over the episodes where the metric is defined — completion times over the "
        "episodes that completed; (k/n): defined in k of the n episodes. *success* = "
        "completed within max_time (clear, find) or target detected (track).",
        "",
    ]
    blocks: dict[tuple[str, str], list[Group]] = {}
    for g in groups:
        blocks.setdefault((g.scenario, g.mode), []).append(g)
    for (scenario, mode), members in blocks.items():
        same = {"clear": "clear_time_s", "find": "first_detection_time_s"}.get(mode)  # = completion
        metrics = [m for m in MD_METRICS if m[0] != same and any(g.stats(m[0]).n for g in members)]
        lines += [f"## {scenario} — mode `{mode}`", ""]
        head = ["method", *grid, "n", "success"]
        head += [f"{name} [{unit}]" if unit else name for _, name, unit, _ in metrics]
        lines.append("| " + " | ".join(head) + " |")
        lines.append("|" + "|".join(["---"] * (len(head))) + "|")
        for g in members:
            succ = g.stats("success")
            errors = len(g.rows) - len(g.ok)
            n_text = f"{len(g.ok)}" + (f" (+{errors} errors)" if errors else "")
            succ_text = "—" if succ.n == 0 else f"{round(succ.mean * succ.n)}/{succ.n}"
            cells = [g.method, *(_param_text(g.params[k]) for k in grid), n_text, succ_text]
            cells += [_pm(g.stats(col), dec, len(g.ok)) for col, _, _, dec in metrics]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def write_summary(out_dir: Path | str) -> tuple[Path, Path]:
    """Write ``summary.csv`` and ``summary.md`` from ``out_dir/episodes.csv``; return the paths."""
    out = Path(out_dir)
    duplicates: list[str] = []
    header, rows = experiment_rows(out, duplicates)
    if duplicates:
        print(
            f"acp: {out / 'episodes.csv'} holds {len(duplicates)} episode id(s) more than "
            f"once (e.g. {duplicates[0]}); the summary counts the last row of each",
            file=sys.stderr,
        )
    grid = parameter_columns(header, rows)
    groups = group_rows(rows, grid)
    head, table = summary_table(groups, grid)
    csv_path, md_path = out / "summary.csv", out / "summary.md"
    with csv_path.open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(head)
        writer.writerows([format_cell(v) for v in line] for line in table)
    title = _title(out)
    text = _markdown(groups, grid, title)
    if duplicates:
        text += (
            f"\n{len(duplicates)} episode id(s) appear more than once in episodes.csv; "
            "each is counted once (its last row).\n"
        )
    md_path.write_text(text, encoding="utf-8")
    return csv_path, md_path


def _title(out: Path) -> str:
    meta = out / "meta.json"
    if meta.is_file():
        try:
            name = json.loads(meta.read_text(encoding="utf-8")).get("experiment")
            if name:
                return f"Experiment {name}"
        except ValueError:
            pass
    return f"Results in {out.name}"
