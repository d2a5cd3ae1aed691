"""Warm-up of the planners' kernels (entry point ``acp_env.warmups``): a tiny workload through
each, called the way :mod:`baselines.allocation` and :mod:`baselines.rrt_star` call them, so
numba compiles (or loads from its cache) exactly the versions later runs use.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np

__all__ = ["run"]


def _allocation() -> None:
    """Both DWAA variants through the public functions (every kernel of the module)."""
    from baselines.allocation import allocate, allocate_all

    rng = np.random.default_rng(0)
    points = rng.uniform(0.0, 10.0, (300, 2))
    weights = rng.random(300)
    for variant in ("paper", "consistent"):
        allocate(points, weights, 3, 1, (0.0, 0.0), (10.0, 0.0), variant)
        allocate_all(points, weights, 3, (0.0, 0.0), (10.0, 0.0), variant)


def _rrt() -> None:
    """One plan per planner profile on two_rooms (occlusion on), from a robot's start. The env
    is built on the numpy backend: a worker of a parallel warm-up compiles the planner's kernels
    only (the env's warm-up compiles the env's; a numba env passes the planner the same array
    types, ``tests/baselines/test_rrt_kernels.py``)."""
    import acp_env
    from acp_env.backend import use_backend
    from baselines.policies import PLANNER_PROFILES
    from baselines.rrt_star import plan

    with use_backend("numpy"):
        env = acp_env.parallel_env("two_rooms", overrides={"filter.n_particles": 300})
        env.reset(seed=0)
    base = env.unwrapped
    for profile in PLANNER_PROFILES.values():
        config = dataclasses.replace(profile.tree, horizon=5, n_iterations=80)
        plan(
            base.robot_positions[0],
            base.belief.positions,
            base.belief.weights,
            base.floorplan,
            base.sensor,
            base.config.filter.sigma,
            base.config.robots.radius,
            config,
            np.random.default_rng(0),
        )


PARTS: dict[str, Callable[[], None]] = {"allocation": _allocation, "rrt_planner": _rrt}
# each part's compile time from an empty cache, relative (CPU seconds on the 2-core VM of
# BENCHMARKS.md, 2026-12-23): acp_env.backend.warmup compiles the parts in parallel processes,
# the costliest first
COSTS: dict[str, float] = {"allocation": 6.0, "rrt_planner": 20.0}


def run() -> dict[str, float]:
    """Run every part (the caller selects the numba backend); returns seconds per part."""
    seconds = {}
    for name, part in PARTS.items():
        t0 = time.perf_counter()
        part()
        seconds[name] = time.perf_counter() - t0
    return seconds
