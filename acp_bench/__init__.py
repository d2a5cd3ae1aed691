"""``acp bench``: speed and memory figures of every part of the project, in one run.

=================  ===================================================================
``harness``        records, suites found by entry point (``acp_env.benchmarks``), table
``suites``         the env's suites: env vs MPE2, PF vs a dense reference, memory
``cli``            the ``acp bench`` subcommand (entry point ``acp_env.commands``)
=================  ===================================================================
"""

from __future__ import annotations

from acp_bench.harness import (
    ENTRY_POINT_GROUP,
    Record,
    Suite,
    discover_suites,
    format_table,
    machine_info,
    record,
    run_bench,
    run_suites,
)

__all__ = [
    "ENTRY_POINT_GROUP",
    "Record",
    "Suite",
    "discover_suites",
    "format_table",
    "machine_info",
    "record",
    "run_bench",
    "run_suites",
]
