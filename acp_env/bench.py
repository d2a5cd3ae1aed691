"""``acp bench``: speed and memory figures of the env core, with a peer and a reference beside them.

Every figure is a record ``{"name": str, "value": float, "unit": str, "params": {...}}``; the
names and params are stable across versions (DESIGN.md, "Benchmark output"). The first record is
``machine`` (value 0, the machine in ``params``), so a JSON file says where it was measured.

============================  ======  ============================================================
name                          unit    what
============================  ======  ============================================================
env_steps_per_s               1/s     ``ACPParallelEnv.step`` on two_rooms, 4 robots, N = 1000 and
                                      2000 particles (obs, rewards, infos included)
mpe2_simple_spread_steps_     1/s     MPE2 ``simple_spread_v3`` parallel env, N = 4 agents,
per_s                                 continuous actions, measured the same way in the same run
env_steps_per_s_over_mpe2     ratio   ours / MPE2 at N = 1000 (target >= 2)
pf_step_us                    µs      one ``ParticleFilter.step`` (predict, update, resample),
                                      N = 1000 / 2000 / 5000, 4 robots, negative readings;
                                      ``stat`` = median | p95 over single steps
pf_step_dense_reference_us    µs      the same step computed densely (:func:`dense_pf_step`)
pf_step_over_dense            ratio   median PF step / median dense step (target <= 0.25 at 2000)
env_memory_bytes              B       one env instance, constructed and reset in a fresh process
                                      (``method`` = tracemalloc_peak | tracemalloc_retained)
jit_seconds                   s       numba start-up in a fresh process: ``part`` = import (``import
                                      acp_env``) | warmup (every kernel); ``cache`` = cold (empty
                                      cache: compile) | warm (load from the cache)
backend_speedup               ratio   numba backend over numpy backend for one figure measured
                                      under both in the same run (``figure``; > 1 is faster)
suite_error                   -       a suite that raised: ``params`` = {suite, error}
============================  ======  ============================================================

Backends. The suites whose figures depend on the compute backend (``env``, ``particle_filter``
and the planners' ``baselines``) run once per backend of ``backends`` (default numpy, then
numba), each record with ``params["backend"]``; the others run once, on the active backend. All
kernels are compiled (or loaded from the cache) before anything is timed.

How it is measured: ``time.perf_counter`` around the measured calls only, a warm-up first, then
several repeats, medians reported. Env actions are pre-drawn uniform random actions (a table
cycled through), so action sampling is not counted; resets at the end of an episode happen off
the clock. Our env and MPE2 are measured in alternating blocks, and so are the PF and its dense
reference, so that load on a shared machine hits both alike.

Other packages add figures through the entry-point group ``acp_env.benchmarks``: each entry
loads a callable ``(quick: bool) -> list[dict]`` of records of this shape; they run after the
built-in suites in sorted name order, and a suite that raises becomes a ``suite_error`` record.
"""

from __future__ import annotations

import cProfile
import gc
import io
import json
import math
import os
import platform
import pstats
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from importlib.metadata import PackageNotFoundError, entry_points, version
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

import acp_env
from acp_env.backend import use_backend
from acp_env.belief import ParticleFilter, systematic_resample
from acp_env.evaluation import bench as eval_bench
from acp_env.maps import FloorPlan
from acp_env.sensors import RFIDSensor

__all__ = [
    "ENTRY_POINT_GROUP",
    "dense_pf_step",
    "dense_predict",
    "dense_update",
    "discover_suites",
    "format_table",
    "jit_times",
    "machine_info",
    "profile_env",
    "run_bench",
    "run_suites",
    "speedups",
]

ENTRY_POINT_GROUP = "acp_env.benchmarks"

Record = dict[str, Any]
Suite = Callable[[bool], list[Record]]
FloatArray = NDArray[np.float64]

SCENARIO = "two_rooms"
N_ROBOTS = 4
ENV_PARTICLES = (1000, 2000)
PF_PARTICLES = (1000, 2000, 5000)
MPE2_MAX_CYCLES = 25  # simple_spread's default episode length [steps]
MEMORY_SCENARIOS = ("two_rooms", "hospital")
# the targets: name -> (params that select the record, comparison, bound)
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


def machine_info() -> dict[str, Any]:
    """Where the figures were measured: CPU, OS, Python and the versions that matter."""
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
        "acp": acp_env.__version__,
    }


# ---------------------------------------------------------------------- env vs MPE2


