"""The macro-action PPO models shipped in ``models/`` (README, "A learned team that beats
PF-DWAA") load, act as the ``sb3`` method in two_rooms, reproduce their evaluated episode, and
``learned_vs_dwaa`` / ``learned_mixed_team`` evaluate them under the labels the issue asks for."""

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
COARSE = REPO / "models" / "macro_two_rooms_coarse"
MIXED = REPO / "models" / "macro_mixed_two_rooms"
SCORER = REPO / "models" / "macro_scorer_two_rooms"
# seed 2,000,000 of learned_vs_dwaa, method learned_rule_prior (runs/learned_vs_dwaa/episodes.csv)
EXPECTED_COMPLETION_S = 135.0
EXPECTED_CONTACTS = 3
# the same seed, method learned: the candidate scorer (models/macro_scorer_two_rooms)
SCORER_COMPLETION_S = 136.8
SCORER_CONTACTS = 4
# the same seed of learned_mixed_scorer, method mixed_1_scorer (runs/learned_mixed_scorer)
MIXED_SCORER_COMPLETION_S = 160.8
MIXED_SCORER_CONTACTS = (4, 3)  # robot-robot, robot-wall


@pytest.mark.parametrize(
    ("folder", "period_s", "cell"),
    [(SHIPPED, 0.6, 1.2), (COARSE, 2.0, 2.0), (MIXED, 0.6, 1.2), (SCORER, 0.6, 1.2)],
)
def test_the_shipped_macro_models_are_small_and_described(
    folder: Path, period_s: float, cell: float
) -> None:
    assert (folder / "model.zip").stat().st_size < 5 * 2**20
    info = json.loads((folder / "policy.json").read_text())
    assert info["algorithm"] == "ppo" and info["scenario"] == "two_rooms"
    assert info["normalizer"] is None and info["macro"]["candidates"] == 8
    assert info["macro"]["period_s"] == period_s and info["macro"]["cell"] == cell


def test_the_shipped_macro_model_acts_in_two_rooms() -> None:
    env = acp_env.parallel_env("two_rooms", overrides={"episode.max_time": 10.0})
    policy = make_policy("sb3", env, model=str(SHIPPED))
    assert isinstance(policy, MacroPolicy)
    first = run_episode(env, policy, seed=7).metrics
    assert first["steps"] == 50 and first["n_decisions"] == 17  # every 3 env steps from step 0
    assert run_episode(env, policy, seed=7).metrics["team_return"] == first["team_return"]


def test_the_mixed_team_model_drives_robot_0_beside_pf_dwaa() -> None:
    info = json.loads((MIXED / "policy.json").read_text())
    assert info["controlled"] == ["robot_0"] and info["teammates"] == "pf_dwaa"
    assert info["teammate_options"] == {"reachable_only": True}
    env = acp_env.parallel_env("two_rooms", overrides={"episode.max_time": 3.0})
    policy = make_policy("sb3", env, model=str(MIXED))
    assert isinstance(policy, MacroPolicy) and policy.scripted == ["robot_1", "robot_2", "robot_3"]
    assert run_episode(env, policy, seed=1).metrics["n_decisions"] == 5


def test_the_shipped_team_reproduces_its_evaluated_episode() -> None:
    """Seed 2,000,000 of learned_vs_dwaa (runs/learned_vs_dwaa/episodes.csv, README table)."""
    env = acp_env.parallel_env("two_rooms")
    metrics = run_episode(env, make_policy("sb3", env, model=str(SHIPPED)), seed=2_000_000).metrics
    assert metrics["completion_time_s"] == pytest.approx(EXPECTED_COMPLETION_S, abs=1e-6)
    assert metrics["collisions_robot_robot"] == EXPECTED_CONTACTS


def test_the_shipped_scorer_reproduces_its_evaluated_episode_off_the_rule() -> None:
    """Seed 2,000,000 of learned_vs_dwaa and learned_scorer (README, "A candidate scorer")."""
    from train.scorer import CandidateScorerPolicy

    env = acp_env.parallel_env("two_rooms")
    policy = make_policy("sb3", env, model=str(SCORER))
    assert isinstance(policy, MacroPolicy) and policy.controller.extra_features
    assert isinstance(policy.choose.model.policy, CandidateScorerPolicy)
    metrics = run_episode(env, policy, seed=2_000_000).metrics
    assert metrics["completion_time_s"] == pytest.approx(SCORER_COMPLETION_S, abs=1e-6)
    assert metrics["collisions_robot_robot"] == SCORER_CONTACTS
    assert metrics["top_candidate_frac"] < 0.9  # its mean action is not the rule


