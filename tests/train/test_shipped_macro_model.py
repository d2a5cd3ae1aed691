"""The macro-action PPO team shipped in ``models/macro_two_rooms`` (README, "A learned team that
beats PF-DWAA") loads, acts as the ``sb3`` method in two_rooms, and ``learned_vs_dwaa``
evaluates it under the labels the issue asks for."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import acp_env
from acp_env.policies import make_policy
from acp_env.rollout import run_episode
from acp_eval.config import load_experiment
from train.macro import MacroPolicy

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")

REPO = Path(__file__).resolve().parents[2]
SHIPPED = REPO / "models" / "macro_two_rooms"


def test_the_shipped_macro_model_is_small_and_described() -> None:
    assert (SHIPPED / "model.zip").stat().st_size < 5 * 2**20
    info = json.loads((SHIPPED / "policy.json").read_text())
    assert info["algorithm"] == "ppo" and info["scenario"] == "two_rooms"
    assert info["train_config"] == "macro_two_rooms" and info["normalizer"] is None
    assert info["macro"]["period_s"] == 2.0 and info["macro"]["candidates"] == 8


def test_the_shipped_macro_model_acts_in_two_rooms() -> None:
    env = acp_env.parallel_env("two_rooms", overrides={"episode.max_time": 10.0})
    policy = make_policy("sb3", env, model=str(SHIPPED))
    assert isinstance(policy, MacroPolicy)
    first = run_episode(env, policy, seed=7).metrics
    assert first["steps"] == 50 and first["n_decisions"] == 5
    assert run_episode(env, policy, seed=7).metrics["team_return"] == first["team_return"]


def test_learned_vs_dwaa_evaluates_the_shipped_model_beside_pf_dwaa() -> None:
    config = load_experiment("learned_vs_dwaa").config
    labels = {m.key for m in config.methods}
    assert {"learned", "pf_dwaa", "pf_dwaa_reachable", "lawnmower"} <= labels
    models = {m.key: m.options.get("model") for m in config.methods if m.name == "sb3"}
    assert models and all((REPO / str(p)).resolve() == SHIPPED for p in models.values())
    reachable = next(m for m in config.methods if m.key == "pf_dwaa_reachable")
    assert reachable.options.get("reachable_only") is True
    assert len(config.seeds) >= 20 and min(config.seeds) >= 2_000_000  # held out
