"""The PPO model shipped in ``models/ppo_two_rooms`` (the README's learned result) still loads
and acts in the env as it is now, and the ``learned_two_rooms`` experiment evaluates it.

The model was trained on the first two_rooms layout, now the scenario ``two_rooms_end`` (its
``policy.json`` still says ``two_rooms``, the name at training time): it acts there."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import acp_env
from acp_env.policies import make_policy
from acp_env.rollout import run_episode
from acp_eval.config import load_experiment

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")

REPO = Path(__file__).resolve().parents[2]
SHIPPED = REPO / "models" / "ppo_two_rooms"


def test_the_shipped_model_is_small_and_described() -> None:
    assert (SHIPPED / "model.zip").stat().st_size < 5 * 2**20  # the limit for the repo
    info = json.loads((SHIPPED / "policy.json").read_text())
    assert info["algorithm"] == "ppo" and info["scenario"] == "two_rooms"
    assert info["train_config"] == "ppo_two_rooms" and info["normalizer"] is None


def test_the_shipped_model_acts_in_two_rooms_end() -> None:
    # trained before two_rooms moved to the authors' map: its raster is two_rooms_end's
    env = acp_env.parallel_env("two_rooms_end", **{"episode.max_time": 10.0})
    policy = make_policy("sb3", env, model=str(SHIPPED))
    obs, infos = env.reset(seed=2_000_000)
    policy.reset(seed=2_000_000)
    actions = policy.act(obs, infos)
    assert set(actions) == set(env.agents)
    assert all(a.shape == (2,) and np.all(np.abs(a) <= 1.0) for a in actions.values())
    first = run_episode(env, policy, seed=7).metrics
    assert first["steps"] == 50
    assert run_episode(env, policy, seed=7).metrics["team_return"] == first["team_return"]


def test_learned_two_rooms_evaluates_the_shipped_model() -> None:
    config = load_experiment("learned_two_rooms").config
    assert [s.name for s in config.scenarios] == ["two_rooms_end"]  # the layout it learned on
    models = {m.key: m.options.get("model") for m in config.methods if m.name == "sb3"}
    assert models and all((REPO / str(path)).resolve() == SHIPPED for path in models.values())
