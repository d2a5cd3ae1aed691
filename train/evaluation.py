"""Evaluation during training: the learned team and a scripted reference on held-out seeds.

:class:`Evaluator` is called by ``acp train`` every ``eval.every`` agent-steps (and at the end):
it runs ``eval.episodes`` episodes of the model in training as the ``sb3`` method would
(:class:`train.policy.SB3Policy`, with the run's teammates and observation extras), on seeds
``eval.first_seed, +1, ...`` that no training copy starts from; once per run it runs the
``eval.reference`` policy (``pf_dwaa`` by default) on the same seeds. Means go to TensorBoard
(``eval/*``, ``eval_reference/*``), every episode to ``OUT/eval.csv``. The reference is
deterministic, so a resumed run reuses its rows from ``eval.csv``. When the learned team's mean
team return beats every earlier evaluation of the run (``eval.csv`` included, so across resumes),
``on_best(num_timesteps)`` is called (``acp train`` saves the model to ``OUT/best/``).
"""

from __future__ import annotations

import csv
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm

import acp_env
from acp_env.policies import Policy, make_policy
from acp_env.rollout import run_episode
from train.config import TrainConfig
from train.policy import SB3Policy

__all__ = ["EVAL_COLUMNS", "EVAL_FILE", "Evaluator", "evaluate", "summarize"]

EVAL_FILE = "eval.csv"
EVAL_COLUMNS = [
    "num_timesteps",
    "method",
    "seed",
    "team_return",
    "completion_time_s",
    "final_accessible_mass",
    "collisions",
    "steps",
    "wall_time_s",
]


def evaluate(
    policy_factory: Callable[[Any], Policy], config: TrainConfig, method: str
) -> list[dict[str, Any]]:
    """Run ``config.eval.episodes`` episodes on the held-out seeds; one metrics row each.

    ``policy_factory(env)`` builds the policy for a fresh env of the training scenario.
    """
    env = acp_env.parallel_env(config.env.scenario_config)
    policy = policy_factory(env)
    rows = []
    for k in range(config.eval.episodes):
        seed = config.eval.first_seed + k
        m = run_episode(env, policy, seed=seed).metrics
        rows.append(
            {
                "method": method,
                "seed": seed,
                "team_return": m["team_return"],
                "completion_time_s": m["completion_time_s"],
                "final_accessible_mass": m["final_accessible_mass"],
                "collisions": m["collisions_robot_robot"] + m["collisions_robot_wall"],
                "steps": m["steps"],
                "wall_time_s": m["wall_time_s"],
            }
        )
    env.close()
    return rows


def _number(text: str) -> float:
    """A CSV cell back to a number; empty (a time that did not happen) is NaN."""
    return float(text) if text not in ("", "None") else float("nan")


def _well_formed(row: dict[str, Any]) -> bool:
    """A row of ``eval.csv`` whose step, seed and return parse (a torn line does not)."""
    try:
        int(row["num_timesteps"])
        int(row["seed"])
        _number(row["team_return"])
    except (KeyError, TypeError, ValueError):
        return False
    return all(isinstance(row.get(c), str) for c in EVAL_COLUMNS)


def summarize(rows: list[dict[str, Any]]) -> dict[str, float]:
    """Means over episodes; ``completion_time_s`` over the completed ones only (if any)."""
    times = np.array([r["completion_time_s"] for r in rows], dtype=float)
    done = np.isfinite(times)
    out = {
        "team_return": float(np.mean([r["team_return"] for r in rows])),
        "completed_frac": float(done.mean()),
        "final_accessible_mass": float(np.mean([r["final_accessible_mass"] for r in rows])),
        "collisions": float(np.mean([r["collisions"] for r in rows])),
    }
    if done.any():
        out["completion_time_s"] = float(times[done].mean())
    return out


