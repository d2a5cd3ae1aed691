"""SB3 callbacks of ``acp train``: progress bar, episode metrics, checkpoints and evaluations.

Checkpoints and evaluations run at the start of a rollout (``_on_rollout_start``), when the model
has been updated on exactly ``num_timesteps`` agent-steps and nothing is half-collected, so a
checkpoint resumes without losing or repeating a step.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from tqdm import tqdm

from train.wrappers import EPISODE_METRICS_KEY

__all__ = ["EpisodeMetricsCallback", "PeriodicCallback", "ProgressBarCallback", "TimingCallback"]


class ProgressBarCallback(BaseCallback):
    """A tqdm bar over agent-steps (its rate is agent-steps/s); SB3's own needs ``rich``."""

    def __init__(self, total_steps: int) -> None:
        super().__init__()
        self.total_steps = total_steps
        self.bar: tqdm[Any] | None = None

    def _on_training_start(self) -> None:
        interactive = sys.stderr.isatty()  # a log file gets a line every 30 s, not every 0.1 s
        self.bar = tqdm(
            total=self.total_steps,
            initial=self.num_timesteps,
            unit=" agent-step",
            unit_scale=True,
            dynamic_ncols=True,
            smoothing=0.05,
            mininterval=0.5 if interactive else 30.0,
        )

    def _on_step(self) -> bool:
        if self.bar is not None:
            self.bar.update(self.training_env.num_envs)
        return True

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


class EpisodeMetricsCallback(BaseCallback):
    """Logs the env's end-of-episode metrics (``info["episode_metrics"]``) once per rollout.

    ``episode/completed_frac`` (episodes that terminated: cleared or found),
    ``episode/completion_time_s`` (mean over completed ones), ``episode/final_accessible_mass``,
    ``episode/collisions`` (robot-robot + robot-wall events). One record per env copy: the
    slots of a copy share the episode.
    """

    def __init__(self, n_agents: int) -> None:
        super().__init__()
        self.n_agents = n_agents
        self.episodes: list[dict[str, Any]] = []

    def _on_step(self) -> bool:
        for slot, info in enumerate(self.locals.get("infos", [])):
            if slot % self.n_agents == 0 and EPISODE_METRICS_KEY in info:
                self.episodes.append(info[EPISODE_METRICS_KEY])
        return True

    def _on_rollout_end(self) -> None:
        if not self.episodes:
            return
        times = np.array([e["completion_time_s"] for e in self.episodes], dtype=float)
        done = np.isfinite(times)
        self.logger.record("episode/completed_frac", float(done.mean()))
        if done.any():
            self.logger.record("episode/completion_time_s", float(times[done].mean()))
        self.logger.record(
            "episode/final_accessible_mass",
            float(np.mean([e["final_accessible_mass"] for e in self.episodes])),
        )
        self.logger.record(
            "episode/collisions",
            float(
                np.mean(
                    [
                        e["collisions_robot_robot"] + e["collisions_robot_wall"]
                        for e in self.episodes
                    ]
                )
            ),
        )
        self.episodes = []


class PeriodicCallback(BaseCallback):
    """Calls ``task(num_timesteps)`` at the first rollout start at or after each multiple of
    ``every`` agent-steps (counted from 0, so a resumed run keeps the schedule)."""

    def __init__(self, every: int, task: Callable[[int], None]) -> None:
        super().__init__()
        self.every = every
        self.task = task
        self.next_step = math.inf

    def _on_training_start(self) -> None:
        self.next_step = (self.num_timesteps // self.every + 1) * self.every

    def _on_rollout_start(self) -> None:
        if self.num_timesteps >= self.next_step:
            self.task(self.num_timesteps)
            self.next_step = (self.num_timesteps // self.every + 1) * self.every

    def _on_step(self) -> bool:
        return True


class TimingCallback(BaseCallback):
    """Wall time of each iteration: collecting the rollout (env steps + forward passes) and
    what follows it until the next rollout (the update).

    ``iterations`` holds ``(rollout_s, update_s, agent_steps)`` per completed iteration.
    """

    def __init__(self) -> None:
        super().__init__()
        self.iterations: list[tuple[float, float, int]] = []
        self._start: float | None = None
        self._end: float | None = None
        self._steps = 0

    @property
    def rollout_s(self) -> float:
        return sum(r for r, _, _ in self.iterations)

    @property
    def update_s(self) -> float:
        return sum(u for _, u, _ in self.iterations)

    def _close_iteration(self, now: float) -> None:
        if self._start is not None and self._end is not None:
            self.iterations.append((self._end - self._start, now - self._end, self._steps))
        self._start = self._end = None

    def _on_rollout_start(self) -> None:
        now = time.perf_counter()
        self._close_iteration(now)
        self._start = now
        self._steps = self.num_timesteps

    def _on_rollout_end(self) -> None:
        self._end = time.perf_counter()
        self._steps = self.num_timesteps - self._steps

    def _on_training_end(self) -> None:
        self._close_iteration(time.perf_counter())

    def _on_step(self) -> bool:
        return True
