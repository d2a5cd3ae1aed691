"""The figures of a results folder, redrawn from its files alone (``acp plot DIR``).

Matplotlib's object API only (``matplotlib.figure.Figure``, no pyplot): no backend is chosen, no
global state changes. PNG at 200 dpi, sized for a paper column; axes labelled with units, error
bars are 95 % confidence intervals of the mean (Wilson for rates).

=======================================  =====================================================
``plots/<metric>_vs_<param>_<sc>_<mode>``  a parameter that takes several values (``horizon``:
                                         the paper's Fig. 5, completion and plan time vs K;
                                         ``robots.count``: Fig. 6, completion time,
                                         robot-robot collisions and DWAA's overlapping /
                                         unassigned particles vs m), one line per method;
                                         panels without data are left out
``plots/methods_<sc>_<mode>.png``        without a numeric swept parameter: bars per method
                                         (and parameter values) of the main metric, success
                                         rate, collisions, plan time, distinct-door guarding
                                         where defined
``plots/traces_<sc>_<mode>.png``         with traces: belief entropy and accessible mass over
                                         time, mean per method (± 95 % CI, clipped to the
                                         range observed), one column per grid point (at
                                         most 6); an episode that ended keeps its last value
``plots/snapshot_<sc>__<method>.png``    the snapshot (paper Fig. 2): particles coloured by
                                         owning robot, robots, planned paths, the child
=======================================  =====================================================

The main metric of a mode: ``clear`` — completion time (the accessible region cleared);
``find`` — first detection time; ``track`` — tracking error. Times are averaged over the
episodes where they are defined; points where not every episode completed are labelled k/n.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from acp_eval.results import experiment_rows
from acp_eval.snapshot import SNAPSHOT_DIR, safe_name
from acp_eval.summary import Group, group_rows, parameter_columns, student_t95

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["plot_all", "plot_methods", "plot_snapshot", "plot_sweep", "plot_traces"]

PLOTS_DIR = "plots"
DPI = 200
MAX_TRACE_COLUMNS = 6

MAIN_METRIC = {
    "clear": "completion_time_s",
    "find": "first_detection_time_s",
    "track": "tracking_error_m",
}
LABELS: dict[str, str] = {
    "completion_time_s": "completion time [s]",
    "first_detection_time_s": "time to first detection [s]",
    "clear_time_s": "time to clear the accessible area [s]",
    "tracking_error_m": "tracking error [m]",
    "mean_plan_ms": "plan time per robot [ms]",
    "collisions_robot_robot": "robot–robot collisions per episode",
    "collisions_robot_wall": "robot–wall collisions per episode",
    "success": "success rate",
    "guards_distinct_doors": "robots guarding distinct doors",
    "max_overlap_particles": "max. overlapping particles",
    "unassigned_particles": "max. unassigned particles",
    "horizon": "maximum path size K",
    "robots.count": "number of robots m",
    "n_robots": "number of robots m",
}
SWEEP_SECOND = {"horizon": "mean_plan_ms", "robots.count": "collisions_robot_robot"}
SLUG = {"horizon": "horizon", "robots.count": "robots"}
SHORT = {"horizon": "K", "robots.count": "m"}  # the paper's symbols, in legends and titles


def _figure(width: float, height: float) -> Figure:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    return fig


def _style(ax: Axes) -> None:
    ax.grid(True, color="0.88", linewidth=0.6)
    ax.set_axisbelow(True)
    for side in ("top", "right"):
        ax.spines[side].set_visible(False)


def _save(fig: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    return path


def _colors(n: int) -> list[Any]:
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    return [cmap(i % 10) for i in range(n)]


def _label(key: str) -> str:
    return LABELS.get(key, key)


def _ci(st: Any) -> tuple[float, float]:
    """Error-bar lengths below and above the mean (0 where undefined), never below zero.

    Every metric drawn is non-negative, so the interval is clipped at 0.
    """
    lo = st.mean - max(st.ci95_low, 0.0) if math.isfinite(st.ci95_low) else 0.0
    hi = st.ci95_high - st.mean if math.isfinite(st.ci95_high) else 0.0
    return max(lo, 0.0), max(hi, 0.0)


# ---------------------------------------------------------------------- parameter sweeps


def _numeric(values: Sequence[Any]) -> bool:
    return all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)


def _blocks(groups: Sequence[Group]) -> dict[tuple[str, str], list[Group]]:
    """Groups by (scenario, mode): one figure each."""
    blocks: dict[tuple[str, str], list[Group]] = {}
    for g in groups:
        blocks.setdefault((g.scenario, g.mode), []).append(g)
    return blocks


def _varying(params: Sequence[str], members: Sequence[Group]) -> list[str]:
    """The parameters that take more than one value within a block."""
    return [p for p in params if len({m.params[p] for m in members}) > 1]


def _sweep_panels(members: Sequence[Group], x: str, mode: str) -> list[str]:
    """The metrics drawn against ``x``: the mode's main one, a second one, and (for the team
    size) DWAA's allocation quality; only those with data."""
    wanted = [MAIN_METRIC.get(mode, "completion_time_s"), SWEEP_SECOND.get(x, "mean_plan_ms")]
    if x == "robots.count":
        wanted += ["max_overlap_particles", "unassigned_particles"]
    return [m for m in wanted if any(g.stats(m).n for g in members)]


