"""The permutation-equivariant candidate scorer (train.scorer) and the extra candidate features."""

from __future__ import annotations

import json
from importlib.metadata import EntryPoint
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
import yaml

import acp_env
import acp_env.cli
import acp_env.policies
from acp_env.config import ScenarioConfig
from acp_env.rollout import run_episode
from train.config import TrainConfigError, load_train_config
from train.macro import N_EXTRA_FEATURES, N_FEATURES, MacroActionEnv, MacroPolicy
from train.policy import make_sb3_policy
from train.scorer import CandidateScorerPolicy

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")

# the entry points pyproject.toml declares, resolved from this checkout (as test_entry_points)
DECLARED = {
    "acp_env.policies": [
        EntryPoint("sb3", "train.policy:make_sb3_policy", "acp_env.policies"),
        EntryPoint("macro_greedy", "train.macro:make_macro_greedy", "acp_env.policies"),
    ],
    "acp_env.commands": [EntryPoint("train", "train.cli:register", "acp_env.commands")],
}


@pytest.fixture
def declared(monkeypatch: pytest.MonkeyPatch) -> None:
    for module in (acp_env.cli, acp_env.policies):
        real = module.entry_points

        def entry_points(group: str, real: Any = real) -> list[EntryPoint]:
            ours = DECLARED.get(group, [])
            names = {ep.name for ep in ours}
            return [ep for ep in real(group=group) if ep.name not in names] + ours

        monkeypatch.setattr(module, "entry_points", entry_points)


def _tiny_scorer(small_scenario: ScenarioConfig, tmp_path: Path, **macro: Any) -> dict[str, Any]:
    path = tmp_path / "small.yaml"
    path.write_text(yaml.safe_dump(small_scenario.model_dump(mode="json")))
    return {
        "name": "tiny_scorer",
        "total_steps": 128,
        "seed": 3,
        "env": {
            "scenario": str(path),
            "copies": 2,
            "overrides": {"episode.max_time": 20.0},
            "macro": {"period_s": 1.0, "cell": 1.0, "candidates": 4, "extra_features": True}
            | macro,
        },
        "policy": {"extractor": "scorer", "net_arch": [16, 16]},
        "ppo": {"n_steps": 16, "batch_size": 32, "n_epochs": 2, "gamma": 0.9},
        "eval": {"every": 0, "episodes": 2, "reference": None, "first_seed": 100},
        "progress_bar": False,
    }


def _model(cfg: Any) -> Any:
    from train.trainer import _fresh, make_vec_env

    venv = make_vec_env(cfg)
    venv.seed(0)
    model = _fresh(cfg, venv)
    obs = venv.reset()
    venv.close()
    torch.manual_seed(0)
    for p in model.policy.parameters():  # move off the initialisation: every weight matters
        p.data.add_(0.3 * torch.randn_like(p))
    return model, obs


def _permuted(obs: dict[str, np.ndarray], perm: np.ndarray) -> dict[str, np.ndarray]:
    return {k: (v[:, perm] if k in ("goals", "goals_extra") else v) for k, v in obs.items()}


def _logits_and_values(model: Any, obs: dict[str, np.ndarray]) -> tuple[Any, Any]:
    """The raw candidate scores (the categorical logits before normalisation) and the values."""
    policy = model.policy
    with torch.no_grad():
        t, _ = policy.obs_to_tensor(obs)
        logits = policy.action_net(policy.mlp_extractor.forward_actor(policy.extract_features(t)))
        probs = policy.get_distribution(t).distribution.probs
        assert torch.allclose(probs, torch.softmax(logits, dim=1))
        return logits, policy.predict_values(t)


@pytest.mark.parametrize("central", [False, True])
def test_permuting_candidates_permutes_the_logits_and_keeps_the_value(
    small_scenario: ScenarioConfig, tmp_path: Path, central: bool
) -> None:
    over = {"env.macro.critic_state": True, "policy.critic": "central"} if central else {}
    model, obs = _model(load_train_config(_tiny_scorer(small_scenario, tmp_path), over))
    assert isinstance(model.policy, CandidateScorerPolicy)
    assert isinstance(model.policy.action_net, torch.nn.Identity)
    logits, values = _logits_and_values(model, obs)
    assert not torch.allclose(logits, logits[:, :1].expand_as(logits))  # not constant
    rng = np.random.default_rng(0)
    for _ in range(5):
        perm = rng.permutation(4)
        p_logits, p_values = _logits_and_values(model, _permuted(obs, perm))
        assert torch.equal(p_logits, logits[:, perm])
        assert torch.equal(p_values, values)
    # the candidates' features matter, one by one
    changed = {**obs, "goals": obs["goals"].copy()}
    changed["goals"][:, 2, :] = 1.0 - changed["goals"][:, 2, :]
    c_logits, _ = _logits_and_values(model, changed)
    assert not torch.allclose(c_logits, logits)