class Evaluator:
    """Evaluates the model in training (and, once, the scripted reference) and logs both."""

    def __init__(
        self,
        config: TrainConfig,
        model: BaseAlgorithm,
        out_dir: Path,
        on_best: Callable[[int], None] | None = None,
    ) -> None:
        self.config = config
        self.model = model
        self.path = out_dir / EVAL_FILE
        saved = self._saved_rows()
        self.reference = self._saved_reference(saved)
        self.last: dict[str, float] = {}
        self.on_best = on_best
        self.best = self._best_so_far(saved)
        self.steps = {int(r["num_timesteps"]) for r in saved if r["method"] == "sb3"}

    def evaluated_between(self, first: int, last: int) -> bool:
        """Whether the learned team was evaluated at some step in ``[first, last]`` (this
        session or an earlier one of the run)."""
        return any(first <= step <= last for step in self.steps)

    def _saved_rows(self) -> list[dict[str, str]]:
        """The rows of ``eval.csv`` from earlier sessions of this run (none for a new run)."""
        if not self.path.is_file():
            return []
        try:
            with self.path.open(newline="", encoding="utf-8") as f:
                rows = list(csv.DictReader(f))
        except (UnicodeDecodeError, csv.Error) as exc:
            print(f"acp train: {self.path} is unreadable ({exc}); it is ignored", file=sys.stderr)
            return []
        good = [r for r in rows if _well_formed(r)]
        if len(good) < len(rows):
            print(
                f"acp train: {len(rows) - len(good)} damaged row(s) of {self.path} ignored "
                "(a torn last line after a kill, or an edit)",
                file=sys.stderr,
            )
        return good

    @staticmethod
    def _best_so_far(saved: list[dict[str, str]]) -> float:
        """The best mean team return of the learned team in ``saved`` (-inf: none yet)."""
        returns: dict[str, list[float]] = {}
        for r in saved:
            if r["method"] == "sb3":
                returns.setdefault(r["num_timesteps"], []).append(_number(r["team_return"]))
        return max((float(np.mean(v)) for v in returns.values()), default=-math.inf)

    def _saved_reference(self, saved: list[dict[str, str]]) -> list[dict[str, Any]] | None:
        """The reference's rows of an earlier session of this run (it is deterministic)."""
        name, seeds = self.config.eval.reference, self._seeds()
        if name is None:
            return None
        by_seed = {int(r["seed"]): r for r in saved if r["method"] == name}
        if any(s not in by_seed for s in seeds):
            return None
        return [
            {
                k: (v if k == "method" else _number(v))
                for k, v in by_seed[s].items()
                if k != "num_timesteps"
            }
            for s in seeds
        ]

    def _seeds(self) -> list[int]:
        return [self.config.eval.first_seed + k for k in range(self.config.eval.episodes)]

    def __call__(self, num_timesteps: int) -> None:
        cfg, env = self.config, self.config.env
        normalizer = self.model.get_vec_normalize_env() if cfg.normalize.obs else None

        def learned(e: Any) -> SB3Policy:
            return SB3Policy(
                e,
                self.model,
                controlled=env.controlled,
                teammates=env.teammates,
                teammate_options=env.teammate_options,
                normalizer=normalizer,
                allocation_channel=env.allocation_channel,
                allocation_variant=env.allocation_variant,
                deterministic=cfg.eval.deterministic,
                torch_threads=None,
            )

        rows = evaluate(learned, cfg, "sb3")
        if cfg.eval.reference is not None and self.reference is None:
            name, options = cfg.eval.reference, cfg.eval.reference_options
            self.reference = evaluate(lambda e: make_policy(name, e, **options), cfg, name)
            rows += self.reference
        self._write(num_timesteps, rows)
        self.steps.add(num_timesteps)
        logger = self.model.logger
        self.last = summarize([r for r in rows if r["method"] == "sb3"])
        if self.last["team_return"] > self.best:
            self.best = self.last["team_return"]
            if self.on_best is not None:
                self.on_best(num_timesteps)
        for key, value in self.last.items():
            logger.record(f"eval/{key}", value)
        if self.reference is not None:
            for key, value in summarize(self.reference).items():
                logger.record(f"eval_reference/{key}", value)
        logger.dump(num_timesteps)

    def _write(self, num_timesteps: int, rows: list[dict[str, Any]]) -> None:
        new = not self.path.is_file()
        with self.path.open("a", newline="", encoding="utf-8") as f:
            writer = csv.DictWriter(f, EVAL_COLUMNS)
            if new:
                writer.writeheader()
            for row in rows:
                writer.writerow({"num_timesteps": num_timesteps, **row})
