"""Where a macro model leaves the top-ranked candidate: the features of its choice vs candidate 0.

    PYTHONPATH=. python docs/analysis/scorer_choices.py models/macro_scorer_two_rooms \\
        3000000 3000001 3000002

Runs the model's mean action on the given seeds of two_rooms and prints, over the robot
decisions that did not take candidate 0, the mean of each goal feature (train.macro) of the
chosen candidate and of candidate 0, and of candidate 0 where it was taken (README, "A
candidate scorer from a uniform start"). The model must have been trained with
``env.macro.extra_features: true``.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np

import acp_env
from acp_env.policies import make_policy
from acp_env.rollout import run_episode

NAMES = (
    "mass/max", "own/max", "route", "mate_route", "mate_goal", "mate_in", "dx", "dy",
    "cur_goal", "mass_frac",  # the 10 goal features
    "score/top", "own_share", "own/all", "nbhd_own", "d_mate_goal", "d_mate",  # goals_extra
)  # fmt: skip


def record(model: str, seeds: list[int]) -> list[tuple[np.ndarray, int]]:
    """(candidate rows (K, F + E), chosen index) of every robot decision of the episodes."""
    rows: list[tuple[np.ndarray, int]] = []
    env = acp_env.parallel_env("two_rooms")
    policy: Any = make_policy("sb3", env, model=model)
    inner = policy.choose

    class Recording:
        top_probabilities = inner.top_probabilities

        def reset(self, seed: int | None = None) -> None:
            inner.reset(seed)

        def __call__(self, batch: dict[str, np.ndarray]) -> np.ndarray:
            out = np.asarray(inner(batch))
            table = np.concatenate([batch["goals"], batch["goals_extra"]], axis=2)
            rows.extend((table[j], int(out[j])) for j in range(len(out)))
            return out

    policy.choose = Recording()
    for seed in seeds:
        m = run_episode(env, policy, seed=seed).metrics
        print(seed, "completion", m["completion_time_s"], "top_frac", m["top_candidate_frac"])
    return rows


def main(model: str, seeds: list[int]) -> None:
    rows = record(model, seeds)
    chosen = np.array([c for _, c in rows])
    print("robot decisions", len(chosen), "off the top candidate", int((chosen != 0).sum()))
    print("choice histogram", np.round(np.bincount(chosen, minlength=8) / len(chosen), 4))
    off_choice = np.array([t[c] for t, c in rows if c != 0])
    off_top = np.array([t[0] for t, c in rows if c != 0])
    on_top = np.array([t[0] for t, c in rows if c == 0])
    print(f"{'feature':12s} {'off: chosen':>12s} {'off: top':>10s} {'on: top':>10s}")
    for i, name in enumerate(NAMES):
        print(
            f"{name:12s} {off_choice[:, i].mean():12.3f} {off_top[:, i].mean():10.3f} "
            f"{on_top[:, i].mean():10.3f}"
        )


if __name__ == "__main__":
    main(sys.argv[1], [int(s) for s in sys.argv[2:]])
