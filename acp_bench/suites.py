"""The env's own ``acp bench`` suites: env steps beside MPE2, the particle filter beside a dense
reference, and the memory of one env.

Registered in the entry-point group ``acp_env.benchmarks`` (names ``env``, ``particle_filter``,
``memory``, ``jit``) like every other suite; records as in :mod:`acp_bench.harness`.

============================  ======  ============================================================
name                          unit    what
============================  ======  ============================================================
env_steps_per_s               1/s     ``ACPParallelEnv.step`` on two_rooms, 4 robots, N = 1000 and
                                      2000 particles (obs, rewards, infos included)
mpe2_simple_spread_steps_     1/s     MPE2 ``simple_spread_v3`` parallel env, N = 4 agents,
per_s                                 continuous actions, measured the same way in the same run
env_steps_per_s_over_mpe2     ratio   ours / MPE2 at N = 1000
env_steps_per_s               1/s     with ``belief_mode`` = decentralised, N = 1000, ``network`` =
  (belief_mode=decentralised)         perfect | lossy (see ``DECENTRALISED``)
decentralised_step_cost_      ratio   shared env's steps/s over the decentralised one's (N = 1000)
over_shared
pf_step_us                    µs      one ``ParticleFilter.step`` (predict, update, resample),
                                      N = 1000 / 2000 / 5000, 4 robots, negative readings;
                                      ``stat`` = median | p95 over single steps
pf_step_dense_reference_us    µs      the same step computed densely (:func:`dense_pf_step`)
pf_step_over_dense            ratio   median PF step / median dense step
env_memory_bytes              B       one env instance, constructed and reset in a fresh process
                                      (``method`` = tracemalloc_peak | tracemalloc_retained)
jit_seconds                   s       numba start-up in a fresh process: ``part`` = import (``import
                                      acp_env``) | warmup (every kernel); ``cache`` = cold (empty
                                      cache: compile) | warm (load from the cache); ``workers``
                                      (warmup): processes that compiled at once (0: none, loaded)
============================  ======  ============================================================

The ``env`` and ``particle_filter`` suites run once per compute backend (numpy, numba): see
:func:`acp_bench.harness.run_bench`.

How it is measured: ``time.perf_counter`` around the measured calls only, a warm-up first, then
several repeats, medians reported. Env actions are pre-drawn uniform random actions (a table
cycled through), so action sampling is not counted; resets at the end of an episode happen off
the clock. Our env and MPE2 are measured in alternating blocks, and so are the PF and its dense
reference, so that load on a shared machine hits both alike.
"""

from __future__ import annotations

import cProfile
import gc
import io
import json
import math
import os
import pstats
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

import acp_env
from acp_bench.harness import Record, record
from acp_env.backend import numba_available, use_backend, warmup
from acp_env.belief import ParticleFilter, systematic_resample
from acp_env.maps import FloorPlan
from acp_env.sensors import RFIDSensor

__all__ = [
    "bench_env",
    "bench_jit",
    "bench_memory",
    "bench_pf",
    "dense_pf_step",
    "dense_predict",
    "dense_update",
    "jit_times",
    "profile_env",
]

FloatArray = NDArray[np.float64]

SCENARIO = "two_rooms"
N_ROBOTS = 4
ENV_PARTICLES = (1000, 2000)
PF_PARTICLES = (1000, 2000, 5000)
MPE2_MAX_CYCLES = 25  # simple_spread's default episode length [steps]
MEMORY_SCENARIOS = ("two_rooms", "hospital")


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


def _make_env(n_particles: int, **extra: Any) -> acp_env.ACPParallelEnv:
    overrides: dict[str, Any] = {"filter.n_particles": n_particles, "robots.count": N_ROBOTS}
    return acp_env.parallel_env(SCENARIO, **overrides, **extra)


# decentralised beliefs (issue 15): a perfect network (range inf, period = dt, no loss or
# latency), and a lossy one (5 m range through walls, 30 % loss, 0.4 s latency: replays)
DECENTRALISED: dict[str, dict[str, Any]] = {
    "perfect": {"belief.mode": "decentralised"},
    "lossy": {
        "belief.mode": "decentralised",
        "comms.range": 5.0,
        "comms.line_of_sight": True,
        "comms.drop": 0.3,
        "comms.latency": 0.4,
    },
}


