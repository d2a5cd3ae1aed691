"""The ``acp bench`` subcommand, registered through the entry-point group ``acp_env.commands``."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

__all__ = ["register"]


def cmd_bench(args: argparse.Namespace) -> int:
    from acp_bench.harness import run_bench

    run_bench(quick=args.quick, out=Path(args.out) if args.out else None)
    return 0


def register(sub: Any) -> None:
    """Add ``acp bench`` to the ``acp`` parser's subparsers."""
    p = sub.add_parser("bench", help="measure env, particle filter and planner speed")
    p.add_argument("--quick", action="store_true", help="fewer repeats (a smoke run)")
    p.add_argument("--out", default=None, help="write the records as JSON to this file")
    p.set_defaults(func=cmd_bench)
