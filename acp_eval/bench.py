"""Benchmark suite of the evaluation runner: episodes per minute, scaling, Ray's overhead.

``run(quick) -> list[record]`` (records as in :mod:`acp_bench.harness`), registered in the
``acp_env.benchmarks`` entry-point group so that ``acp bench`` runs it.

The workload is the ``smoke`` experiment (two_rooms, 2 robots, 300 particles, random and
pf_dwaa with K = 10) with more seeds and 60 s episodes (300 env steps), so that the episodes,
not the start-up, dominate; ``eval_startup_s`` gives the fixed cost apart.

==========================  =========  ===========================================================
name                        unit       what
==========================  =========  ===========================================================
eval_episodes_per_min       1/min      ``run_experiment`` end to end (workers started, rows
                                       written; no summary, no plots): ``backend`` local with
                                       ``workers`` 1 and 2, ray with 2
eval_scaling_2_over_1       ratio      local episodes per minute at 2 workers / at 1 (ideal 2)
eval_ray_overhead_ratio     ratio      Ray wall time / local wall time, 2 workers, same episodes
                                       (Ray's start and shutdown included; 1 = no overhead)
eval_startup_s              s          the fixed cost: a run of two one-step episodes
                                       (pool or Ray start, imports, env and policy set-up)
==========================  =========  ===========================================================

Without Ray installed the Ray records are left out. The configurations run the same episodes, in
alternating order over the repeats, and the median wall time is reported.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from acp_eval.config import load_experiment
from acp_eval.runner import run_experiment

__all__ = ["run", "time_run"]

Record = dict[str, Any]


def _record(name: str, value: float, unit: str, **params: Any) -> Record:
    return {"name": name, "value": float(value), "unit": unit, "params": params}


def _workload(n_seeds: int, max_time_s: float = 60.0) -> dict[str, Any]:
    """The smoke experiment with ``n_seeds`` seeds and ``max_time_s`` episodes, no traces."""
    data = load_experiment("smoke").config.model_dump(mode="json")
    data.update(
        seeds=n_seeds,
        traces=False,
        snapshot={"enabled": False},
        episode={"max_time": max_time_s},
    )
    return data


def time_run(experiment: dict[str, Any], backend: str, workers: int) -> tuple[float, int]:
    """Wall time [s] of one ``run_experiment`` into a fresh folder, and the episodes run."""
    with tempfile.TemporaryDirectory(prefix="acp-bench-eval-") as tmp:
        t0 = time.perf_counter()
        report = run_experiment(
            experiment,
            Path(tmp) / "out",
            workers=workers,
            backend=backend,
            progress=False,
            finish=False,
        )
        elapsed = time.perf_counter() - t0
    if report.failed:
        raise RuntimeError(f"{report.failed} of {report.ran} benchmark episodes failed")
    return elapsed, report.ran


def _ray_available() -> bool:
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True


def run(quick: bool) -> list[Record]:
    """Measure the runner on the smoke workload; ``quick`` uses fewer seeds and one repeat."""
    n_seeds, repeats = (4, 1) if quick else (12, 3)
    experiment = _workload(n_seeds)
    configs: list[tuple[str, int]] = [("local", 1), ("local", 2)]
    if _ray_available():
        configs.append(("ray", 2))
    times: dict[tuple[str, int], list[float]] = {c: [] for c in configs}
    n_episodes = 0
    for k in range(repeats):
        order = configs if k % 2 == 0 else configs[::-1]
        for backend, workers in order:
            elapsed, n_episodes = time_run(experiment, backend, workers)
            times[(backend, workers)].append(elapsed)
    wall = {c: statistics.median(v) for c, v in times.items()}
    rate = {c: 60.0 * n_episodes / w for c, w in wall.items()}
    common = {"experiment": "smoke", "episodes": n_episodes, "max_time_s": 60.0}
    records = [
        _record("eval_episodes_per_min", rate[c], "1/min", backend=c[0], workers=c[1], **common)
        for c in configs
    ]
    records.append(
        _record("eval_scaling_2_over_1", rate[("local", 2)] / rate[("local", 1)], "ratio", **common)
    )
    if ("ray", 2) in wall:
        records.append(
            _record(
                "eval_ray_overhead_ratio",
                wall[("ray", 2)] / wall[("local", 2)],
                "ratio",
                workers=2,
                **common,
            )
        )
    for backend, workers in configs:
        # one seed: one one-step episode per smoke method (2, enough for 2 workers)
        startup, _ = time_run(_workload(1, max_time_s=0.2), backend, workers)
        records.append(_record("eval_startup_s", startup, "s", backend=backend, workers=workers))
    return records
