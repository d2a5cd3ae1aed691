"""Robots that stop working mid-search: scheduled failures and a random failure rate.

A failed robot stops acting (its drive brakes: the body stays where it is, an obstacle to the
others), sensing and sending; its agent is terminated (PettingZoo: removed from ``env.agents``
after a final observation). ``robots.failures: [{robot: 2, at_s: 60}]`` fails robot 2 at the
first step that starts at or after 60 s; ``robots.failure_rate`` [1/s] fails each working robot
at random with probability ``1 - exp(-rate · dt)`` per step (one ``rng.random(m)`` draw per
step, made only when the rate is positive, so scenarios without it keep their random stream).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from acp_env.config import RobotsConfig

__all__ = ["FailureSchedule"]


class FailureSchedule:
    """Decides, at the start of every step, which working robots fail now."""

    def __init__(self, robots: RobotsConfig, dt: float) -> None:
        self.at_s = np.full(robots.count, math.inf)  # [s] scheduled failure time per robot
        for failure in robots.failures:
            self.at_s[failure.robot] = failure.at_s
        self.p_step = -math.expm1(-robots.failure_rate * dt)  # per-step failure probability
        self.active = bool(np.isfinite(self.at_s).any() or self.p_step > 0)
        """Whether any robot can fail in this scenario."""

    def due(
        self, sim_time: float, alive: NDArray[np.bool_], rng: np.random.Generator
    ) -> NDArray[np.bool_]:
        """(m,) bool: the robots of ``alive`` that fail at the step starting at ``sim_time`` [s]."""
        fail = alive & (self.at_s <= sim_time + 1e-9)
        if self.p_step > 0:
            fail |= alive & (rng.random(len(alive)) < self.p_step)
        return fail
