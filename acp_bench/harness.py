"""The benchmark harness of ``acp bench``: records, suites found by entry point, the table.

Every figure is a record ``{"name": str, "value": float, "unit": str, "params": {...}}``; the
names and params are stable across versions (DESIGN.md, "Benchmark output"). The first record is
``machine`` (value 0, the machine in ``params``), so a JSON file says where it was measured.

Every suite — the env's (:mod:`acp_bench.suites`), the evaluation suite's, the planners', the
trainer's — is registered the same way, in the entry-point group ``acp_env.benchmarks``: each
entry loads a callable ``(quick: bool) -> list[dict]`` of records of this shape. Suites run in
sorted name order; one that fails to load or raises becomes a ``suite_error`` record
(``params`` = {suite, error}), so a broken plugin is reported, not fatal.
"""

from __future__ import annotations

import json
import math
import os
import platform
import time
from collections.abc import Callable, Mapping, Sequence
from importlib.metadata import PackageNotFoundError, entry_points, version
from pathlib import Path
from typing import Any

import numpy as np

import acp_env
from acp_env.backend import interruption

__all__ = [
    "ENTRY_POINT_GROUP",
    "TARGETS",
    "Record",
    "Suite",
    "discover_suites",
    "format_table",
    "machine_info",
    "record",
    "run_bench",
    "run_suites",
    "select_suites",
    "speedups",
]

ENTRY_POINT_GROUP = "acp_env.benchmarks"

Record = dict[str, Any]
Suite = Callable[[bool], list[Record]]

# the open targets: name -> (params that select the record, comparison, bound)
TARGETS: dict[str, tuple[dict[str, Any], str, float]] = {
    "env_steps_per_s_over_mpe2": ({"n_particles": 1000, "backend": "numba"}, ">=", 3.0),
    "pf_step_over_dense": ({"n_particles": 2000, "backend": "numba"}, "<=", 0.15),
    "replan_ms": (
        {"horizon": 20, "n_particles": 2000, "stat": "median", "backend": "numba"},
        "<=",
        3.0,
    ),
    "allocate_us": ({"n_particles": 5000, "n_robots": 4, "backend": "numba"}, "<=", 1000.0),
    "episode_realtime_factor": ({"backend": "numba"}, ">=", 300.0),
    "jit_seconds": ({"cache": "cold", "part": "warmup"}, "<=", 30.0),
}
# suites whose figures depend on the compute backend: run once per backend
BACKEND_SUITES = ("env", "particle_filter", "baselines")
# suites that measure the backends themselves: run once, untagged
UNTAGGED_SUITES = ("jit",)


def record(name: str, value: float, unit: str, **params: Any) -> Record:
    """One benchmark record (the JSON shape of DESIGN.md, "Benchmark output")."""
    return {"name": name, "value": float(value), "unit": unit, "params": params}


def _check_record(rec: Any) -> Record:
    if not isinstance(rec, dict) or set(rec) != {"name", "value", "unit", "params"}:
        raise ValueError(
            f"a benchmark record must be a dict with keys name, value, unit, params; got {rec!r}"
        )
    if (
        not isinstance(rec["name"], str)
        or not isinstance(rec["unit"], str)
        or not isinstance(rec["params"], dict)
    ):
        raise ValueError(f"record {rec!r}: name and unit must be str, params a dict")
    value = float(rec["value"])
    if not math.isfinite(value):
        raise ValueError(f"record {rec['name']!r}: value must be finite, got {value}")
    # params as they will read back from the JSON file (numpy scalars -> numbers, tuples -> lists)
    params = json.loads(json.dumps(rec["params"], default=_to_builtin))
    return {"name": rec["name"], "value": value, "unit": rec["unit"], "params": params}


def _to_builtin(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"params value {obj!r} of type {type(obj).__name__} is not JSON-serialisable")


# ---------------------------------------------------------------------- machine


def _version(package: str) -> str:
    try:
        return version(package)
    except PackageNotFoundError:
        return "not installed"


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _pf_step_path() -> str:
    """Which compiled filter step this CPU runs: ``"one kernel"`` (``pf_step``, where numpy's
    float64 ``log``/``exp`` are the C library's), ``"three kernels"`` (numpy's SIMD ``log``/
    ``exp`` between them, e.g. on AVX-512 CPUs) or ``"numba unavailable"``."""
    from acp_env.backend import numba_available

    if not numba_available():
        return "numba unavailable"
    from acp_env._kernels.env import libm_is_numpys

    return "one kernel" if libm_is_numpys() else "three kernels"


