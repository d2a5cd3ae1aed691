"""The ``acp`` command line: demo, render, bench, eval, plot, and commands of other packages.

Other packages add subcommands through the entry-point group ``acp_env.commands`` (a callable
that receives argparse's subparsers and registers its parser with ``set_defaults(func=...)``,
``func(args) -> int``); ``acp train`` comes from ``train`` this way.

Every subcommand turns bad input (a bad scenario field, an unknown method) into one clean
message on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

import yaml

from acp_env.config import ScenarioError

__all__ = ["main"]


def _parse_sets(items: Sequence[str] | None) -> dict[str, Any]:
    """``["robots.count=3", "episode.mode=find"]`` -> overrides (values parsed as YAML)."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ScenarioError(f"--set {item!r}: expected KEY=VALUE, e.g. robots.count=3")
        out[key.strip()] = yaml.safe_load(value)
    return out


def _method_options(items: Sequence[str] | None) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--option {item!r}: expected NAME=VALUE, e.g. horizon=20")
        out[key.strip()] = yaml.safe_load(value)
    return out


def _run_and_record(
    scenario: str,
    method: str,
    seed: int,
    overrides: dict[str, Any],
    options: dict[str, Any],
    out: Path | None,
    frame_every: int,
    fps: int,
) -> dict[str, Any]:
    import acp_env
    from acp_env.policies import make_policy
    from acp_env.rollout import run_episode

    env = acp_env.parallel_env(scenario, render_mode="rgb_array" if out else None, **overrides)
    policy = make_policy(method, env, **options)
    result = run_episode(env, policy, seed=seed, frame_every=frame_every if out else 0)
    if out is not None:
        from acp_env.render import save_gif

        out.parent.mkdir(parents=True, exist_ok=True)
        save_gif(result.frames, out, fps=fps)
    env.close()
    return result.metrics


def _print_metrics(metrics: dict[str, Any]) -> None:
    width = max(len(k) for k in metrics)
    for key, value in metrics.items():
        if value is None or (isinstance(value, float) and math.isnan(value)):
            text = "—"
        elif isinstance(value, float):
            text = f"{value:.4g}"
        else:
            text = str(value)
        print(f"  {key:<{width}}  {text}")


def cmd_demo(args: argparse.Namespace) -> int:
    from acp_env.policies import available_policies

    method = args.method or ("pf_dwaa" if "pf_dwaa" in available_policies() else "random")
    options = _method_options(args.option)
    out = None if args.no_gif else Path(args.out)
    shown = ", ".join(f"{k}={v}" for k, v in options.items())
    print(
        f"acp demo: {args.scenario}, method {method}"
        + (f" ({shown})" if shown else "")
        + f", seed {args.seed}"
    )
    metrics = _run_and_record(
        args.scenario,
        method,
        args.seed,
        _parse_sets(args.set),
        options,
        out,
        args.frame_every,
        args.fps,
    )
    _print_metrics(metrics)
    if out is not None:
        print(f"animation: {out}")
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    out = Path(args.out)
    metrics = _run_and_record(
        args.scenario,
        args.method,
        args.seed,
        _parse_sets(args.set),
        _method_options(args.option),
        out,
        args.frame_every,
        args.fps,
    )
    _print_metrics(metrics)
    print(f"animation: {out}")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from acp_env.bench import run_bench

    run_bench(quick=args.quick, out=Path(args.out) if args.out else None)
    return 0


def cmd_eval(args: argparse.Namespace) -> int:
    from acp_env.evaluation.backends import BackendError
    from acp_env.evaluation.runner import RunInterrupted, run_experiment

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
        return 2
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
    from acp_env.evaluation.plots import plot_all
    from acp_env.evaluation.summary import write_summary

    out = Path(args.dir)
    csv_path, md_path = write_summary(out)
    written = plot_all(out)
    print(f"acp plot: {csv_path}, {md_path}")
    for path in written:
        print(f"  {path}")
    return 0


