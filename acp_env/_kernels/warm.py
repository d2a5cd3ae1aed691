"""Warm-up of the env's kernels: run a tiny workload through every compiled kernel, with the
argument types the env and the particle filter's public methods pass them (numba compiles one
machine-code version per set of argument types, on first call, or loads it from the cache).

:func:`acp_env.backend.warmup` runs this, then every other package's warm-up registered in the
entry-point group ``acp_env.warmups`` (``acp warmup``; ``acp bench`` before it times anything).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

__all__ = ["run_all"]


def _chase(env: object) -> dict[str, np.ndarray]:
    """Actions driving every robot towards the true target (positive readings)."""
    target = env.target_position  # type: ignore[attr-defined]
    out = {}
    for i, agent in enumerate(env.agents):  # type: ignore[attr-defined]
        d = target - env.robot_positions[i]  # type: ignore[attr-defined]
        out[agent] = d / (float(np.hypot(*d)) + 1e-9)
    return out


def _env_steps() -> None:
    """A few steps of the env with and without occlusion, and of a PF that collapses."""
    import acp_env

    for overrides in (
        {},
        {"sensor.occlusion": False, "sensor.max_range": 3.0, "sensor.r50": 2.0},
        {"filter.resample": "ess"},
    ):
        env = acp_env.parallel_env("two_rooms", **overrides)
        env.reset(seed=0)
        for _ in range(5):
            env.step(_chase(env))
        env.state()


def _pf_methods() -> None:
    """The particle filter's separate methods and the sensor's public likelihood."""
    import acp_env
    from acp_env.belief import ParticleFilter

    env = acp_env.parallel_env("two_rooms")
    rng = np.random.default_rng(0)
    pf = ParticleFilter(env.floorplan, 200, 0.15, rng)
    robots = pf.positions[:2].copy()
    pf.predict(rng)
    pf.update(robots, np.array([True, False]), env.sensor, rng)
    pf.resample(rng)
    pf.update(robots + 100.0, np.array([True, False]), env.sensor, rng)  # a collapse
    # the three-kernel step: a generator that is not PCG64 (numpy's normals), and the
    # compiled normals it uses where numpy's log/exp are not the C library's
    other = np.random.Generator(np.random.MT19937(0))
    pf.step(robots, np.array([False, False]), env.sensor, other)
    from acp_env._kernels.env import standard_normal
    from acp_env._kernels.pcg64 import words_of

    standard_normal(words_of(rng), 8)
    env.sensor.log_likelihood_many(robots, np.array([True, False]), pf.positions)
    env.sensor.sample_many(robots, pf.positions[0], rng.random(2))
    pf.accessible_mass()
    pf.spatial_entropy()
    env.floorplan.is_valid(pf.positions)


def _self_test() -> None:
    from acp_env._kernels import self_test

    self_test()


PARTS: dict[str, Callable[[], None]] = {
    "self_test": _self_test,
    "env_step": _env_steps,
    "particle_filter": _pf_methods,
}
# each part's compile time from an empty cache, relative (CPU seconds on the 2-core VM of
# BENCHMARKS.md, 2026-12-23): :func:`acp_env.backend.warmup` starts the costliest tasks first
COSTS: dict[str, float] = {"self_test": 0.0, "env_step": 10.0, "particle_filter": 1.0}


def run_all() -> dict[str, float]:
    """Run every part (under the numba backend); returns seconds per part."""
    seconds = {}
    for name, part in PARTS.items():
        t0 = time.perf_counter()
        part()
        seconds[name] = time.perf_counter() - t0
    return seconds
