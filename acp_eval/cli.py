"""The ``acp eval`` and ``acp plot`` subcommands, registered through ``acp_env.commands``.

Exit status of ``acp eval``: 0 every episode ran, 1 some episodes failed (recorded with
``status=error``), 2 bad input (one message naming what was wrong, including a ``--out`` folder
another run holds), 3 the machine failed (disk, a worker, the Ray cluster),
130 interrupted (every row written is kept; ``--resume`` runs the rest). ``acp plot DIR``
redraws the summary and the plots of a results folder from its files alone.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path
from typing import Any

from acp_env.cli import EXIT_ENVIRONMENT

__all__ = ["register"]


def cmd_eval(args: argparse.Namespace) -> int:
    from acp_eval.backends import BackendError
    from acp_eval.runner import RunInterrupted, run_experiment

    out = Path(args.out)
    try:
        report = run_experiment(
            args.experiment,
            out,
            workers=args.workers,
            backend=args.backend,
            address=args.address,
            resume=args.resume,
            retry_errors=args.retry_errors,
            traces=True if args.traces else None,
            episode_wall_time_s=args.episode_timeout,
            progress=not args.no_progress,
            finish=not args.no_plots,
        )
    except RunInterrupted as stop:
        r = stop.report
        print(
            f"acp eval: interrupted: {r.already_done + r.ran} of {r.total} episodes are in "
            f"{out / 'episodes.csv'}; rerun with --resume to run the other {r.remaining}",
            file=sys.stderr,
        )
        return 130
    except BackendError as exc:
        print(f"acp eval: error: {exc}", file=sys.stderr)
        return EXIT_ENVIRONMENT
    print(
        f"acp eval: {report.ran} episode(s) run ({report.failed} failed), "
        f"{report.already_done} already done, {report.total} in the experiment; "
        f"{report.wall_time_s:.1f} s; results in {out}"
    )
    if report.failed:
        print(
            f"acp eval: {report.failed} episode(s) failed: see the status and message "
            f"columns of {out / 'episodes.csv'} (--resume --retry-errors reruns them)",
            file=sys.stderr,
        )
        return 1
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    if importlib.util.find_spec("matplotlib") is None:
        print(
            "acp plot: error: the figures need matplotlib: pip install 'acp[eval]'",
            file=sys.stderr,
        )
        return 1
    from acp_eval.plots import plot_all
    from acp_eval.summary import write_summary

    out = Path(args.dir)
    if not out.is_dir():
        raise ValueError(
            f"{out} is not a results folder"
            + (" (it is a file)" if out.exists() else "")
            + ": give the --out folder of `acp eval`"
        )
    csv_path, md_path = write_summary(out)
    written = plot_all(out)
    print(f"acp plot: {csv_path}, {md_path}")
    for path in written:
        print(f"  {path}")
    return 0


def register(sub: Any) -> None:
    """Add ``acp eval`` and ``acp plot`` to the ``acp`` parser's subparsers."""
    _add_eval(sub)
    _add_plot(sub)


def _add_eval(sub: Any) -> None:
    p = sub.add_parser(
        "eval",
        help="run an experiment: methods x scenarios x parameters x seeds",
        description="Run every episode of EXPERIMENT (a YAML file in "
        "configs/experiments/ or a shipped name) into DIR: "
        "episodes.csv, summary.csv/.md and plots/.",
        epilog="Exit status: 0 all episodes ran, 1 some episodes failed (they are "
        "recorded with status=error), 2 bad input (including a --out folder another run "
        "holds), 3 the machine failed (disk full, read-only folder, a worker or the Ray "
        "cluster died), 130 interrupted.",
    )
    p.add_argument("experiment", help="experiment YAML path or shipped name (e.g. smoke)")
    p.add_argument("--out", required=True, metavar="DIR", help="results folder")
    _add_backend_options(p)
    _add_results_options(p)
    p.set_defaults(func=cmd_eval)


def _add_backend_options(p: Any) -> None:
    """Where the episodes run: ``--workers``, ``--backend``, ``--address``."""
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="parallel episodes (default: the CPU cores; Ray: the cluster's CPUs)",
    )
    p.add_argument(
        "--backend",
        choices=["local", "ray"],
        default="local",
        help="local process pool or Ray tasks (pip install 'acp[ray]'); default: %(default)s",
    )
    p.add_argument(
        "--address",
        default=None,
        metavar="ADDR",
        help="Ray cluster address (default: start a local Ray)",
    )


def _add_results_options(p: Any) -> None:
    """What the run keeps and writes: resuming, traces, plots, the episode timeout."""
    p.add_argument(
        "--resume",
        action="store_true",
        help="keep the episodes already in DIR/episodes.csv and run the rest",
    )
    p.add_argument(
        "--retry-errors",
        action="store_true",
        help="with --resume, also rerun the episodes recorded as errors",
    )
    p.add_argument(
        "--traces",
        action="store_true",
        help="save per-step traces to DIR/traces/ (as traces: true does)",
    )
    p.add_argument(
        "--no-plots",
        action="store_true",
        help="skip the summary, the snapshot and the plots (`acp plot DIR` draws "
        "the summary and the plots later)",
    )
    p.add_argument(
        "--episode-timeout",
        type=float,
        default=None,
        metavar="S",
        help="wall-time limit of one episode [s]: one past it is recorded as an error "
        "(overrides the experiment's episode_wall_time_s)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _add_plot(sub: Any) -> None:
    p = sub.add_parser(
        "plot",
        help="redraw an experiment's summary tables and plots",
        description="Rewrite DIR/summary.csv, DIR/summary.md and DIR/plots/*.png "
        "from DIR/episodes.csv (and DIR/traces, DIR/snapshots).",
    )
    p.add_argument("dir", metavar="DIR", help="results folder of `acp eval`")
    p.set_defaults(func=cmd_plot)
