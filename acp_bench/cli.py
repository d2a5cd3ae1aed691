"""The ``acp bench`` and ``acp warmup`` subcommands, registered through ``acp_env.commands``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

__all__ = ["register"]


def cmd_bench(args: argparse.Namespace) -> int:
    from acp_bench.harness import run_bench
    from acp_env.backend import BACKENDS

    backends = [b.strip() for b in args.backends.split(",") if b.strip()]
    bad = [b for b in backends if b not in BACKENDS]
    if bad or not backends:
        print(
            f"acp bench: --backends {args.backends!r}: expected a comma-separated list of "
            f"{', '.join(BACKENDS)}",
            file=sys.stderr,
        )
        return 2
    suites = [n.strip() for n in args.suites.split(",") if n.strip()] if args.suites else None
    try:
        run_bench(
            quick=args.quick,
            out=Path(args.out) if args.out else None,
            backends=backends,
            suites=suites,
        )
    except ValueError as exc:
        print(f"acp bench: --suites {args.suites!r}: {exc}", file=sys.stderr)
        return 2
    return 0


def cmd_warmup(args: argparse.Namespace) -> int:
    from acp_bench.suites import jit_times
    from acp_env.backend import numba_available, warmup

    if not numba_available():
        print(
            "acp warmup: numba is not available; the numpy backend needs no warm-up",
            file=sys.stderr,
        )
        return 1
    if args.workers is not None and args.workers < 1:
        print(f"acp warmup: --workers must be >= 1, got {args.workers}", file=sys.stderr)
        return 2
    result = warmup(workers=args.workers)
    print(f"compiled kernels cached in: {result['cache_dir']}")
    if result["workers"]:
        print(f"compiled in {result['workers']} parallel processes:")
        for name, seconds in result["compiled"].items():
            print(f"  {name:<16} {seconds:7.2f} s")
        print("then loaded here:")
    for name, seconds in result["parts"].items():
        print(f"  {name:<16} {seconds:7.2f} s")
    print(f"warm-up: {result['seconds']:.2f} s")
    if args.cold:
        times = jit_times(cold=True)
        print(
            f"fresh processes, empty cache: import {times['cold']['import_s']:.2f} s + compile "
            f"{times['cold']['warmup_s']:.2f} s ({times['cold']['workers']} compiling processes);"
            " then from the cache: import "
            f"{times['warm']['import_s']:.2f} s + load {times['warm']['warmup_s']:.2f} s"
        )
    return 0


def register(sub: Any) -> None:
    """Add ``acp bench`` and ``acp warmup`` to the ``acp`` parser's subparsers."""
    p = sub.add_parser("bench", help="measure env, particle filter and planner speed")
    p.add_argument("--quick", action="store_true", help="fewer repeats (a smoke run)")
    p.add_argument("--out", default=None, help="write the records as JSON to this file")
    p.add_argument(
        "--backends",
        default="numpy,numba",
        metavar="LIST",
        help="compute backends measured side by side in the env, PF and planner suites "
        "(default: %(default)s)",
    )
    p.add_argument(
        "--suites",
        default=None,
        metavar="LIST",
        help="comma-separated suites to run (default: every registered suite)",
    )
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser(
        "warmup",
        help="compile every numba kernel into the cache (first use), report the times",
    )
    p.add_argument(
        "--cold",
        action="store_true",
        help="also time a cold start (fresh process, empty cache) and a warm one (from the cache)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="processes that compile at once when the cache is cold (default: one per CPU, at "
        "most one per kernel family; 1: compile in this process)",
    )
    p.set_defaults(func=cmd_warmup)