def bench_env(quick: bool) -> list[Record]:
    """``env_steps_per_s`` (N = 1000, 2000), MPE2 simple_spread and their ratio."""
    warmup, repeats, n_steps = (10, 3, 30) if quick else (100, 11, 500)
    rng = np.random.default_rng(0)
    envs, actions = _acp_envs(rng)
    out: list[Record] = []
    mpe = _mpe2_env(rng, out)
    if mpe is not None:
        envs["mpe2"], actions["mpe2"] = mpe
    rates = _interleaved_rates(envs, actions, warmup, repeats, n_steps)
    out.extend(
        record(
            "env_steps_per_s",
            statistics.median(rates[f"acp_{n}"]),
            "1/s",
            scenario=SCENARIO,
            n_particles=n,
            n_robots=N_ROBOTS,
        )
        for n in ENV_PARTICLES
    )
    out.extend(_decentralised_records(rates))
    if "mpe2" in rates:
        out.extend(_mpe2_records(rates))
    for env in envs.values():
        env.close()
    return out


Actions = list[dict[str, NDArray[np.float32]]]


def _acp_envs(rng: np.random.Generator) -> tuple[dict[str, Any], dict[str, Actions]]:
    """The measured acp envs (shared belief at each N, decentralised at N = 1000) and a
    block of random actions for each."""
    envs: dict[str, Any] = {}
    actions: dict[str, Actions] = {}
    for n in ENV_PARTICLES:
        env = _make_env(n)
        envs[f"acp_{n}"] = env
        actions[f"acp_{n}"] = _random_actions(env, 512, -1.0, 1.0, rng)
    for network, overrides in DECENTRALISED.items():
        envs[f"dec_{network}"] = _make_env(1000, **overrides)
        actions[f"dec_{network}"] = actions["acp_1000"]
    return envs, actions


def _mpe2_env(rng: np.random.Generator, out: list[Record]) -> tuple[Any, Actions] | None:
    """MPE2's simple_spread and its actions, or None (a ``suite_error`` record in ``out``)."""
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
        return None
    mpe = simple_spread_v3.parallel_env(
        N=N_ROBOTS, continuous_actions=True, max_cycles=MPE2_MAX_CYCLES
    )
    return mpe, _random_actions(mpe, 512, 0.0, 1.0, rng)  # its Box is [0, 1]^5


def _interleaved_rates(
    envs: dict[str, Any], actions: dict[str, Actions], warmup: int, repeats: int, n_steps: int
) -> dict[str, list[float]]:
    """Steps/s of each env over ``repeats`` blocks of ``n_steps``, the envs' blocks alternated
    so that machine load hits every env alike."""
    rates: dict[str, list[float]] = {key: [] for key in envs}
    for key, env in envs.items():
        env.reset(seed=0)
        _block_rate(env, actions[key], warmup, 0)
    for r in range(repeats):
        for key, env in envs.items():
            gc.collect()
            rates[key].append(_block_rate(env, actions[key], n_steps, warmup + r * n_steps))
    return rates


def _mpe2_records(rates: dict[str, list[float]]) -> list[Record]:
    """MPE2's rate and ours (N = 1000) over it."""
    mpe_rate = statistics.median(rates["mpe2"])
    ours = statistics.median(rates["acp_1000"])
    return [
        record(
            "mpe2_simple_spread_steps_per_s",
            mpe_rate,
            "1/s",
            scenario="simple_spread_v3",
            n_agents=N_ROBOTS,
            continuous_actions=True,
            max_cycles=MPE2_MAX_CYCLES,
        ),
        record(
            "env_steps_per_s_over_mpe2",
            ours / mpe_rate,
            "ratio",
            scenario=SCENARIO,
            n_particles=1000,
            n_robots=N_ROBOTS,
        ),
    ]