def _sweep_lines(members: Sequence[Group], x: str, params: Sequence[str]) -> dict[str, list[Group]]:
    """One line per method (and value of any other parameter that varies), named for the legend."""
    others = _varying([p for p in params if p != x], members)
    lines: dict[str, list[Group]] = {}
    for g in members:
        extra = ", ".join(f"{SHORT.get(p, p)} = {g.params[p]}" for p in others)
        lines.setdefault(g.method + (f" ({extra})" if extra else ""), []).append(g)
    return lines


def _draw_sweep_line(
    ax: Axes, gs: Sequence[Group], x: str, metric: str, name: str, color: Any, label_counts: bool
) -> None:
    """Mean ± CI of ``metric`` against ``x``; with ``label_counts``, points where not every
    episode has the metric are labelled k/n."""
    gs = sorted((g for g in gs if g.params[x] is not None), key=lambda g: float(g.params[x]))
    pts = [(float(g.params[x]), g.stats(metric), len(g.ok)) for g in gs]
    pts = [p for p in pts if p[1].n > 0]
    if not pts:
        return
    xv = np.array([p[0] for p in pts])
    yv = np.array([p[1].mean for p in pts])
    err = np.array([_ci(p[1]) for p in pts]).T
    ax.errorbar(
        xv,
        yv,
        yerr=err,
        color=color,
        marker="o",
        markersize=4,
        capsize=3,
        linewidth=1.4,
        label=name,
    )
    if not label_counts:
        return
    for xp, st, n_ok in pts:
        if st.n < n_ok:
            ax.annotate(
                f"{st.n}/{n_ok}",
                (xp, st.mean),
                fontsize=7,
                xytext=(3, 4),
                textcoords="offset points",
                color=color,
            )


def _figure_legend(axes: Sequence[Axes]) -> None:
    """One legend for the figure: a panel may lack methods with no data for its metric."""
    handles: dict[str, Any] = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, handle)
    if handles:
        axes[0].legend(list(handles.values()), list(handles), fontsize=8, frameon=False)