def test_one_scorer_robot_beside_pf_dwaa_reproduces_its_evaluated_episode() -> None:
    """Seed 2,000,000 of learned_mixed_scorer (README, "With the shipped candidate scorer"):
    the experiment's method, built as ``acp eval`` builds it, replays that row."""
    config = load_experiment("learned_mixed_scorer").config
    assert config.seeds == load_experiment("learned_vs_dwaa").config.seeds
    methods = {m.key: m for m in config.methods}
    assert set(methods) == {"pf_dwaa_reachable", "mixed_1_scorer", "learned"}
    options = dict(methods["mixed_1_scorer"].options)
    assert (REPO / str(options.pop("model"))).resolve() == SCORER
    env = acp_env.parallel_env("two_rooms")
    policy = make_policy("sb3", env, model=str(SCORER), **options)
    assert isinstance(policy, MacroPolicy) and policy.scripted == ["robot_1", "robot_2", "robot_3"]
    metrics = run_episode(env, policy, seed=2_000_000).metrics
    assert metrics["completion_time_s"] == pytest.approx(MIXED_SCORER_COMPLETION_S, abs=1e-6)
    contacts = (metrics["collisions_robot_robot"], metrics["collisions_robot_wall"])
    assert contacts == MIXED_SCORER_CONTACTS


def test_learned_vs_dwaa_evaluates_the_shipped_model_beside_pf_dwaa() -> None:
    config = load_experiment("learned_vs_dwaa").config
    labels = {m.key for m in config.methods}
    assert {"learned", "pf_dwaa", "pf_dwaa_reachable", "lawnmower", "macro_greedy"} <= labels
    models = {
        m.key: (REPO / str(m.options["model"])).resolve() for m in config.methods if m.name == "sb3"
    }
    assert models == {"learned": SCORER, "learned_sampled": SCORER, "learned_rule_prior": SHIPPED}
    reachable = next(m for m in config.methods if m.key == "pf_dwaa_reachable")
    assert reachable.options.get("reachable_only") is True
    defaults = next(m for m in config.methods if m.key == "pf_dwaa")
    assert "profile" not in defaults.options and "profile" not in reachable.options  # defaults
    greedy = next(m for m in config.methods if m.key == "macro_greedy")
    for folder in (SHIPPED, SCORER):
        shipped = json.loads((folder / "policy.json").read_text())["macro"]
        for key in ("period_s", "cell", "distance_scale"):
            assert greedy.options[key] == shipped[key]  # the untrained rule on the same actions
    assert len(config.seeds) >= 20 and min(config.seeds) >= 2_000_000  # held out


def test_learned_mixed_team_evaluates_one_learner_beside_pf_dwaa() -> None:
    config = load_experiment("learned_mixed_team").config
    seeds = load_experiment("learned_vs_dwaa").config.seeds
    assert config.seeds == seeds  # the same 20 held-out seeds
    methods = {m.key: m for m in config.methods}
    assert set(methods) == {
        "pf_dwaa_reachable",
        "mixed_1_learned",
        "mixed_1_learned_tuned",
        "learned",
    }
    assert methods["pf_dwaa_reachable"].options.get("reachable_only") is True
    mixed = methods["mixed_1_learned"].options
    assert mixed["controlled"] == ["robot_0"] and mixed["model"] == "models/macro_two_rooms"
    assert mixed["teammate_options"] == {"reachable_only": True}
    tuned = json.loads((REPO / "models" / "macro_mixed_two_rooms" / "policy.json").read_text())
    assert tuned["controlled"] == ["robot_0"]
    assert tuned["teammate_options"] == {"reachable_only": True}
    assert methods["learned"].options == {"model": "models/macro_two_rooms"}


def test_learned_scorer_compares_the_scorer_with_its_rule_on_the_held_out_seeds() -> None:
    config = load_experiment("learned_scorer").config
    assert config.seeds == load_experiment("learned_vs_dwaa").config.seeds
    methods = {m.key: m for m in config.methods}
    assert set(methods) == {"scorer", "scorer_sampled", "macro_greedy", "rule_prior"}
    assert (REPO / str(methods["scorer"].options["model"])).resolve() == SCORER
    assert methods["scorer_sampled"].options["deterministic"] is False
    assert (REPO / str(methods["rule_prior"].options["model"])).resolve() == SHIPPED