def _block_rate(env: Any, actions: Sequence[Mapping[str, Any]], n_steps: int, start: int) -> float:
    """Steps per second of ``n_steps`` env steps; resets (episode ends) off the clock."""
    step = env.step
    elapsed = 0.0
    n_actions = len(actions)
    for k in range(n_steps):
        action = actions[(start + k) % n_actions]
        t0 = time.perf_counter()
        step(action)
        elapsed += time.perf_counter() - t0
        if not env.agents:
            env.reset()
    return n_steps / elapsed


def _random_actions(
    env: Any,
    n: int,
    low: float,
    high: float,
    rng: np.random.Generator,
) -> list[dict[str, NDArray[np.float32]]]:
    return [
        {
            a: rng.uniform(low, high, env.action_space(a).shape).astype(np.float32)
            for a in env.possible_agents
        }
        for _ in range(n)
    ]


def _make_env(n_particles: int) -> acp_env.ACPParallelEnv:
    overrides: dict[str, Any] = {"filter.n_particles": n_particles, "robots.count": N_ROBOTS}
    return acp_env.parallel_env(SCENARIO, **overrides)


def bench_env(quick: bool) -> list[Record]:
    """``env_steps_per_s`` (N = 1000, 2000), MPE2 simple_spread and their ratio."""
    warmup, repeats, n_steps = (10, 3, 30) if quick else (100, 11, 500)
    rng = np.random.default_rng(0)
    envs: dict[str, Any] = {}
    actions: dict[str, list[dict[str, NDArray[np.float32]]]] = {}
    for n in ENV_PARTICLES:
        env = _make_env(n)
        envs[f"acp_{n}"] = env
        actions[f"acp_{n}"] = _random_actions(env, 512, -1.0, 1.0, rng)
    out: list[Record] = []
    try:
        from mpe2 import simple_spread_v3
    except ImportError as exc:
        out.append(
            record(
                "suite_error",
                0.0,
                "-",
                suite="mpe2_simple_spread",
                error=f"mpe2 is not installed ({exc}); pip install 'acp[dev]'",
            )
        )
    else:
        mpe = simple_spread_v3.parallel_env(
            N=N_ROBOTS, continuous_actions=True, max_cycles=MPE2_MAX_CYCLES
        )
        envs["mpe2"] = mpe
        actions["mpe2"] = _random_actions(mpe, 512, 0.0, 1.0, rng)  # its Box is [0, 1]^5
    rates: dict[str, list[float]] = {key: [] for key in envs}
    for key, env in envs.items():
        env.reset(seed=0)
        _block_rate(env, actions[key], warmup, 0)
    for r in range(repeats):  # alternate blocks: machine load hits every env alike
        for key, env in envs.items():
            gc.collect()
            rates[key].append(_block_rate(env, actions[key], n_steps, warmup + r * n_steps))
    for n in ENV_PARTICLES:
        out.append(
            record(
                "env_steps_per_s",
                statistics.median(rates[f"acp_{n}"]),
                "1/s",
                scenario=SCENARIO,
                n_particles=n,
                n_robots=N_ROBOTS,
            )
        )
    if "mpe2" in rates:
        mpe_rate = statistics.median(rates["mpe2"])
        out.append(
            record(
                "mpe2_simple_spread_steps_per_s",
                mpe_rate,
                "1/s",
                scenario="simple_spread_v3",
                n_agents=N_ROBOTS,
                continuous_actions=True,
                max_cycles=MPE2_MAX_CYCLES,
            )
        )
        ours = statistics.median(rates["acp_1000"])
        out.append(
            record(
                "env_steps_per_s_over_mpe2",
                ours / mpe_rate,
                "ratio",
                scenario=SCENARIO,
                n_particles=1000,
                n_robots=N_ROBOTS,
            )
        )
    for env in envs.values():
        env.close()
    return out


# ---------------------------------------------------------------------- dense reference PF


def dense_predict(
    positions: FloatArray, sigma: float, floorplan: FloorPlan, rng: np.random.Generator
) -> FloatArray:
    """Random walk N(0, σ²) per axis; every move is wall-checked with ``segments_free``.

    positions (N, 2) [m] -> new (N, 2) [m]; a rejected move leaves the particle where it was.
    Draws from ``rng`` exactly as ``ParticleFilter.predict`` does.
    """
    proposals = positions + sigma * rng.standard_normal(positions.shape)
    ok = floorplan.segments_free(positions, proposals)
    return np.where(ok[:, None], proposals, positions)