def plot_sweep(
    groups: Sequence[Group],
    x: str,
    params: Sequence[str],
    out: Path,
) -> list[Path]:
    """Main metric and a second one against parameter ``x``; one file per scenario and mode."""
    written: list[Path] = []
    for (scenario, mode), members in _blocks(groups).items():
        xs_all = sorted(
            {g.params[x] for g in members if g.params[x] is not None},
            key=lambda v: (str(type(v)), v),
        )
        if len(xs_all) < 2 or not _numeric(xs_all):
            continue
        panels = _sweep_panels(members, x, mode)
        if not panels:
            continue
        main = MAIN_METRIC.get(mode, "completion_time_s")
        fig = _figure(3.5 * len(panels), 3.0)
        axes = np.atleast_1d(fig.subplots(1, len(panels)))
        lines = _sweep_lines(members, x, params)
        for ax, metric in zip(axes, panels, strict=True):
            _style(ax)
            for (name, gs), color in zip(lines.items(), _colors(len(lines)), strict=True):
                label_counts = metric == main and mode != "track"
                _draw_sweep_line(ax, gs, x, metric, name, color, label_counts)
            ax.set_xlabel(_label(x))
            ax.set_ylabel(_label(metric))
            if all(float(v).is_integer() for v in xs_all):
                ax.set_xticks([float(v) for v in xs_all])
        _figure_legend(list(axes))
        fig.suptitle(f"{scenario} ({mode}): mean ± 95 % CI", fontsize=10)
        name = f"{main.removesuffix('_s').removesuffix('_m')}_vs_{SLUG.get(x, safe_name(x))}"
        written.append(_save(fig, out / f"{name}_{safe_name(scenario)}_{mode}.png"))
    return written


# ---------------------------------------------------------------------- methods side by side


def _bar_name(g: Group, varying: Sequence[str]) -> str:
    """A method's bar label, with the values of the parameters that vary in its block."""
    shown = [f"{SHORT.get(p, p)} = {g.params[p]}" for p in varying if g.params[p] is not None]
    return g.method + (f" ({', '.join(shown)})" if shown else "")


def _draw_bars(ax: Axes, members: Sequence[Group], metric: str, colors: list[Any]) -> None:
    """Horizontal bars of ``metric`` (mean ± CI), each annotated with its number of episodes."""
    rows = np.arange(len(members))
    stats = [g.stats(metric) for g in members]
    widths = [st.mean if st.n else 0.0 for st in stats]
    err = np.array([_ci(st) for st in stats]).T
    ax.barh(rows, widths, xerr=err, color=colors, capsize=2)
    for y, st in zip(rows, stats, strict=True):
        ax.annotate(
            f"n={st.n}",
            (0, y),
            xytext=(2, 0),
            textcoords="offset points",
            va="center",
            fontsize=6,
            color="0.25",
        )
    ax.set_xlabel(_label(metric))
    if metric in {"success", "guards_distinct_doors"}:
        ax.set_xlim(0, 1.05)


def plot_methods(groups: Sequence[Group], out: Path, params: Sequence[str] = ()) -> list[Path]:
    """Bars per group of the metrics that have data, one file per scenario and mode.

    A bar is a method, with the values of the ``params`` that vary within the block.
    """
    written: list[Path] = []
    for (scenario, mode), members in _blocks(groups).items():
        candidates = [
            MAIN_METRIC.get(mode, "completion_time_s"),
            "success",
            "guards_distinct_doors",
            "collisions_robot_robot",
            "mean_plan_ms",
        ]
        metrics = [m for m in candidates if any(g.stats(m).n for g in members)]
        if not metrics:
            continue
        # horizontal bars: method names stay readable however many there are
        fig = _figure(2.4 * len(metrics) + 1.8, 0.32 * len(members) + 1.2)
        axes = np.atleast_1d(fig.subplots(1, len(metrics), sharey=True))
        colors = _colors(len(members))
        for ax, metric in zip(axes, metrics, strict=True):
            _style(ax)
            _draw_bars(ax, members, metric, colors)
        varying = _varying(params, members)
        names = [_bar_name(g, varying) for g in members]
        axes[0].set_yticks(np.arange(len(members)), names, fontsize=7)
        axes[0].invert_yaxis()
        fig.suptitle(f"{scenario} ({mode}): mean ± 95 % CI", fontsize=10)
        written.append(_save(fig, out / f"methods_{safe_name(scenario)}_{mode}.png"))
    return written


# ---------------------------------------------------------------------- traces over time