def _episode_args(p: argparse.ArgumentParser, scenario_default: str | None) -> None:
    if scenario_default is None:
        p.add_argument("scenario", help="shipped scenario name or path to a scenario YAML")
    else:
        p.add_argument(
            "--scenario",
            default=scenario_default,
            help="shipped scenario name or YAML path (default: %(default)s)",
        )
    p.add_argument("--seed", type=int, default=0, help="episode seed (default: %(default)s)")
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="scenario override by dotted path, e.g. --set robots.count=3 (repeatable)",
    )
    p.add_argument(
        "--option",
        action="append",
        metavar="NAME=VALUE",
        help="policy keyword option, e.g. --option horizon=20 (repeatable)",
    )
    p.add_argument(
        "--frame-every",
        type=int,
        default=2,
        help="keep one frame every N env steps (default: %(default)s)",
    )
    p.add_argument("--fps", type=int, default=10, help="GIF frame rate (default: %(default)s)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="acp",
        description="Active cooperative perception: multi-robot search with a "
        "shared particle filter, the paper's DWAA planners and RL.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("demo", help="run PF-DWAA on two_rooms, print its metrics, write a GIF")
    _episode_args(p, "two_rooms")
    p.add_argument(
        "--method",
        default=None,
        help="policy (default: pf_dwaa, or random if the baselines are not installed)",
    )
    p.add_argument("--out", default="demo.gif", help="GIF path (default: %(default)s)")
    p.add_argument("--no-gif", action="store_true", help="do not render")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("render", help="run one episode of a method and write an animated GIF")
    _episode_args(p, None)
    p.add_argument("--method", default="random", help="registered policy (default: random)")
    p.add_argument("--out", default="episode.gif", help="GIF path (default: %(default)s)")
    p.set_defaults(func=cmd_render)

    p = sub.add_parser("bench", help="measure env, particle filter and planner speed")
    p.add_argument("--quick", action="store_true", help="fewer repeats (a smoke run)")
    p.add_argument("--out", default=None, help="write the records as JSON to this file")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser(
        "eval",
        help="run an experiment: methods x scenarios x parameters x seeds",
        description="Run every episode of EXPERIMENT (a YAML file in "
        "configs/experiments/ or a shipped name) into DIR: "
        "episodes.csv, summary.csv/.md and plots/.",
        epilog="Exit status: 0 all episodes ran, 1 some episodes failed (they are "
        "recorded with status=error), 2 bad input, 130 interrupted.",
    )
    p.add_argument("experiment", help="experiment YAML path or shipped name (e.g. smoke)")
    p.add_argument("--out", required=True, metavar="DIR", help="results folder")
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
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_eval)

    p = sub.add_parser(
        "plot",
        help="redraw an experiment's summary tables and plots",
        description="Rewrite DIR/summary.csv, DIR/summary.md and DIR/plots/*.png "
        "from DIR/episodes.csv (and DIR/traces, DIR/snapshots).",
    )
    p.add_argument("dir", metavar="DIR", help="results folder of `acp eval`")
    p.set_defaults(func=cmd_plot)

    # subcommands of other packages (e.g. `acp train` from train/), found by entry point so
    # that acp_env imports none of them: each is a callable taking the subparsers object
    for ep in sorted(entry_points(group="acp_env.commands"), key=lambda e: e.name):
        ep.load()(sub)
    return parser


def dispatch(args: argparse.Namespace) -> int:
    """Run a parsed subcommand: bad input is one message and exit 2, Ctrl-C exit 130."""
    try:
        return int(args.func(args))
    except (ScenarioError, ValueError, FileNotFoundError) as exc:
        print(f"acp {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"acp {args.command}: interrupted", file=sys.stderr)
        return 130


def main(argv: Sequence[str] | None = None) -> int:
    return dispatch(build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
