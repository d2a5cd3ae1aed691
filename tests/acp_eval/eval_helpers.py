"""Helpers shared by the evaluation tests (a plain module: tests/acp_eval is on sys.path)."""

from __future__ import annotations

import json

from acp_eval.results import TIMING_COLUMNS


def comparable(rows: list[dict[str, str]]) -> dict[str, dict[str, object]]:
    """Rows by id without the wall-clock columns (and wall-clock extras, *_ms / *_time_s)."""
    out: dict[str, dict[str, object]] = {}
    for r in rows:
        row: dict[str, object] = {k: v for k, v in r.items() if k not in TIMING_COLUMNS}
        extra = json.loads(r["extra_metrics"] or "{}")
        row["extra_metrics"] = {
            k: v for k, v in extra.items() if not (k.endswith("_ms") or k.endswith("wall_time_s"))
        }
        out[r["episode_id"]] = row
    return out