def _load_trace(folder: Path, episode_id: str) -> dict[str, NDArray[Any]] | None:
    path = folder / f"{episode_id}.npz"
    if not path.is_file():
        return None
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def _stack(
    traces: list[dict[str, NDArray[Any]]],
    key: str,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Time axis of the longest trace and (episodes, steps) values, the last carried forward."""
    longest = max(traces, key=lambda t: len(t["time_s"]))
    steps = len(longest["time_s"])
    values = np.empty((len(traces), steps))
    for i, t in enumerate(traces):
        v = np.asarray(t[key], dtype=np.float64)
        values[i, : len(v)] = v
        values[i, len(v) :] = v[-1] if len(v) else np.nan
    return np.asarray(longest["time_s"], dtype=np.float64), values


def _trace_columns(members: Sequence[Group], params: Sequence[str]) -> dict[str, list[Group]]:
    """Grid points (values of the varying parameters) -> their groups; at most
    ``MAX_TRACE_COLUMNS``, evenly picked."""
    varying = _varying(params, members)
    points: dict[str, list[Group]] = {}
    for g in members:
        key = ", ".join(
            f"{SHORT.get(p, p)} = {'—' if g.params[p] is None else g.params[p]}" for p in varying
        )
        points.setdefault(key, []).append(g)
    keys = list(points)
    if len(keys) > MAX_TRACE_COLUMNS:
        pick = np.linspace(0, len(keys) - 1, MAX_TRACE_COLUMNS).round().astype(int)
        keys = [keys[i] for i in sorted(set(pick.tolist()))]
    return {k: points[k] for k in keys}


def _draw_trace(
    ax: Axes, traces: list[dict[str, NDArray[Any]]], metric: str, color: Any, label: str | None
) -> None:
    """Mean of ``metric`` over the episodes, with the 95 % CI of the mean kept within the values
    observed."""
    time_s, values = _stack(traces, metric)
    mean = values.mean(axis=0)
    ax.plot(time_s, mean, color=color, linewidth=1.3, label=label)
    if len(traces) > 1:
        half = student_t95(len(traces) - 1) * values.std(axis=0, ddof=1) / math.sqrt(len(traces))
        ax.fill_between(
            time_s,
            np.maximum(mean - half, values.min(axis=0)),
            np.minimum(mean + half, values.max(axis=0)),
            color=color,
            alpha=0.18,
            linewidth=0,
        )


def _draw_trace_column(
    axes: Any, col: int, groups: Sequence[Group], traces_dir: Path, colors: dict[str, Any]
) -> bool:
    """Entropy (top) and accessible mass (bottom) of every group in one column; True if any
    group had traces."""
    drawn = False
    for g in groups:
        traces = [t for r in g.ok if (t := _load_trace(traces_dir, r["episode_id"]))]
        if not traces:
            continue
        for row, metric in enumerate(("entropy", "accessible_mass")):
            label = g.method if row == 0 else None
            _draw_trace(axes[row, col], traces, metric, colors[g.method], label)
        drawn = True
    return drawn


def plot_traces(
    groups: Sequence[Group],
    params: Sequence[str],
    traces_dir: Path,
    out: Path,
) -> list[Path]:
    """Entropy and accessible mass over time, per method; columns are grid points."""
    written: list[Path] = []
    if not traces_dir.is_dir():
        return written
    for (scenario, mode), members in _blocks(groups).items():
        columns = _trace_columns(members, params)
        methods = list(dict.fromkeys(g.method for g in members))
        colors = dict(zip(methods, _colors(len(methods)), strict=True))
        fig = _figure(max(5.0, 2.6 * len(columns) + 1.0), 4.6)
        axes = np.asarray(fig.subplots(2, len(columns), squeeze=False, sharex="col", sharey="row"))
        drawn = False
        for col, (key, col_groups) in enumerate(columns.items()):
            drawn |= _draw_trace_column(axes, col, col_groups, traces_dir, colors)
            if key:
                axes[0, col].set_title(key, fontsize=9)
            axes[1, col].set_xlabel("time [s]")
            for row in range(2):
                _style(axes[row, col])
        if not drawn:
            continue
        axes[0, 0].set_ylabel("belief entropy [nats]")
        axes[1, 0].set_ylabel("belief mass in\nthe accessible area")
        for ax in axes[0]:  # columns can hold different methods: a legend in each
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=8, frameon=False)
        fig.suptitle(f"{scenario} ({mode}): mean over episodes ± 95 % CI", fontsize=10)
        written.append(_save(fig, out / f"traces_{safe_name(scenario)}_{mode}.png"))
    return written


# ---------------------------------------------------------------------- snapshot (Fig. 2)


def _snapshot_figure(d: dict[str, NDArray[Any]]) -> tuple[Figure, Axes, bool]:
    """A figure sized to the map's aspect, its axes limited to the map; ``wide`` maps get the
    legend on the right, tall ones below."""
    rooms, walls = d["rooms"], d["walls"]
    x0 = min(walls[:, 0].min(initial=rooms[:, 0].min()), rooms[:, 0].min())
    x1 = max(walls[:, 1].max(initial=rooms[:, 1].max()), rooms[:, 1].max())
    y0 = min(walls[:, 2].min(initial=rooms[:, 2].min()), rooms[:, 2].min())
    y1 = max(walls[:, 3].max(initial=rooms[:, 3].max()), rooms[:, 3].max())
    span_x, span_y = x1 - x0, y1 - y0
    wide = bool(span_x >= span_y)
    if wide:
        axes_w = 5.0  # [in]
        fig = _figure(axes_w + 2.0, min(7.5, max(2.0, axes_w * span_y / span_x + 0.8)))
    else:
        axes_h = 6.0  # [in]
        fig = _figure(max(3.5, axes_h * span_x / max(span_y, 1e-9) + 1.0), axes_h + 1.4)
    ax = fig.subplots()
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    return fig, ax, wide


def _draw_floor(ax: Axes, d: dict[str, NDArray[Any]]) -> None:
    """Rooms (closed ones hatched), doors (robot barriers dashed red) and walls."""
    from matplotlib.patches import Rectangle

    ax.set_facecolor("#b2b6be")
    for (rx0, rx1, ry0, ry1), ok in zip(d["rooms"], d["room_accessible"], strict=True):
        ax.add_patch(
            Rectangle(
                (rx0, ry0),
                rx1 - rx0,
                ry1 - ry0,
                linewidth=0,
                facecolor="#f4f3ee" if ok else "#ded8e6",
                hatch=None if ok else "///",
                edgecolor="#c6bed4",
            )
        )
    for (dx0, dx1, dy0, dy1), ok in zip(d["doors"], d["door_passable"], strict=True):
        ax.add_patch(Rectangle((dx0, dy0), dx1 - dx0, dy1 - dy0, linewidth=0, facecolor="#f4f3ee"))
        if not ok:
            if dx1 - dx0 < dy1 - dy0:  # a vertical wall: the barrier runs along y
                xm = 0.5 * (dx0 + dx1)
                ax.plot([xm, xm], [dy0, dy1], color="#dc321e", linestyle="--", linewidth=1.2)
            else:
                ym = 0.5 * (dy0 + dy1)
                ax.plot([dx0, dx1], [ym, ym], color="#dc321e", linestyle="--", linewidth=1.2)
    for wx0, wx1, wy0, wy1 in d["walls"]:
        ax.add_patch(Rectangle((wx0, wy0), wx1 - wx0, wy1 - wy0, linewidth=0, facecolor="#343640"))


def _draw_team(ax: Axes, d: dict[str, NDArray[Any]], colors: list[Any]) -> None:
    """Particles coloured by owner (grey: none), planned paths, robots, the child."""
    from matplotlib.patches import Circle

    owners = d["owners"].astype(int)
    particles = d["particles"]
    unowned = owners < 0
    if unowned.any():
        ax.scatter(particles[unowned, 0], particles[unowned, 1], s=2, color="0.45", linewidths=0)
    n_robots = len(d["robots"])
    for i in range(n_robots):
        mine = owners == i
        if mine.any():
            ax.scatter(particles[mine, 0], particles[mine, 1], s=2, color=colors[i], linewidths=0)
    offsets = d["path_offsets"]
    for i in range(n_robots):
        path = d["paths"][offsets[i] : offsets[i + 1]]
        if len(path):
            pts = np.vstack([d["robots"][i], path])
            ax.plot(pts[:, 0], pts[:, 1], color=colors[i], linewidth=1.0)
    radius = float(d["robot_radius"])
    for i, (rx, ry) in enumerate(d["robots"]):  # true size, and a marker seen on large maps
        ax.add_patch(
            Circle(
                (rx, ry), radius, facecolor=colors[i], edgecolor="black", linewidth=0.8, zorder=5
            )
        )
        ax.scatter([rx], [ry], s=36, color=colors[i], edgecolors="black", linewidths=0.8, zorder=5)
    tx, ty = d["target"]
    ax.scatter(
        [tx], [ty], marker="*", s=90, color="#ffd600", edgecolors="black", linewidths=0.6, zorder=6
    )


def _snapshot_legend(d: dict[str, NDArray[Any]], colors: list[Any]) -> list[Any]:
    """Legend handles: each robot (and whether it owns particles), unowned particles, the
    child, the robot barriers."""
    from matplotlib.lines import Line2D

    owners = d["owners"].astype(int)
    unowned = owners < 0
    handles = [
        Line2D(
            [],
            [],
            marker="o",
            markersize=7,
            color=colors[i],
            markeredgecolor="k",
            linestyle="-",
            linewidth=1.0,
            label=f"robot_{i}: path" + (", particles" if (owners == i).any() else ""),
        )
        for i in range(len(d["robots"]))
    ]
    if unowned.any():
        handles.append(
            Line2D(
                [],
                [],
                marker="o",
                markersize=3,
                color="0.45",
                linestyle="",
                label="particles" + (" (no owner)" if not unowned.all() else ""),
            )
        )
    handles.append(
        Line2D(
            [],
            [],
            marker="*",
            markersize=10,
            color="#ffd600",
            markeredgecolor="k",
            linestyle="",
            label="child (true position)",
        )
    )
    if not d["door_passable"].all():
        handles.append(Line2D([], [], color="#dc321e", linestyle="--", label="robot barrier"))
    return handles


def plot_snapshot(npz_path: Path, out_path: Path) -> Path:
    """Draw a snapshot saved by :func:`acp_eval.snapshot.capture_snapshot`."""
    with np.load(npz_path) as data:
        d = {k: data[k] for k in data.files}
    fig, ax, wide = _snapshot_figure(d)
    colors = _colors(max(len(d["robots"]), 1))
    _draw_floor(ax, d)
    _draw_team(ax, d, colors)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(
        f"{d['scenario']}, {d['method']}, seed {int(d['seed'])}\n"
        f"t = {float(d['time_s']):.1f} s, belief mass in the accessible area "
        f"{float(d['accessible_mass']):.2f}",
        fontsize=9,
    )
    handles = _snapshot_legend(d, colors)
    if wide:
        fig.legend(handles=handles, fontsize=7, loc="outside right upper", frameon=False)
    else:
        fig.legend(handles=handles, fontsize=7, loc="outside lower center", ncols=2, frameon=False)
    return _save(fig, out_path)


# ---------------------------------------------------------------------- everything


def plot_all(out_dir: Path | str) -> list[Path]:
    """Every figure that the results in ``out_dir`` support; returns the files written."""
    out = Path(out_dir)
    header, rows = experiment_rows(out)
    params = parameter_columns(header, rows)
    groups = group_rows(rows, params)
    plots = out / PLOTS_DIR
    written: list[Path] = []
    swept = [p for p in params if len({g.params[p] for g in groups}) > 1]
    for x in swept:
        written += plot_sweep(groups, x, params, plots)
    if not written:  # nothing swept, or only non-numeric parameters (e.g. a variant name)
        written += plot_methods(groups, plots, params)
    written += plot_traces(groups, params, out / "traces", plots)
    snapshots = out / SNAPSHOT_DIR
    if snapshots.is_dir():
        for npz in sorted(snapshots.glob("*.npz")):
            written.append(plot_snapshot(npz, plots / f"snapshot_{npz.stem}.png"))
    return written