def machine_info() -> dict[str, Any]:
    """Where the figures were measured: CPU, OS, Python, the versions that matter and the
    compiled filter step's path on this CPU (``pf_step_path``)."""
    affinity = getattr(os, "sched_getaffinity", None)
    return {
        "cpu_count": os.cpu_count(),
        "cpus_usable": len(affinity(0)) if affinity is not None else os.cpu_count(),
        "cpu_model": _cpu_model(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": _version("scipy"),
        "pymunk": _version("pymunk"),
        "pettingzoo": _version("pettingzoo"),
        "mpe2": _version("mpe2"),
        "numba": _version("numba"),
        "torch": _version("torch"),
        "acp": acp_env.__version__,
        "pf_step_path": _pf_step_path(),
    }


def discover_suites() -> dict[str, Suite]:
    """Suites registered by installed packages (group ``acp_env.benchmarks``), sorted by name.

    An entry point that fails to load becomes a suite that raises, so it is reported, not fatal.
    """
    suites: dict[str, Suite] = {}
    for ep in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        try:
            suites[ep.name] = ep.load()
        except Exception as exc:  # a broken plugin must not stop the benchmark
            suites[ep.name] = _failing_suite(exc)
    return suites


def _failing_suite(exc: Exception) -> Suite:
    def suite(quick: bool) -> list[Record]:
        raise RuntimeError(f"could not load the suite: {type(exc).__name__}: {exc}")

    return suite


def run_suites(suites: Mapping[str, Suite], quick: bool) -> list[Record]:
    """Run each suite in order; one that raises or returns bad records yields ``suite_error``."""
    out: list[Record] = []
    for name, suite in suites.items():
        print(f"  suite {name} ...", flush=True)  # suites take seconds to minutes: say which runs
        t0 = time.perf_counter()
        try:
            records = suite(quick)
            if not isinstance(records, list):
                raise TypeError(
                    f"a suite must return a list of records, got {type(records).__name__}"
                )
            out.extend([_check_record(r) for r in records])  # all or nothing
        except Exception as exc:  # report and carry on with the other suites
            interrupt = interruption(exc)  # Ctrl-C inside a compiled kernel stops the bench
            if interrupt is not None:
                raise interrupt from None
            message = f"{type(exc).__name__}: {exc}"
            print(f"  suite {name}: ERROR {message}", flush=True)
            out.append(record("suite_error", 0.0, "-", suite=name, error=message))
        else:
            print(
                f"  suite {name}: {len(records)} records in {time.perf_counter() - t0:.1f} s",
                flush=True,
            )
    return out


def _target_note(rec: Record) -> str:
    target = TARGETS.get(rec["name"])
    if target is None:
        return ""
    where, op, bound = target
    if any(rec["params"].get(k) != v for k, v in where.items()):
        return ""
    met = rec["value"] >= bound if op == ">=" else rec["value"] <= bound
    return f"target {op} {bound:g}: {'met' if met else 'NOT met'}"


def _format_value(value: float) -> str:
    if value == 0 or not math.isfinite(value):
        return f"{value:g}"
    if abs(value) >= 1e4:
        return f"{value:,.0f}"
    return f"{value:.4g}"


def format_table(records: Sequence[Record]) -> str:
    """A plain-text table: name, params, value, unit (and a target note where there is one)."""
    rows = [("name", "params", "value", "unit", "")]
    for rec in records:
        if rec["name"] == "machine":
            continue
        params = ", ".join(f"{k}={v}" for k, v in rec["params"].items())
        rows.append(
            (rec["name"], params, _format_value(rec["value"]), rec["unit"], _target_note(rec))
        )
    widths = [max(len(row[i]) for row in rows) for i in range(4)]
    lines = []
    for i, row in enumerate(rows):
        lines.append(
            f"{row[0]:<{widths[0]}}  {row[1]:<{widths[1]}}  {row[2]:>{widths[2]}}  "
            f"{row[3]:<{widths[3]}}  {row[4]}".rstrip()
        )
        if i == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)


