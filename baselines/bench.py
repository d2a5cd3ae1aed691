"""Benchmark suite of the planners, run by ``acp bench`` (entry point ``acp_env.benchmarks``).

Records (``{"name", "value", "unit", "params"}``):

* ``allocate_us`` — one robot's DWAA allocation, N = 1000/2000/5000, m = 2..8, both variants
  (two_rooms-like particles: uniform in the 40 × 8 m room, unequal weights after a reading).
* ``replan_ms`` — one robot's replanning (allocation + entropy RRT*) in PF-DWAA on two_rooms,
  K = 5..30, N = 1000/2000, 4 robots; ``stat`` median and p95.
* ``episode_realtime_factor`` — simulated seconds per wall-clock second of a whole PF-DWAA
  episode on two_rooms with 4 robots (env + policy).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import acp_env
from baselines.allocation import allocate
from baselines.policies import make_pf_dwaa

__all__ = ["run"]

Record = dict[str, Any]


def _median_us(fn: Callable[[], object], repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e6)


def bench_allocate(quick: bool) -> list[Record]:
    rng = np.random.default_rng(0)
    out = []
    for n in (1000, 2000, 5000):
        pos = np.column_stack([rng.uniform(-20, 20, n), rng.uniform(-4, 4, n)])
        w = rng.exponential(size=n)
        w /= w.sum()
        for m in range(2, 9):
            for variant in ("paper", "consistent"):
                i = m // 2  # a middle robot runs both divisions on large sets
                us = _median_us(
                    functools.partial(allocate, pos, w, m, i, (-25.0, 0.0), (25.0, 0.0), variant),
                    3 if quick else 15,
                )
                out.append(
                    {
                        "name": "allocate_us",
                        "value": us,
                        "unit": "us",
                        "params": {"n_particles": n, "n_robots": m, "variant": variant},
                    }
                )
    return out


def bench_replan(quick: bool) -> list[Record]:
    out = []
    horizons = (5, 20) if quick else (5, 10, 15, 20, 25, 30)
    for n in (1000, 2000):
        for k in horizons:
            env = acp_env.parallel_env("two_rooms", overrides={"filter.n_particles": n})
            env.reset(seed=0)
            policy = make_pf_dwaa(env, horizon=k, seed=0)
            positions = env.unwrapped.robot_positions
            times = []
            for _ in range(2 if quick else 10):
                for i in range(env.unwrapped.n_robots):
                    t0 = time.perf_counter()
                    policy._plan_robot(i, positions)
                    times.append(1e3 * (time.perf_counter() - t0))
            for stat, value in (("median", np.median(times)), ("p95", np.percentile(times, 95))):
                out.append(
                    {
                        "name": "replan_ms",
                        "value": float(value),
                        "unit": "ms",
                        "params": {"horizon": k, "n_particles": n, "n_robots": 4, "stat": stat},
                    }
                )
    return out


def bench_realtime(quick: bool) -> list[Record]:
    from acp_env.rollout import run_episode

    max_time = 20.0 if quick else 120.0
    env = acp_env.parallel_env("two_rooms", overrides={"episode.max_time": max_time})
    policy = make_pf_dwaa(env, horizon=20)
    t0 = time.perf_counter()
    result = run_episode(env, policy, seed=0)
    wall = time.perf_counter() - t0
    return [
        {
            "name": "episode_realtime_factor",
            "value": result.metrics["sim_time_s"] / wall,
            "unit": "x",
            "params": {
                "scenario": "two_rooms",
                "method": "pf_dwaa",
                "n_robots": 4,
                "sim_time_s": result.metrics["sim_time_s"],
            },
        }
    ]


def run(quick: bool = False) -> list[Record]:
    """Every planner record."""
    return bench_allocate(quick) + bench_replan(quick) + bench_realtime(quick)