def dense_update(
    log_weights: FloatArray,
    positions: FloatArray,
    robot_xy: FloatArray,
    readings: NDArray[np.bool_],
    sensor: RFIDSensor,
) -> FloatArray:
    """Bayes' rule over every (robot, particle) pair, no culling: the normalised log-posterior.

    log_weights (N,), positions (N, 2) [m], robot_xy (m, 2) [m], readings (m,) bool.
    If every weight collapses to zero the prior is returned (``ParticleFilter.update`` without
    an ``rng`` does the same). Wall occlusion is not modelled.
    """
    if sensor.occlusion:
        raise ValueError("dense_update: the dense reference does not model wall occlusion")
    xy = np.asarray(robot_xy, dtype=np.float64).reshape(-1, 2)
    z = np.asarray(readings, dtype=bool).reshape(-1)
    distances = np.hypot(
        positions[None, :, 0] - xy[:, 0, None], positions[None, :, 1] - xy[:, 1, None]
    )  # (m, N) [m]
    p_true = sensor.fp + (1.0 - sensor.fp - sensor.fn) * sensor.profile(distances)
    likelihood = np.where(z[:, None], p_true, 1.0 - p_true)
    with np.errstate(divide="ignore"):
        log_w = log_weights + np.log(likelihood).sum(axis=0)
    top = log_w.max()
    if not np.isfinite(top):
        return log_weights
    shifted = log_w - top
    return shifted - math.log(np.exp(shifted).sum())


def dense_pf_step(
    positions: FloatArray,
    log_weights: FloatArray,
    robot_xy: FloatArray,
    readings: NDArray[np.bool_],
    floorplan: FloorPlan,
    sensor: RFIDSensor,
    sigma: float,
    rng: np.random.Generator,
) -> tuple[FloatArray, FloatArray]:
    """One dense PF iteration (predict → update → systematic resampling): (positions, log_w)."""
    positions = dense_predict(positions, sigma, floorplan, rng)
    log_weights = dense_update(log_weights, positions, robot_xy, readings, sensor)
    idx = systematic_resample(np.exp(log_weights), rng)
    n = len(positions)
    return positions[idx], np.full(n, -math.log(n))


def _sweeps(floorplan: FloorPlan, n_steps: int, n_robots: int, step_m: float = 0.4) -> FloatArray:
    """(n_steps, m, 2) [m]: robots patrolling side-by-side strips of the largest room.

    ``step_m`` per PF step is 2 m/s × 0.2 s; the rows alternate between the lower and upper
    third of the room.
    """
    room = max(floorplan.rooms, key=lambda r: r.area)
    width = (room.x1 - room.x0) / n_robots
    span = width - 1.0  # keep 0.5 m from the strip ends
    t = np.arange(n_steps)[:, None] * step_m
    phase = np.mod(t, 2.0 * span)
    offset = np.where(phase < span, phase, 2.0 * span - phase)
    xs = room.x0 + 0.5 + width * np.arange(n_robots)[None, :] + offset
    ys = room.y0 + (room.y1 - room.y0) * np.where(np.arange(n_robots) % 2 == 0, 1 / 3, 2 / 3)
    return np.stack([xs, np.broadcast_to(ys, xs.shape)], axis=-1)