def _tagged(records: list[Record], backend: str) -> list[Record]:
    for rec in records:
        rec["params"].setdefault("backend", backend)
    return records


_FASTER_IS_SMALLER = {"us", "ms", "s"}
_FASTER_IS_LARGER = {"1/s", "x"}


def speedups(records: Sequence[Record]) -> list[Record]:
    """``backend_speedup`` for every figure measured under both backends (numba over numpy;
    > 1 is faster)."""
    by_key: dict[tuple[str, str], dict[str, float]] = {}
    for rec in records:
        backend = rec["params"].get("backend")
        if rec["unit"] not in _FASTER_IS_SMALLER | _FASTER_IS_LARGER or backend is None:
            continue
        rest = {k: v for k, v in rec["params"].items() if k != "backend"}
        key = (rec["name"], json.dumps(rest, sort_keys=True))
        by_key.setdefault(key, {})[backend] = rec["value"]
    out = []
    for (name, params), values in by_key.items():
        if {"numpy", "numba"} <= values.keys():
            unit = next(r["unit"] for r in records if r["name"] == name)
            ratio = (
                values["numpy"] / values["numba"]
                if unit in _FASTER_IS_SMALLER
                else values["numba"] / values["numpy"]
            )
            out.append(record("backend_speedup", ratio, "ratio", figure=name, **json.loads(params)))
    return out


def _run_all(suites: Mapping[str, Suite], quick: bool, backends: Sequence[str]) -> list[Record]:
    """Each suite in order: the backend-dependent ones once per backend, tagged with it."""
    from acp_env.backend import get_backend, use_backend

    records: list[Record] = []
    for name, suite in suites.items():
        if name in BACKEND_SUITES:
            for backend in backends:
                with use_backend(backend):
                    print(f"  [{backend}]", end="", flush=True)
                    records += _tagged(run_suites({name: suite}, quick), backend)
        elif name in UNTAGGED_SUITES:
            records += run_suites({name: suite}, quick)
        else:
            records += _tagged(run_suites({name: suite}, quick), get_backend())
    return records


def select_suites(available: Mapping[str, Suite], names: Sequence[str] | None) -> dict[str, Suite]:
    """The suites named (all if ``names`` is None), in sorted order; raises ``ValueError``
    naming the unknown ones and the available ones."""
    if names is None:
        return dict(available)
    unknown = sorted(set(names) - set(available))
    if unknown:
        raise ValueError(
            f"unknown benchmark suite(s) {', '.join(unknown)}; available: {', '.join(available)}"
        )
    return {name: suite for name, suite in available.items() if name in names}


def run_bench(
    quick: bool = False,
    out: Path | None = None,
    backends: Sequence[str] = ("numpy", "numba"),
    suites: Sequence[str] | None = None,
) -> list[Record]:
    """Run every ``acp_env.benchmarks`` suite; print the table and return the records.

    ``quick`` runs tiny budgets (a smoke run); ``out`` also writes the records as a JSON list;
    ``suites`` selects suites by name (default: all; unknown names raise ``ValueError``).
    The backend-dependent suites (:data:`BACKEND_SUITES`) run once per backend in ``backends``
    (numba is skipped if it is not available), and ``backend_speedup`` records compare them;
    every kernel is compiled before anything is timed.
    """
    from acp_env.backend import numba_available, warmup

    selected = select_suites(discover_suites(), suites)
    info = machine_info()
    print(
        f"acp bench{' --quick' if quick else ''}: "
        + ", ".join(f"{k} {v}" for k, v in info.items()),
        flush=True,
    )
    usable = [b for b in backends if b != "numba" or numba_available()]
    if numba_available():
        print(f"  warm-up (compile or load every kernel): {warmup()['seconds']:.1f} s", flush=True)
    records = [record("machine", 0.0, "-", **info)]
    records += _run_all(selected, quick, usable)
    records += speedups(records)
    print(format_table(records), flush=True)
    if out is not None:
        path = Path(out)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(records, indent=2) + "\n", encoding="utf-8")
        print(f"records written to {path}", flush=True)
    return records
