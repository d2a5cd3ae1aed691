"""The ``acp`` command line: ``demo`` and ``render`` of the env, and the commands of other packages.

Other packages add subcommands through the entry-point group ``acp_env.commands`` (a callable
that receives argparse's subparsers and registers its parser with ``set_defaults(func=...)``,
``func(args) -> int``); ``acp eval``/``acp plot`` come from
``acp_eval``, ``acp bench`` from ``acp_bench`` and ``acp train`` from ``train`` this way.

Every subcommand turns bad input (a bad scenario field, an unknown method, an ``--out`` that
cannot be a folder) into one clean message on stderr and exit status 2, and a failure of the
machine rather than of the input (a full disk, a read-only folder, a crashed worker, an
unreachable Ray cluster) into one message and exit status 3 — never a traceback.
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

from acp_env.backend import interruption
from acp_env.config import ScenarioError

__all__ = ["EXIT_BAD_INPUT", "EXIT_ENVIRONMENT", "main"]

EXIT_BAD_INPUT = 2  # the command line or a file it names is wrong: fix the input
EXIT_ENVIRONMENT = 3  # the machine failed (disk full, read-only, a worker died): not the input


def _yaml_value(flag: str, item: str, value: str) -> Any:
    """The YAML value of ``flag KEY=VALUE``; a value that is not YAML is a ``ValueError``."""
    from acp_env.config import safe_load_yaml

    try:
        return safe_load_yaml(value)
    except (yaml.YAMLError, ValueError) as exc:
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ScenarioError(
            f"{flag} {item!r}: the value is not valid YAML ({problem}); quote text "
            "that starts with @, [, {, etc. (e.g. description='\"[draft]\"')"
        ) from None


def _parse_sets(items: Sequence[str] | None) -> dict[str, Any]:
    """``["robots.count=3", "episode.mode=find"]`` -> overrides (values parsed as YAML)."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ScenarioError(f"--set {item!r}: expected KEY=VALUE, e.g. robots.count=3")
        out[key.strip()] = _yaml_value("--set", item, value)
    return out


def _method_options(items: Sequence[str] | None) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--option {item!r}: expected NAME=VALUE, e.g. horizon=20")
        out[key.strip()] = _yaml_value("--option", item, value)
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
    from acp_env.rollout import StepProgress, run_episode

    env = acp_env.parallel_env(scenario, render_mode="rgb_array" if out else None, **overrides)
    policy = make_policy(method, env, **options)
    result = run_episode(
        env, policy, seed=seed, frame_every=frame_every if out else 0, on_step=StepProgress()
    )
    if out is not None:
        from acp_env.render import save_gif

        print(f"writing {len(result.frames)} frames to {out}", file=sys.stderr, flush=True)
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

    # subcommands of other packages (eval, plot, bench, train), found by entry point so that
    # acp_env imports none of them: each is a callable taking the subparsers object
    for ep in sorted(entry_points(group="acp_env.commands"), key=lambda e: e.name):
        ep.load()(sub)
    return parser


def _os_error(exc: OSError) -> str:
    """``OSError`` as one line: what failed, on which path (no errno prefix)."""
    what = exc.strerror or str(exc) or type(exc).__name__
    names = [n for n in (exc.filename, exc.filename2) if n is not None]
    return f"{what}: {' -> '.join(str(n) for n in names)}" if names else what


# a path that cannot be what the command needs (a file where a folder goes) is bad input;
# any other OSError (full disk, read-only, permissions, a broken pipe) is the machine's
_BAD_INPUT = (ScenarioError, ValueError, FileNotFoundError, NotADirectoryError, IsADirectoryError)


def dispatch(args: argparse.Namespace) -> int:
    """Run a parsed subcommand: bad input is one message and exit 2, a failure of the machine
    (an ``OSError`` such as a full disk, a crashed worker) one message and exit 3, Ctrl-C 130."""
    try:
        try:
            return int(args.func(args))
        except SystemError as exc:  # Ctrl-C inside a compiled kernel comes wrapped in one
            interrupt = interruption(exc)
            if interrupt is None:
                raise
            raise interrupt from None
    except _BAD_INPUT as exc:
        text = _os_error(exc) if isinstance(exc, OSError) else str(exc)
        print(f"acp {args.command}: error: {text}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (OSError, EOFError) as exc:  # BrokenPipeError, ENOSPC, EROFS, EACCES, ...
        text = _os_error(exc) if isinstance(exc, OSError) else f"{type(exc).__name__}: {exc}"
        print(f"acp {args.command}: error: {text}", file=sys.stderr)
        return EXIT_ENVIRONMENT
    except KeyboardInterrupt:
        print(f"acp {args.command}: interrupted", file=sys.stderr)
        return 130


def main(argv: Sequence[str] | None = None) -> int:
    return dispatch(build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
