"""Evaluation during training: the learned team and a scripted reference on held-out seeds.

:class:`Evaluator` is called by ``acp train`` every ``eval.every`` agent-steps (and at the end):
it runs ``eval.episodes`` episodes of the model in training as the ``sb3`` method would
(:class:`train.policy.SB3Policy`, or :class:`train.macro.MacroPolicy` for a macro-action run,
with the run's teammates and observation extras), on seeds ``eval.first_seed, +1, ...`` that no
training copy starts from, in each of ``eval.modes``: the policy's mean action (method ``sb3``
in ``eval.csv``) and actions sampled from its distribution, seeded by the episode (method
``sb3_sampled``). Once per run it runs the ``eval.reference`` policy (``pf_dwaa`` by default)
on the same seeds. Means go to TensorBoard (``eval/*``, ``eval_sampled/*``,
``eval_reference/*``), every episode to ``OUT/eval.csv``. The reference is deterministic, so a
resumed run reuses its rows from ``eval.csv``.

**Best model.** When the ``eval.best_mode`` result is better by ``eval.best_metric``
(:func:`score`; default ``clearing``: the mean time to clear, an episode not cleared counting
more than ``max_time`` by its mass left) than every earlier evaluation of the run (``eval.csv``
included, so across resumes), ``on_best(num_timesteps)`` is called (``acp train`` saves the
model to ``OUT/best/``).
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
from train.macro_sb3 import make_macro_sb3_policy
from train.policy import SB3Policy

__all__ = ["EVAL_COLUMNS", "EVAL_FILE", "METHODS", "Evaluator", "evaluate", "score", "summarize"]

EVAL_FILE = "eval.csv"
METHODS = {"mean": "sb3", "sampled": "sb3_sampled"}  # eval.modes -> method in eval.csv
LOG_PREFIX = {"mean": "eval", "sampled": "eval_sampled"}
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


def score(rows: list[dict[str, Any]], metric: str, max_time: float, threshold: float) -> float:
    """How good the episodes ``rows`` are by ``metric``; higher is better (see ``EvalConfig``).

    ``clearing``: minus the mean of ``completion_time_s``, an episode not cleared counting
    ``max_time · (1 + final_accessible_mass / threshold)`` (so any clearing beats none, and
    less mass left beats more); ``completion_time``: the same with ``max_time`` alone;
    ``accessible_mass``: minus the mean mass left; ``team_return``: the mean team return.
    """
    if metric == "team_return":
        return float(np.mean([float(r["team_return"]) for r in rows]))
    masses = np.array([float(r["final_accessible_mass"]) for r in rows])
    if metric == "accessible_mass":
        return -float(masses.mean())
    times = np.array([r["completion_time_s"] for r in rows], dtype=float)  # None -> nan
    failed = ~np.isfinite(times)
    penalty = max_time * (1.0 + masses / threshold) if metric == "clearing" else max_time
    return -float(np.mean(np.where(failed, penalty, times)))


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
        self.last: dict[str, float] = {}  # the means of the last evaluation (first mode)
        self.results: dict[str, dict[str, float]] = {}  # the last means of every mode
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

    def _score(self, rows: list[dict[str, Any]]) -> float:
        episode = self.config.env.scenario_config.episode
        return score(rows, self.config.eval.best_metric, episode.max_time, episode.clear_threshold)

    def _best_so_far(self, saved: list[dict[str, str]]) -> float:
        """The best score of the ``best_mode`` evaluations in ``saved`` (-inf: none yet)."""
        method = METHODS[self.config.eval.best_mode]
        by_step: dict[str, list[dict[str, Any]]] = {}
        for r in saved:
            if r["method"] == method:
                by_step.setdefault(r["num_timesteps"], []).append(
                    {k: _number(v) for k, v in r.items() if k in EVAL_COLUMNS[3:6]}
                )
        return max((self._score(v) for v in by_step.values()), default=-math.inf)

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

    def _learned(self, deterministic: bool) -> Callable[[Any], Policy]:
        """A factory of the model's policy in a fresh env, acting as in training."""
        cfg, env = self.config, self.config.env
        normalizer = self.model.get_vec_normalize_env() if cfg.normalize.obs else None
        macro = cfg.macro_options()

        def learned(e: Any) -> Policy:
            if macro is not None:
                return make_macro_sb3_policy(
                    e,
                    self.model,
                    macro,
                    deterministic=deterministic,
                    normalizer=normalizer,
                    torch_threads=None,
                    controlled=env.controlled,
                    teammates=env.teammates,
                    teammate_options=env.teammate_options,
                )
            return SB3Policy(
                e,
                self.model,
                controlled=env.controlled,
                teammates=env.teammates,
                teammate_options=env.teammate_options,
                normalizer=normalizer,
                allocation_channel=env.allocation_channel,
                allocation_variant=env.allocation_variant,
                deterministic=deterministic,
                torch_threads=None,
            )

        return learned

    def __call__(self, num_timesteps: int) -> None:
        cfg = self.config
        rows: list[dict[str, Any]] = []
        by_mode: dict[str, list[dict[str, Any]]] = {}
        for mode in cfg.eval.modes:
            by_mode[mode] = evaluate(self._learned(mode == "mean"), cfg, METHODS[mode])
            rows += by_mode[mode]
        if cfg.eval.reference is not None and self.reference is None:
            name, options = cfg.eval.reference, cfg.eval.reference_options
            self.reference = evaluate(lambda e: make_policy(name, e, **options), cfg, name)
            rows += self.reference
        self._write(num_timesteps, rows)
        self.steps.add(num_timesteps)
        logger = self.model.logger
        self.results = {mode: summarize(r) for mode, r in by_mode.items()}
        self.last = self.results[cfg.eval.modes[0]]
        if cfg.eval.best_mode in by_mode:
            value = self._score(by_mode[cfg.eval.best_mode])
            if value > self.best:
                self.best = value
                if self.on_best is not None:
                    self.on_best(num_timesteps)
        for name, means in self.results.items():
            for key, value in means.items():
                logger.record(f"{LOG_PREFIX[name]}/{key}", value)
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