def test_scorer_starts_near_uniform_and_the_central_value_reads_team(
    small_scenario: ScenarioConfig, tmp_path: Path
) -> None:
    from train.trainer import _fresh, make_vec_env

    over = {"env.macro.critic_state": True, "policy.critic": "central"}
    cfg = load_train_config(_tiny_scorer(small_scenario, tmp_path), over)
    venv = make_vec_env(cfg)
    venv.seed(0)
    model = _fresh(cfg, venv)
    obs = venv.reset()
    venv.close()
    with torch.no_grad():
        t, _ = model.policy.obs_to_tensor(obs)
        probs = model.policy.get_distribution(t).distribution.probs
    assert torch.allclose(probs, torch.full_like(probs, 0.25), atol=0.02)  # uniform start
    model, obs = _model(cfg)
    other = {**obs, "team": np.random.default_rng(1).random(obs["team"].shape).astype(np.float32)}
    logits, values = _logits_and_values(model, obs)
    o_logits, o_values = _logits_and_values(model, other)
    assert torch.equal(logits, o_logits)  # the actor never reads 'team'
    assert not torch.allclose(values, o_values)


def _macro_env(**extra: Any) -> MacroActionEnv:
    """The chosen macro design on a small two_rooms filter (``extra``: MacroActionEnv options)."""
    env = acp_env.parallel_env("two_rooms", **{"filter.n_particles": 300})
    return MacroActionEnv(env, period_s=0.6, cell=1.2, distance_scale=3.0, **extra)


def test_extra_features_describe_the_candidates() -> None:
    env = _macro_env(extra_features=True)
    first, _ = env.reset(seed=5)
    assert first["robot_0"]["goals"].shape == (8, N_FEATURES)
    extra = first["robot_0"]["goals_extra"]
    assert extra.shape == (8, N_EXTRA_FEATURES)
    assert env.observation_space("robot_0").contains(first["robot_0"])
    assert extra[0, 0] == pytest.approx(1.0)  # the top-ranked candidate's score ratio
    assert np.all(np.diff(extra[:, 0]) <= 1e-6)  # ranked by that score
    assert np.all(extra[:, 4] == 1.0)  # no teammate has a goal yet
    obs, *_ = env.step({a: 0 for a in env.agents})
    ctl = env.controller
    others = ctl.grid.points[ctl.goal_cells[1:]]
    cands = ctl.grid.points[ctl.candidates[0]]
    d = np.linalg.norm(cands[:, None] - others[None], axis=2).min(axis=1)
    assert np.allclose(obs["robot_0"]["goals_extra"][:, 4], np.minimum(d / 6.0, 1.0), atol=1e-6)
    # the same env without extra features: the same goals table, no extra key
    p_obs, _ = _macro_env().reset(seed=5)
    assert "goals_extra" not in p_obs["robot_0"]
    assert np.array_equal(first["robot_0"]["goals"], p_obs["robot_0"]["goals"])


def test_scorer_config_errors_name_the_field(
    small_scenario: ScenarioConfig, tmp_path: Path
) -> None:
    raw = _tiny_scorer(small_scenario, tmp_path)
    with pytest.raises(TrainConfigError, match="top_candidate_prior"):
        load_train_config(raw, {"policy.top_candidate_prior": 0.9})
    with pytest.raises(TrainConfigError, match="ranked macro candidates"):
        load_train_config(raw, {"env.macro.candidates": None})
    with pytest.raises(TrainConfigError, match="critic"):
        load_train_config(raw, {"env.macro.critic_state": True})
    with pytest.raises(TrainConfigError, match="critic_state"):
        load_train_config(raw, {"policy.critic": "central"})


def test_scorer_config_trains_through_the_cli_and_evaluates_as_sb3(
    declared: None, small_scenario: ScenarioConfig, tmp_path: Path
) -> None:
    raw = _tiny_scorer(small_scenario, tmp_path)
    raw["eval"] = {"every": 64, "episodes": 2, "reference": None, "first_seed": 100}
    cfg_path = tmp_path / "scorer.yaml"
    cfg_path.write_text(yaml.safe_dump(raw))
    out = tmp_path / "run"
    assert acp_env.cli.main(["train", str(cfg_path), "--out", str(out)]) == 0
    info = json.loads((out / "policy.json").read_text())
    assert info["macro"]["extra_features"] is True
    rows = (out / "eval.csv").read_text().splitlines()[1:]
    assert [r.split(",")[1] for r in rows].count("sb3") == 2 * 2
    env = acp_env.parallel_env(small_scenario, overrides={"episode.max_time": 20.0})
    policy = make_sb3_policy(env, model=out)
    assert isinstance(policy, MacroPolicy) and policy.controller.extra_features
    first = run_episode(env, policy, seed=7).metrics
    assert first["n_decisions"] == 20 and 0.0 <= first["top_candidate_frac"] <= 1.0
    assert run_episode(env, policy, seed=7).metrics["team_return"] == first["team_return"]
    # through acp eval with {name: sb3, model: ...}
    scenario_path = tmp_path / "small_eval.yaml"
    scenario = small_scenario.model_dump(mode="json")
    scenario["episode"]["max_time"] = 20.0
    scenario_path.write_text(yaml.safe_dump(scenario))
    experiment = {
        "name": "scorer_eval",
        "scenarios": [{"name": str(scenario_path)}],
        "methods": [{"name": "sb3", "label": "scorer", "model": str(out)}],
        "seeds": [7, 8],
        "episode": {"mode": "clear", "max_time": 20.0},
    }
    exp_path = tmp_path / "exp.yaml"
    exp_path.write_text(yaml.safe_dump(experiment))
    assert acp_env.cli.main(["eval", str(exp_path), "--out", str(tmp_path / "ev")]) == 0
    episodes = (tmp_path / "ev" / "episodes.csv").read_text().splitlines()
    assert len(episodes) == 3 and "scorer" in episodes[1]