def bench_pf(quick: bool) -> list[Record]:
    """``pf_step_us`` and ``pf_step_dense_reference_us`` at every N, and their ratio."""
    warmup, repeats, n_steps = (3, 3, 10) if quick else (20, 15, 40)
    # the reader without wall occlusion: the comparison is about culling, and the dense
    # reference does not model occlusion (two_rooms itself has it on)
    cfg = acp_env.load_scenario(SCENARIO, overrides={"sensor.occlusion": False})
    floorplan = FloorPlan(cfg.map)
    sensor = RFIDSensor(cfg.sensor, floorplan)
    sigma = cfg.filter.sigma
    robots = _sweeps(floorplan, warmup + n_steps, N_ROBOTS)
    readings = np.zeros(N_ROBOTS, dtype=bool)  # negative readings: what happens during search
    out: list[Record] = []
    for n in PF_PARTICLES:
        pf = ParticleFilter(floorplan, n, sigma, np.random.default_rng(n))
        initial = pf.positions.copy()
        uniform = np.full(n, -math.log(n))
        times: dict[str, list[float]] = {"pf": [], "dense": []}
        for r in range(repeats + 1):  # repeat 0 is the warm-up
            steps = range(warmup) if r == 0 else range(warmup, warmup + n_steps)
            pf.set_particles(initial)
            rng = np.random.default_rng(r)
            gc.collect()
            for k in steps:
                t0 = time.perf_counter()
                pf.step(robots[k], readings, sensor, rng)
                if r:
                    times["pf"].append(time.perf_counter() - t0)
            positions, log_w = initial.copy(), uniform.copy()
            rng = np.random.default_rng(r)  # the same noise: both filters do the same work
            gc.collect()
            with use_backend("numpy"):  # the reference is numpy whatever the filter runs on
                for k in steps:
                    t0 = time.perf_counter()
                    positions, log_w = dense_pf_step(
                        positions, log_w, robots[k], readings, floorplan, sensor, sigma, rng
                    )
                    if r:
                        times["dense"].append(time.perf_counter() - t0)
        medians = {}
        for key, name in (("pf", "pf_step_us"), ("dense", "pf_step_dense_reference_us")):
            us = np.array(times[key]) * 1e6
            medians[key] = float(np.median(us))
            out.append(
                record(name, medians[key], "us", n_particles=n, n_robots=N_ROBOTS, stat="median")
            )
            out.append(
                record(
                    name,
                    float(np.percentile(us, 95)),
                    "us",
                    n_particles=n,
                    n_robots=N_ROBOTS,
                    stat="p95",
                )
            )
        out.append(
            record(
                "pf_step_over_dense",
                medians["pf"] / medians["dense"],
                "ratio",
                n_particles=n,
                n_robots=N_ROBOTS,
            )
        )
    return out


# ---------------------------------------------------------------------- memory


def _memory_child(scenarios: Sequence[str]) -> None:
    """Print, as JSON, tracemalloc figures of constructing and resetting one env per scenario.

    Run in a fresh interpreter so that no floor plan is cached yet (envs share floor plans);
    numba and the kernels are loaded first (once per process, ~30 MB of Python objects).
    """
    import tracemalloc

    from acp_env.backend import numba_available, warmup
    from acp_env.env import _floorplan_from_json

    if numba_available():  # numba and the compiled kernels are per process, not per env
        warmup()
        _floorplan_from_json.cache_clear()
    rows = []
    for name in scenarios:
        gc.collect()
        tracemalloc.start()
        env = acp_env.parallel_env(name)
        env.reset(seed=0)
        gc.collect()
        retained, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        rows.append(
            {
                "scenario": name,
                "peak": peak,
                "retained": retained,
                "n_particles": env.config.filter.n_particles,
                "n_robots": env.n_robots,
            }
        )
        env.close()
        del env
    print(json.dumps(rows))


def bench_memory(quick: bool) -> list[Record]:
    """``env_memory_bytes``: tracemalloc peak and retained bytes of one env (construct + reset).

    tracemalloc sees Python objects and numpy buffers, not pymunk's C allocations.
    """
    code = f"from acp_env.bench import _memory_child; _memory_child({list(MEMORY_SCENARIOS)!r})"
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=600, check=False
    )
    if proc.returncode != 0:
        raise RuntimeError(f"memory child process failed: {proc.stderr.strip()[-500:]}")
    out = []
    for row in json.loads(proc.stdout.strip().splitlines()[-1]):
        for method in ("peak", "retained"):
            out.append(
                record(
                    "env_memory_bytes",
                    row[method],
                    "B",
                    scenario=row["scenario"],
                    n_particles=row["n_particles"],
                    n_robots=row["n_robots"],
                    method=f"tracemalloc_{method}",
                )
            )
    return out


# ---------------------------------------------------------------------- JIT start-up


# run by a fresh interpreter: the seconds of ``import acp_env`` (and numba, at the backend's first
# use) and of compiling or loading every kernel, as JSON
_JIT_CHILD = """
import json, time
t0 = time.perf_counter()
import acp_env
from acp_env import backend
backend.numba_available()
imported = time.perf_counter() - t0
print(json.dumps({"import_s": imported, "warmup_s": backend.warmup()["seconds"]}))
"""


def _run_jit_child(cache_dir: str | None) -> dict[str, float]:
    """Run ``_JIT_CHILD`` in a fresh interpreter, with ``NUMBA_CACHE_DIR=cache_dir`` if given
    (else the same cache as this process)."""
    env = {**os.environ, "ACP_BACKEND": "numba"}
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    proc = subprocess.run(
        [sys.executable, "-c", _JIT_CHILD],
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
        env=env,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"JIT child process failed: {proc.stderr.strip()[-500:]}")
    times: dict[str, float] = json.loads(proc.stdout.strip().splitlines()[-1])
    return times