def _decentralised_records(rates: Mapping[str, list[float]]) -> list[Record]:
    """``env_steps_per_s`` with ``belief_mode=decentralised`` per network, and the step cost
    over the shared env's measured in the same run (issue 15's budget: at most 4.5)."""
    out = []
    shared = statistics.median(rates["acp_1000"])
    for network in DECENTRALISED:
        rate = statistics.median(rates[f"dec_{network}"])
        params = {
            "scenario": SCENARIO,
            "n_particles": 1000,
            "n_robots": N_ROBOTS,
            "belief_mode": "decentralised",
            "network": network,
        }
        out.append(record("env_steps_per_s", rate, "1/s", **params))
        out.append(record("decentralised_step_cost_over_shared", shared / rate, "ratio", **params))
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
    out: FloatArray = shifted - math.log(np.exp(shifted).sum())
    return out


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
    robots = _sweeps(floorplan, warmup + n_steps, N_ROBOTS)
    out: list[Record] = []
    for n in PF_PARTICLES:
        pf = ParticleFilter.from_config(
            config=cfg.filter.model_copy(update={"n_particles": n}),
            floorplan=floorplan,
            rng=np.random.default_rng(n),
        )
        times = _pf_step_times(pf, robots, sensor, warmup, repeats, n_steps)
        medians = {}
        for key, name in (("pf", "pf_step_us"), ("dense", "pf_step_dense_reference_us")):
            us = np.array(times[key]) * 1e6
            medians[key] = float(np.median(us))
            for stat, value in (("median", medians[key]), ("p95", float(np.percentile(us, 95)))):
                out.append(record(name, value, "us", n_particles=n, n_robots=N_ROBOTS, stat=stat))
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


def _pf_step_times(
    pf: ParticleFilter,
    robots: FloatArray,
    sensor: RFIDSensor,
    warmup: int,
    repeats: int,
    n_steps: int,
) -> dict[str, list[float]]:
    """Seconds per step of ``pf`` and of the dense reference over the same robot positions,
    readings (negative: what happens during search) and noise, ``repeats`` times after one
    warm-up repeat; both start each repeat from ``pf``'s initial particles."""
    floorplan = pf.floorplan
    readings = np.zeros(N_ROBOTS, dtype=bool)
    initial = pf.positions.copy()
    uniform = np.full(pf.n_particles, -math.log(pf.n_particles))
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
                    positions, log_w, robots[k], readings, floorplan, sensor, pf.sigma, rng
                )
                if r:
                    times["dense"].append(time.perf_counter() - t0)
    return times


# ---------------------------------------------------------------------- memory


def _memory_child(scenarios: Sequence[str]) -> None:
    """Print, as JSON, tracemalloc figures of constructing and resetting one env per scenario.

    Run in a fresh interpreter so that no floor plan is cached yet (envs share floor plans);
    numba and the kernels are loaded first (once per process, ~30 MB of Python objects).
    """
    import tracemalloc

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
    code = f"from acp_bench.suites import _memory_child; _memory_child({list(MEMORY_SCENARIOS)!r})"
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
result = backend.warmup()
print(json.dumps({"import_s": imported, "warmup_s": result["seconds"],
                  "workers": result["workers"]}))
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
    ``{"import_s", "warmup_s", "workers"}`` (the warm-up's compiling processes, see
    :func:`acp_env.backend.warmup`). ``cold`` uses an empty cache dir (everything compiles), then
    the same dir again (everything loads); without ``cold`` only a start from this process's
    cache (call :func:`acp_env.backend.warmup` first to fill it)."""
    if not cold:
        return {"warm": _run_jit_child(None)}
    with tempfile.TemporaryDirectory(prefix="acp-jit-") as cache:
        first = _run_jit_child(cache)
        return {"cold": first, "warm": _run_jit_child(cache)}


def bench_jit(quick: bool) -> list[Record]:
    """``jit_seconds``: cold (full run only) and warm start-up of the numba backend."""
    if not numba_available():
        return []
    out = []
    for cache, times in jit_times(cold=not quick).items():
        out.append(record("jit_seconds", times["import_s"], "s", part="import", cache=cache))
        warm_up = times["warmup_s"]
        workers = int(times["workers"])
        out.append(record("jit_seconds", warm_up, "s", part="warmup", cache=cache, workers=workers))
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
