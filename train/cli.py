"""``acp train TRAIN.yaml [--out DIR] [--resume] [--set KEY=VALUE]``.

Registered into the ``acp`` command through the entry-point group ``acp_env.commands``
(:func:`register`); ``python -m train.cli train ...`` runs the same command on its own. Bad input
(a bad config field, an unknown scenario, nothing to resume) is one line on stderr and exit
status 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from acp_env.config import safe_load_yaml

__all__ = ["cmd_train", "main", "register"]


def _parse_sets(items: Sequence[str] | None) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--set {item!r}: expected KEY=VALUE, e.g. total_steps=20000")
        try:
            out[key.strip()] = safe_load_yaml(value)
        except (yaml.YAMLError, ValueError) as exc:
            problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
            raise ValueError(
                f"--set {item!r}: the value is not valid YAML ({problem}); quote text that "
                "starts with @, [, {, etc."
            ) from None
    return out


def cmd_train(args: argparse.Namespace) -> int:
    from train.config import load_train_config

    config = load_train_config(args.config, overrides=_parse_sets(args.set))
    out = Path(args.out) if args.out else Path("runs") / config.name
    print(
        f"acp train {config.name}: {config.algorithm}, {config.env.scenario}, "
        f"{config.env.copies} copies x {config.n_slots // config.env.copies} learning robots "
        f"= {config.n_slots} slots, {config.env.workers or 'no'} worker processes, "
        f"{config.total_steps} agent-steps -> {out}{' (resuming)' if args.resume else ''}",
        flush=True,
    )
    from acp_env.cli import EXIT_ENVIRONMENT
    from train.trainer import train  # imports torch: after the config is known to be good
    from train.vec_env import WorkerDied

    try:
        result = train(config, out, resume=args.resume)
    except WorkerDied as exc:  # the machine's failure (OOM killer, kill), not bad input
        print(
            f"acp train: error: {exc}; the checkpoints written so far are in {out}: "
            "rerun with --resume to continue",
            file=sys.stderr,
        )
        return EXIT_ENVIRONMENT
    print(
        f"model: {result.model_path} ({result.num_timesteps} agent-steps; "
        f"{result.agent_steps_per_s:,.0f} agent-steps/s in this session, "
        f"{result.wall_time_s:.1f} s)"
    )
    if result.evaluation:
        print("evaluation: " + ", ".join(f"{k} {v:.4g}" for k, v in result.evaluation.items()))
    return 0


def register(subparsers: Any) -> None:
    """Add ``train`` to the ``acp`` subcommands (the ``acp_env.commands`` entry point)."""
    p = subparsers.add_parser(
        "train",
        help="train a learned policy with stable-baselines3",
        description="Train a learned search policy from a YAML config "
        "(configs/train/*.yaml or a path).",
    )
    p.add_argument("config", help="shipped train config name (e.g. smoke) or a YAML path")
    p.add_argument("--out", default=None, help="output folder (default: runs/<config name>)")
    p.add_argument(
        "--resume", action="store_true", help="continue the run in --out from its last checkpoint"
    )
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="config override by dotted path, e.g. --set total_steps=20000 (repeatable)",
    )
    p.set_defaults(func=cmd_train)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m train.cli train CONFIG ...``: the ``acp train`` command on its own."""
    from acp_env.cli import dispatch

    parser = argparse.ArgumentParser(prog="acp")
    register(parser.add_subparsers(dest="command", required=True, metavar="COMMAND"))
    return dispatch(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