def jit_times(cold: bool) -> dict[str, dict[str, float]]:
    """Start-up of the numba backend in fresh processes: ``{"cold": ..., "warm": ...}``, each
    ``{"import_s", "warmup_s"}``. ``cold`` uses an empty cache dir (everything compiles), then
    the same dir again (everything loads); without ``cold`` only a start from this process's
    cache (call :func:`acp_env.backend.warmup` first to fill it)."""
    import tempfile

    if not cold:
        return {"warm": _run_jit_child(None)}
    with tempfile.TemporaryDirectory(prefix="acp-jit-") as cache:
        first = _run_jit_child(cache)
        return {"cold": first, "warm": _run_jit_child(cache)}


def bench_jit(quick: bool) -> list[Record]:
    """``jit_seconds``: cold (full run only) and warm start-up of the numba backend."""
    from acp_env.backend import numba_available

    if not numba_available():
        return []
    out = []
    for cache, times in jit_times(cold=not quick).items():
        for part in ("import", "warmup"):
            out.append(record("jit_seconds", times[f"{part}_s"], "s", part=part, cache=cache))
    return out


# ---------------------------------------------------------------------- profile


def profile_env(n_steps: int = 1000, n_particles: int = 1000, top: int = 12) -> str:
    """cProfile of ``n_steps`` two_rooms steps (4 robots, fixed actions): top functions by tottime.

    Fixed actions: robot i drives at (0.5, ±0.1)·max_speed; 50 warm-up steps, then a fresh
    episode; resets when an episode ends.
    """
    env = _make_env(n_particles)
    actions = {
        a: np.array([0.5, 0.1 if i % 2 else -0.1], dtype=np.float32)
        for i, a in enumerate(env.possible_agents)
    }
    env.reset(seed=0)
    for _ in range(50):
        env.step(actions)
    env.reset(seed=0)
    profiler = cProfile.Profile()
    profiler.enable()
    for _ in range(n_steps):
        env.step(actions)
        if not env.agents:
            env.reset()
    profiler.disable()
    buf = io.StringIO()
    pstats.Stats(profiler, stream=buf).sort_stats("tottime").print_stats(top)
    return buf.getvalue()


# ---------------------------------------------------------------------- suites and output

BUILTIN_SUITES: dict[str, Suite] = {
    "jit": bench_jit,
    "env": bench_env,
    "particle_filter": bench_pf,
    "memory": bench_memory,
    "evaluation": eval_bench.run,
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
        t0 = time.perf_counter()
        try:
            records = suite(quick)
            if not isinstance(records, list):
                raise TypeError(
                    f"a suite must return a list of records, got {type(records).__name__}"
                )
            out.extend([_check_record(r) for r in records])  # all or nothing
        except Exception as exc:  # report and carry on with the other suites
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
    """``backend_speedup`` for every figure measured under both backends (numba over numpy)."""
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


def run_bench(
    quick: bool = False, out: Path | None = None, backends: Sequence[str] = ("numpy", "numba")
) -> list[Record]:
    """Run the built-in suites, then every ``acp_env.benchmarks`` suite; print and return them.

    ``quick`` runs tiny budgets (a smoke run of a few seconds); ``out`` also writes the records
    as a JSON list. The backend-dependent suites (:data:`BACKEND_SUITES`) run once per backend
    in ``backends`` (numba is skipped, with a warning, if it is not available); every kernel is
    compiled before anything is timed.
    """
    from acp_env.backend import get_backend, numba_available, use_backend, warmup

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
    suites = {**BUILTIN_SUITES, **discover_suites()}
    for name, suite in suites.items():
        if name in BACKEND_SUITES:
            for backend in usable:
                with use_backend(backend):
                    print(f"  [{backend}]", end="", flush=True)
                    records += _tagged(run_suites({name: suite}, quick), backend)
        elif name == "jit":
            records += run_suites({name: suite}, quick)
        else:
            records += _tagged(run_suites({name: suite}, quick), get_backend())
    records += speedups(records)
    print(format_table(records), flush=True)
    if out is not None:
        path = Path(out)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(records, indent=2) + "\n", encoding="utf-8")
        print(f"records written to {path}", flush=True)
    return records
