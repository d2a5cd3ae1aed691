"""Run one episode of a policy in an env: the loop shared by the CLI and the evaluation runner.

Contract of :func:`run_episode`: the env and the policy are reset with the same seed, so the same
seed gives the same episode bit for bit (in-process and across processes); the policy sees only
the live agents' observations and infos; the loop ends when ``env.agents`` is empty (termination,
truncation or every robot failed). The result's ``metrics`` are the env's
``episode_metrics()``, then ``wall_time_s`` [s] (the stepping loop only, set-up excluded), then
the policy's ``metrics()`` if it has one, then ``team_return`` (the sum over steps of the mean
reward of the robots acting).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TextIO

import numpy as np
from numpy.typing import NDArray

from acp_env.env import ACPParallelEnv
from acp_env.policies import Policy

__all__ = ["EpisodeResult", "StepCallback", "StepProgress", "run_episode"]

StepCallback = Callable[[ACPParallelEnv, dict[str, dict[str, Any]]], None]
"""``on_step(env, infos)``: called after ``reset`` and after every ``step`` with its infos."""


@dataclass
class EpisodeResult:
    """Metrics of one episode (env metrics, then the policy's), and frames if rendered."""

    metrics: dict[str, Any]
    frames: list[NDArray[np.uint8]] = field(default_factory=list)
    rewards: float = 0.0


def run_episode(
    env: ACPParallelEnv,
    policy: Policy,
    seed: int,
    frame_every: int = 0,
    on_step: StepCallback | None = None,
) -> EpisodeResult:
    """Reset ``env`` and ``policy`` with ``seed`` and step until termination or truncation.

    ``frame_every > 0`` keeps ``env.render()`` every that many steps (needs ``rgb_array``).
    ``on_step(env, infos)``, if given, sees the infos of the reset and of every step (e.g. to
    record per-step traces); the time it takes counts in ``wall_time_s``.
    """
    observations, infos = env.reset(seed=seed)
    policy.reset(seed=seed)
    if on_step is not None:
        on_step(env, infos)
    frames: list[NDArray[np.uint8]] = []
    total = 0.0
    start = time.perf_counter()
    while env.agents:
        if frame_every and env.steps % frame_every == 0:
            frames.append(_frame(env))
        # agents that failed got a final observation last step: only live agents act
        live = env.agents
        actions = policy.act(
            {a: observations[a] for a in live}, {a: infos[a] for a in live if a in infos}
        )
        observations, rewards, _, _, infos = env.step(actions)
        if on_step is not None:
            on_step(env, infos)
        total += sum(rewards.values()) / max(len(rewards), 1)
    if frame_every:
        frames.append(_frame(env))
    metrics = env.unwrapped.episode_metrics()
    metrics["wall_time_s"] = time.perf_counter() - start
    policy_metrics = getattr(policy, "metrics", None)
    if callable(policy_metrics):
        metrics.update(policy_metrics())
    metrics["team_return"] = total
    return EpisodeResult(metrics, frames, total)


class StepProgress:
    """An ``on_step`` callback that reports the episode's progress on a stream (stderr).

    A line ``  step k/N, t s simulated, accessible mass m`` at most every ``interval_s``
    wall-clock seconds and at the episode's end; on a terminal the line is redrawn in place.
    """

    def __init__(self, stream: TextIO | None = None, interval_s: float = 1.0) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.interval_s = interval_s
        self.inplace = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last = -float("inf")

    def __call__(self, env: ACPParallelEnv, infos: dict[str, dict[str, Any]]) -> None:
        now = time.perf_counter()
        done = not env.agents
        if not done and now - self._last < self.interval_s:
            return
        self._last = now
        line = (
            f"  step {env.steps}/{env.max_steps}, {env.sim_time:.1f} s simulated, "
            f"accessible mass {env.belief.accessible_mass():.3f}"
        )
        end = ("\n" if done else "") if self.inplace else "\n"
        self.stream.write(("\r" + line if self.inplace else line) + end)
        self.stream.flush()


def _frame(env: ACPParallelEnv) -> NDArray[np.uint8]:
    frame = env.render()
    if frame is None:
        raise ValueError("frames need an env made with render_mode='rgb_array'")
    return frame
