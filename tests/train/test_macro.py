"""Macro actions (train.macro): goal cells, the semi-MDP wrapper, its policy twin, training."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from pettingzoo.test import parallel_api_test, parallel_seed_test
from pettingzoo.utils.wrappers import BaseParallelWrapper

import acp_env
from acp_env.config import ScenarioConfig
from acp_env.maps import FloorPlan
from acp_env.rollout import run_episode
from train.config import load_train_config
from train.macro import N_FEATURES, MacroActionEnv, MacroGrid, MacroPolicy
from train.macro_sb3 import ModelChooser
from train.policy import make_sb3_policy
from train.trainer import train
from train.vec_env import SharedPolicyVecEnv, TeamSpec
from train.wrappers import MixedTeamEnv

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")

SHORT = {"episode.max_time": 12.0, "filter.n_particles": 300}


def _env(scenario: Any = "two_rooms", **overrides: Any) -> Any:
    return acp_env.parallel_env(scenario, **{**SHORT, **overrides})


# ---------------------------------------------------------------------- the goal grid


def test_goal_grid_of_two_rooms_covers_the_large_room_only() -> None:
    base = _env().unwrapped
    grid = MacroGrid(base.floorplan, base.config.robots.radius, cell=2.0)
    # the large room is 39.8 x 7.6 m: 20 x 4 goal cells of 2 m; the closed room has none
    assert grid.shape == (4, 20) and grid.n_goals == 80
    assert np.all(base.floorplan.clearance_at(grid.points) >= base.config.robots.radius)
    assert np.array_equal(grid.cell_of(grid.points), np.arange(80))
    assert np.all(grid.cell_of(np.array([[-1.4, 4.3]])) == -1)  # inside the small room
    lengths = grid.route_lengths(np.array([12.0, -2.0]))
    assert np.all(np.isfinite(lengths)) and lengths.max() < grid.longest_route


@settings(max_examples=40, deadline=None)
@given(x=st.floats(0.35, 5.65), y=st.floats(0.35, 2.65))
def test_every_free_point_lies_in_its_goal_cell(
    small_floorplan: FloorPlan, x: float, y: float
) -> None:
    grid = MacroGrid(small_floorplan, radius=0.3, cell=1.0)
    g = int(grid.cell_of(np.array([[x, y]]))[0])
    assert g >= 0
    lo = grid.origin + grid.rc[g][::-1] * grid.cell
    assert np.all(lo - 1e-9 <= (x, y)) and np.all((x, y) < lo + grid.cell + 1e-9)
    mass = grid.mass(np.array([g, g, -1]), np.array([0.25, 0.5, 1.0]))
    assert mass.sum() == pytest.approx(0.75) and mass[g] == pytest.approx(0.75)


# ---------------------------------------------------------------------- the wrapper


def test_macro_env_passes_pettingzoo_api_and_seed_tests() -> None:
    parallel_api_test(MacroActionEnv(_env(), period_s=1.0), num_cycles=20)
    parallel_seed_test(lambda: MacroActionEnv(_env(), period_s=1.0), num_cycles=10)
    parallel_api_test(MacroActionEnv(_env(), period_s=1.0, candidates=None), num_cycles=5)


def test_spaces_and_observation_ranges() -> None:
    env = MacroActionEnv(_env(), period_s=2.0, candidates=6)
    obs, _ = env.reset(seed=1)
    space: Any = env.observation_space("robot_0")
    action_space: Any = env.action_space("robot_0")
    assert space["goals"].shape == (6, N_FEATURES) and action_space.n == 6
    for o in obs.values():
        assert space.contains(o)
    # candidate 0 is the robot's best-scored cell: some allocated mass, and sorted scores
    c = env.controller
    assert np.all(obs["robot_0"]["goals"][:, 1] >= 0) and obs["robot_0"]["goals"][0, 1] > 0
    everything = MacroActionEnv(_env(), candidates=None)
    obs, _ = everything.reset(seed=1)
    assert obs["robot_0"]["goals"].shape == (80, N_FEATURES)
    # fixed order: the goal column 6 (relative x) grows along each row of the coarse grid
    assert np.all(np.diff(obs["robot_0"]["goals"][:20, 6]) > 0)
    assert np.array_equal(everything.controller.candidates[0], np.arange(80))
    assert c.steps_per_decision == 10


class _Recorder(BaseParallelWrapper):
    """Records the env's per-step rewards under the macro wrapper."""

    def __init__(self, env: Any) -> None:
        super().__init__(env)
        self.rewards: list[float] = []

    def step(self, actions: Any) -> Any:
        out = self.env.step(actions)
        self.rewards.append(out[1][self.env.possible_agents[0]])
        return out


def test_macro_reward_is_the_discounted_sum_of_the_env_rewards_and_ends_mid_period() -> None:
    rec = _Recorder(_env(**{"episode.max_time": 3.0, "reward.time": 1.0}))
    env = MacroActionEnv(rec, gamma_step=0.9, period_s=2.0)
    env.reset(seed=3)
    _, rewards, terms, truncs, infos = env.step(dict.fromkeys(env.agents, 0))
    assert len(rec.rewards) == 10 and infos["robot_0"]["macro_env_steps"] == 10
    expected = sum(0.9**j * r for j, r in enumerate(rec.rewards))
    assert rewards["robot_0"] == pytest.approx(expected)
    assert rewards["robot_1"] == rewards["robot_0"]
    assert not truncs["robot_0"] and env.decision_gamma == pytest.approx(0.9**10)
    rec.rewards.clear()
    obs, rewards, terms, truncs, infos = env.step(dict.fromkeys(env.agents, 1))
    # 3 s = 15 env steps: the second decision is cut after 5 of its 10 steps, truncated
    assert len(rec.rewards) == 5 and infos["robot_0"]["macro_env_steps"] == 5
    assert all(truncs.values()) and not any(terms.values()) and env.agents == []
    assert set(obs) == set(env.possible_agents)
    assert env.unwrapped.last_episode_metrics["steps"] == 15
    assert rewards["robot_0"] == pytest.approx(sum(0.9**j * r for j, r in enumerate(rec.rewards)))


class _InfoRecorder(BaseParallelWrapper):
    """Sums the env's per-step contact events (all robots) under the macro wrapper."""

    def __init__(self, env: Any) -> None:
        super().__init__(env)
        self.events = {"collisions_robot_robot": 0, "collisions_robot_wall": 0}

    def step(self, actions: Any) -> Any:
        out = self.env.step(actions)
        for info in out[4].values():
            for key in self.events:
                self.events[key] += info[key]
        return out


def test_contact_events_are_summed_over_the_period(small_scenario: ScenarioConfig) -> None:
    rec = _InfoRecorder(acp_env.parallel_env(small_scenario, overrides={"robots.count": 4}))
    env = MacroActionEnv(rec, period_s=2.0, cell=1.0, candidates=None)
    env.reset(seed=0)
    summed = {"collisions_robot_robot": 0, "collisions_robot_wall": 0}
    for k in range(6):  # every robot to the same two cells in turn: they bump into each other
        *_, infos = env.step(dict.fromkeys(env.agents, 3 * (k % 2)))
        for info in infos.values():
            for key in summed:
                summed[key] += info[key]
    assert summed == rec.events and summed["collisions_robot_robot"] > 0
    metrics = env.unwrapped.episode_metrics()
    assert 2 * metrics["collisions_robot_robot"] == summed["collisions_robot_robot"]


def test_bad_macro_input_is_a_clear_error() -> None:
    env = MacroActionEnv(_env(), candidates=4)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="not a candidate index in \\[0, 4\\)"):
        env.step(dict.fromkeys(env.agents, 4))
    with pytest.raises(ValueError, match="one goal index for every live robot"):
        env.step({"robot_0": 0})
    with pytest.raises(ValueError, match="multiple of the env's dt"):
        MacroActionEnv(_env(), period_s=0.3)
    with pytest.raises(ValueError, match="candidates must be in \\[1, 80\\]"):
        MacroActionEnv(_env(), candidates=81)
    with pytest.raises(ValueError, match="gamma_step"):
        MacroActionEnv(_env(), gamma_step=0.0)


def _greedy_rule(batch: dict[str, np.ndarray]) -> np.ndarray:
    """A deterministic rule of the observation: most allocated mass, then teammate-free."""
    goals = batch["goals"]
    return np.argmax(goals[:, :, 1] - 0.5 * goals[:, :, 4], axis=1)


def test_macro_policy_in_the_plain_env_replays_the_wrapper_episode() -> None:
    overrides = {"episode.max_time": 40.0}
    wrapped = MacroActionEnv(_env(**overrides), period_s=2.0, candidates=8)
    obs, _ = wrapped.reset(seed=11)
    rewards = 0.0
    while wrapped.agents:
        live = list(wrapped.agents)
        batch = {k: np.stack([obs[a][k] for a in live]) for k in ("goals", "state")}
        chosen = _greedy_rule(batch)
        obs, r, _, _, _ = wrapped.step({a: int(chosen[j]) for j, a in enumerate(live)})
        rewards += r["robot_0"]
    plain = _env(**overrides)
    result = run_episode(plain, MacroPolicy(plain, _greedy_rule, period_s=2.0, candidates=8), 11)
    expected = wrapped.unwrapped.last_episode_metrics
    for key in ("steps", "final_accessible_mass", "collisions_robot_robot", "completion_time_s"):
        assert result.metrics[key] == expected[key]
    assert result.metrics["team_return"] == pytest.approx(rewards)
    assert result.metrics["n_decisions"] == 20


# ---------------------------------------------------------------------- SB3


def test_vec_env_of_macro_copies_is_an_sb3_vec_env(small_scenario: ScenarioConfig) -> None:
    from stable_baselines3.common.vec_env import VecCheckNan

    macro = {"period_s": 1.0, "cell": 1.0, "candidates": 5, "gamma_step": 0.99}
    venv = VecCheckNan(SharedPolicyVecEnv(TeamSpec(small_scenario, macro=macro), 2))
    venv.seed(4)
    obs: Any = venv.reset()
    assert obs["goals"].shape == (4, 5, N_FEATURES) and obs["state"].shape == (4, 8)
    for _ in range(3):
        obs, rewards, dones, infos = venv.step(np.array([0, 1, 2, 4]))
    assert rewards.shape == (4,) and rewards[0] == rewards[1] and not dones.any()
    assert infos[0]["macro_env_steps"] == 5
    venv.close()


def _tiny_macro(small_scenario: ScenarioConfig, tmp_path: Path) -> dict[str, Any]:
    path = tmp_path / "small.yaml"
    path.write_text(yaml.safe_dump(small_scenario.model_dump(mode="json")))  # inf as .inf
    return {
        "name": "tiny_macro",
        "total_steps": 128,
        "seed": 2,
        "env": {
            "scenario": str(path),
            "copies": 2,
            "overrides": {"episode.max_time": 20.0},
            "macro": {"period_s": 1.0, "cell": 1.0, "candidates": 4},
        },
        "policy": {"extractor": "combined", "net_arch": [16]},
        "ppo": {"n_steps": 16, "batch_size": 32, "n_epochs": 2, "gamma": 0.9},
        "eval": {"every": 64, "episodes": 2, "reference": None, "first_seed": 100},
        "progress_bar": False,
    }


def test_macro_training_run_evaluates_both_modes_and_acts_as_the_sb3_method(
    small_scenario: ScenarioConfig, tmp_path: Path
) -> None:
    cfg = load_train_config(_tiny_macro(small_scenario, tmp_path))
    assert cfg.macro_options()["gamma_step"] == pytest.approx(0.9 ** (1 / 5))  # type: ignore[index]
    result = train(cfg, tmp_path / "run")
    info = json.loads((tmp_path / "run" / "policy.json").read_text())
    assert info["macro"]["candidates"] == 4 and info["macro"]["period_s"] == 1.0
    rows = (tmp_path / "run" / "eval.csv").read_text().splitlines()[1:]
    methods = [r.split(",")[1] for r in rows]
    assert methods.count("sb3") == methods.count("sb3_sampled") == 2 * 2  # at 64 and at the end
    assert (tmp_path / "run" / "best" / "model.zip").is_file()

    env = acp_env.parallel_env(small_scenario, overrides={"episode.max_time": 20.0})
    policy = make_sb3_policy(env, model=result.model_path)
    assert isinstance(policy, MacroPolicy)
    first = run_episode(env, policy, seed=7).metrics
    assert first["n_decisions"] == 20 and first["steps"] == 100
    assert run_episode(env, policy, seed=7).metrics["team_return"] == first["team_return"]
    sampled = make_sb3_policy(env, model=result.model_path, deterministic=False)
    a = run_episode(env, sampled, seed=8).metrics
    b = run_episode(env, sampled, seed=8).metrics
    assert a["team_return"] == b["team_return"] and a["steps"] == b["steps"]


def test_a_learner_beside_teammates_warm_starts_from_a_team_model(
    small_scenario: ScenarioConfig, tmp_path: Path
) -> None:
    import torch

    from train.policy import load_model
    from train.trainer import _fresh, make_vec_env

    raw = _tiny_macro(small_scenario, tmp_path)
    team = train(load_train_config(raw, {"eval.every": 0}), tmp_path / "team")
    mixed = {
        "env.controlled": ["robot_0"],
        "env.teammates": "random",
        "init_from": str(tmp_path / "team"),
        "total_steps": 32,
        "eval.every": 0,
    }
    cfg = load_train_config(raw, mixed)
    venv = make_vec_env(cfg)
    start = _fresh(cfg, venv).policy.state_dict()
    venv.close()
    for key, value in load_model(team.model_path, "ppo", "cpu").policy.state_dict().items():
        assert torch.equal(start[key], value), key  # the team's weights, not a fresh init
    result = train(cfg, tmp_path / "mixed")
    info = json.loads((tmp_path / "mixed" / "policy.json").read_text())
    assert info["controlled"] == ["robot_0"] and info["teammates"] == "random"
    env = acp_env.parallel_env(small_scenario, overrides={"episode.max_time": 5.0})
    policy = make_sb3_policy(env, model=result.model_path)
    assert isinstance(policy, MacroPolicy) and policy.scripted == ["robot_1"]
    assert run_episode(env, policy, seed=1).metrics["n_decisions"] == 5
    wrong = load_train_config(raw, {**mixed, "policy.net_arch": [8]})
    with pytest.raises(ValueError, match="init_from: the weights of"):
        train(wrong, tmp_path / "wrong")
    missing = load_train_config(raw, {**mixed, "init_from": str(tmp_path / "nothing")})
    with pytest.raises(FileNotFoundError, match="init_from"):
        train(missing, tmp_path / "missing")


def test_top_candidate_prior_starts_ppo_at_the_greedy_rule(
    small_scenario: ScenarioConfig, tmp_path: Path
) -> None:
    from train.config import TrainConfigError
    from train.trainer import _fresh, make_vec_env

    raw = _tiny_macro(small_scenario, tmp_path)
    cfg = load_train_config(raw, {"policy.top_candidate_prior": 0.9})
    venv = make_vec_env(cfg)
    venv.seed(0)
    model = _fresh(cfg, venv)
    obs, _ = model.policy.obs_to_tensor(venv.reset())
    probs = model.policy.get_distribution(obs).distribution.probs.detach().numpy()
    venv.close()
    np.testing.assert_allclose(probs[:, 0], 0.9, atol=0.01)  # whatever the observation
    np.testing.assert_allclose(probs[:, 1:], 0.1 / 3, atol=0.01)
    assert np.all(np.argmax(probs, axis=1) == 0)  # the mean action is macro_greedy's
    with pytest.raises(TrainConfigError, match="ranked macro candidates"):
        load_train_config(raw, {"policy.top_candidate_prior": 0.9, "env.macro.candidates": None})
    with pytest.raises(TrainConfigError, match="ranked macro candidates"):
        load_train_config(raw, {"policy.top_candidate_prior": 0.9, "env.macro": None})
    with pytest.raises(TrainConfigError, match="top_candidate_prior"):
        load_train_config(raw, {"policy.top_candidate_prior": 1.0})


def test_model_chooser_samples_from_the_policy_distribution(
    small_scenario: ScenarioConfig, tmp_path: Path
) -> None:
    result = train(load_train_config(_tiny_macro(small_scenario, tmp_path)), tmp_path / "c")
    policy = make_sb3_policy(acp_env.parallel_env(small_scenario), model=result.model_path)
    chooser = getattr(policy, "choose", None)
    assert isinstance(chooser, ModelChooser)
    env = MacroActionEnv(acp_env.parallel_env(small_scenario), period_s=1.0, cell=1.0, candidates=4)
    obs, _ = env.reset(seed=0)
    batch = {k: np.stack([obs[a][k] for a in env.agents]) for k in ("goals", "state")}
    probs = chooser.probabilities(batch)
    assert probs.shape == (2, 4) and np.allclose(probs.sum(axis=1), 1.0)
    assert np.array_equal(chooser(batch), np.argmax(probs, axis=1))
    sampler = ModelChooser(chooser.model, deterministic=False, seed=3)
    draws = np.stack([sampler(batch) for _ in range(4000)])
    freq = np.stack([np.bincount(draws[:, j], minlength=4) / 4000 for j in range(2)])
    np.testing.assert_allclose(freq, probs, atol=0.03)
    sampler.reset(seed=3)
    again = np.stack([sampler(batch) for _ in range(4000)])
    assert np.array_equal(draws, again)
    # the episode's metrics say how sure the model was of the top-ranked candidate
    plain = acp_env.parallel_env(small_scenario, overrides={"episode.max_time": 5.0})
    acting = make_sb3_policy(plain, model=result.model_path)
    metrics = run_episode(plain, acting, seed=1).metrics
    assert isinstance(acting, MacroPolicy) and isinstance(acting.choose, ModelChooser)
    top = np.asarray(acting.choose.top_probabilities)
    assert len(top) == 2 * metrics["n_decisions"]  # two robots per decision, this episode only
    assert metrics["top_candidate_prob_mean"] == pytest.approx(top.mean())
    assert metrics["top_candidate_prob_min"] == pytest.approx(top.min())
    assert (
        "top_candidate_prob_mean" not in run_episode(plain, _greedy_policy(plain), seed=1).metrics
    )


def _greedy_policy(env: Any) -> MacroPolicy:
    return MacroPolicy(env, _greedy_rule, period_s=1.0, cell=1.0, candidates=4)


def test_macro_config_errors_name_the_field(small_scenario: ScenarioConfig, tmp_path: Path) -> None:
    from train.config import TrainConfigError

    raw = _tiny_macro(small_scenario, tmp_path)
    with pytest.raises(TrainConfigError, match=r"macro\.period_s must be a multiple"):
        load_train_config(raw, {"env.macro.period_s": 0.3})
    with pytest.raises(TrainConfigError, match="allocation_channel"):
        load_train_config(raw, {"env.allocation_channel": True})
    mixed = load_train_config(raw, {"env.controlled": ["robot_0"], "env.teammates": "random"})
    assert mixed.env.scripted == ("robot_1",) and mixed.n_slots == 2  # 2 copies x 1 learner
    with pytest.raises(TrainConfigError, match="best_mode"):
        load_train_config(raw, {"eval.modes": ["sampled"]})


def test_macro_greedy_method_takes_the_top_candidate() -> None:
    from acp_env.policies import available_policies, make_policy

    assert "macro_greedy" in available_policies()
    env = _env(**{"episode.max_time": 20.0})
    greedy = make_policy("macro_greedy", env, candidates=4)
    result = run_episode(env, greedy, seed=5).metrics
    rule = MacroPolicy(env, lambda b: np.zeros(len(b["state"]), int), candidates=4)
    assert (
        run_episode(env, rule, seed=5).metrics["final_accessible_mass"]
        == (result["final_accessible_mass"])
    )
    assert result["n_decisions"] == 10 and result["top_candidate_frac"] == 1.0
    with pytest.raises(ValueError, match="ranked candidates"):
        make_policy("macro_greedy", env, candidates=None)


def test_mixed_team_macro_robot_beside_scripted_teammates() -> None:
    env = _env(**{"episode.max_time": 20.0})
    rule = MacroPolicy(
        env,
        _greedy_rule,
        controlled=["robot_0"],
        teammates="pf_dwaa",
        teammate_options={"reachable_only": True},
        candidates=8,
    )
    obs, infos = env.reset(seed=4)
    rule.reset(seed=4)
    for _ in range(rule.controller.steps_per_decision):  # one period: the teammates plan
        actions = rule.act(obs, infos)
        assert set(actions) == set(env.agents)
        obs, _, _, _, infos = env.step(actions)
    assert np.all(rule.controller.goal_cells[1:] == -1)  # not yet seen by a decision
    rule.act(obs, infos)  # the second decision sees the goals of the teammates' last plans
    # the scripted robots' goals (their paths' ends) are in the learner's observation
    assert np.all(rule.controller.goal_cells[1:] >= 0)
    first = run_episode(env, rule, seed=9).metrics
    assert first["n_decisions"] == 10 and "mean_plan_ms" in first  # the teammates' metrics
    assert run_episode(env, rule, seed=9).metrics["team_return"] == first["team_return"]
    with pytest.raises(ValueError, match="controlled"):
        MacroPolicy(env, _greedy_rule, controlled=["robot_9"])


def test_macro_env_over_a_mixed_team_steps_the_scripted_robots_inside_the_period() -> None:
    scripted = ["robot_1", "robot_2", "robot_3"]
    options = {"reachable_only": True}
    parallel_api_test(
        MacroActionEnv(MixedTeamEnv(_env(), scripted, "pf_dwaa", options), period_s=1.0),
        num_cycles=5,
    )
    env = MacroActionEnv(MixedTeamEnv(_env(), scripted, "pf_dwaa", options), period_s=1.0)
    obs, _ = env.reset(seed=3)
    assert list(obs) == env.possible_agents == ["robot_0"]
    assert np.all(env.controller.goal_cells == -1)
    start = env.unwrapped.robot_positions.copy()
    obs, rewards, _, _, infos = env.step({"robot_0": 0})
    assert set(obs) == set(rewards) == {"robot_0"} and infos["robot_0"]["macro_env_steps"] == 5
    moved = np.linalg.norm(env.unwrapped.robot_positions - start, axis=1)
    assert np.all(moved > 0)  # the learner and its three PF-DWAA teammates moved
    # feature 4 of the learner's goals: the teammates' current goals (their paths' ends)
    assert np.all(env.controller.goal_cells[1:] >= 0)
    goals = env.controller.goal_cells[1:]
    counts = np.bincount(goals, minlength=env.controller.grid.n_goals) / 3
    assert np.allclose(obs["robot_0"]["goals"][:, 4], counts[env.controller.candidates[0]])
    with pytest.raises(ValueError, match="every live robot"):
        env.step({"robot_0": 0, "robot_1": 0})


def test_macro_policy_beside_teammates_replays_the_mixed_wrapper_episode() -> None:
    """A learner among scripted teammates: MacroPolicy in the plain env sees and does what
    MacroActionEnv(MixedTeamEnv(...)) does, step for step (lawnmower teammates: no RNG)."""
    overrides = {"episode.max_time": 30.0}
    mixed = MixedTeamEnv(_env(**overrides), ["robot_1", "robot_3"], "lawnmower")
    wrapped = MacroActionEnv(mixed, period_s=1.0, candidates=8)
    obs, _ = wrapped.reset(seed=5)
    while wrapped.agents:
        live = list(wrapped.agents)
        batch = {k: np.stack([obs[a][k] for a in live]) for k in ("goals", "state")}
        chosen = _greedy_rule(batch)
        obs, _, _, _, _ = wrapped.step({a: int(chosen[j]) for j, a in enumerate(live)})
    plain = _env(**overrides)
    policy = MacroPolicy(
        plain,
        _greedy_rule,
        controlled=["robot_0", "robot_2"],
        teammates="lawnmower",
        period_s=1.0,
        candidates=8,
    )
    result = run_episode(plain, policy, 5)
    expected = wrapped.unwrapped.last_episode_metrics
    for key in ("steps", "final_accessible_mass", "collisions_robot_robot", "completion_time_s"):
        assert result.metrics[key] == expected[key]
    assert result.metrics["n_decisions"] == 30


@pytest.mark.parametrize(
    ("name", "term"), [("no_time", "reward.time"), ("no_contact", "reward.collision")]
)
def test_reward_ablations_remove_one_term_on_the_main_runs_schedule(name: str, term: str) -> None:
    from acp_env.config import config_dir

    main = load_train_config(config_dir() / "train" / "ablations" / "coarse.yaml")
    ablation = load_train_config(config_dir() / "train" / "ablations" / f"{name}.yaml")
    changed = {
        k for k in main.env.overrides if main.env.overrides[k] != ablation.env.overrides.get(k)
    }
    assert changed == {term} and ablation.env.overrides[term] == 0.0
    assert ablation.env.macro == main.env.macro and ablation.policy == main.policy
    assert ablation.seed == main.seed and ablation.env.copies == main.env.copies
    # the learning rate at each of the ablation's steps is the main run's at the same step
    a, m = ablation.hyperparameters, main.hyperparameters
    fraction = ablation.total_steps / main.total_steps
    expected_end = m.learning_rate + fraction * (m.learning_rate_end - m.learning_rate)
    assert a.learning_rate == m.learning_rate
    assert a.learning_rate_end == pytest.approx(expected_end, rel=1e-4)


def test_eval_modes_and_the_former_deterministic_flag(
    small_scenario: ScenarioConfig, tmp_path: Path
) -> None:
    raw = _tiny_macro(small_scenario, tmp_path)
    assert load_train_config(raw).eval.modes == ("mean", "sampled")
    sampled = load_train_config(raw, {"eval.deterministic": False}).eval
    assert sampled.modes == ("sampled",) and sampled.best_mode == "sampled"
    assert load_train_config(raw, {"eval.deterministic": True}).eval.modes == ("mean",)
    from train.config import TrainConfigError

    with pytest.raises(TrainConfigError, match="not both"):
        load_train_config(raw, {"eval.deterministic": True, "eval.modes": ["mean"]})


def test_action_space_ablation_only_unranks_the_candidates() -> None:
    from acp_env.config import config_dir

    main = load_train_config(config_dir() / "train" / "ablations" / "coarse.yaml")
    grid = load_train_config(config_dir() / "train" / "ablations" / "grid.yaml")
    assert grid.env.macro is not None and main.env.macro is not None
    assert grid.env.macro.candidates is None and main.env.macro.candidates == 8
    assert grid.env.overrides == main.env.overrides and grid.policy == main.policy


# ---------------------------------------------------------------------- per-robot credit


def test_credit_shares_are_each_robots_marginal_removal() -> None:
    env = MacroActionEnv(_env(), period_s=0.6, cell=1.2, credit=1.0)
    env.reset(seed=5)
    base = env.unwrapped
    positions = np.array([[1.0, 1.0], [1.05, 1.0], [4.0, 2.0], [5.5, 0.5]])
    weights = np.full(len(positions), 0.25)
    base.world.positions[:] = positions  # robots 0, 1 on the first particle, 2 on the third
    base._readings[:] = False
    s = env.shares(positions, weights)
    q = np.array(
        [
            (base.sensor.detection_probability(p, positions) - base.sensor.fp)
            / (1 - base.sensor.fp)
            for p in positions
        ]
    ).clip(0, 1)
    removed = np.sum(weights * (1 - np.prod(1 - q, axis=0)))
    for i in range(4):
        alone = np.sum(weights * q[i] * np.prod(np.delete(1 - q, i, axis=0), axis=0))
        assert s[i] == pytest.approx(alone / removed)
    assert s.sum() <= 1.0 + 1e-12 and s[2] > s[0] and s[0] == pytest.approx(s[1], rel=0.2)
    base._readings[2] = True  # a detecting robot removes no mass: no share
    assert env.shares(positions, weights)[2] == 0.0


def test_credit_splits_only_the_mass_term_and_leaves_the_episode_unchanged() -> None:
    scenario = {"reward.accessible_mass": 100.0, "reward.time": 0.5}
    team = MacroActionEnv(_env(**scenario), period_s=0.6, cell=1.2)
    mine = MacroActionEnv(_env(**scenario), period_s=0.6, cell=1.2, credit=1.0)
    half = MacroActionEnv(_env(**scenario), period_s=0.6, cell=1.2, credit=0.5)
    for env in (team, mine, half):
        env.reset(seed=2)
    differs = False
    while team.agents:
        acts = dict.fromkeys(team.agents, 0)
        obs_t, r_t, *_ = team.step(acts)
        obs_m, r_m, *_ = mine.step(acts)
        _, r_h, *_ = half.step(acts)
        for a in r_t:
            assert r_h[a] == pytest.approx(0.5 * (r_t[a] + r_m[a]))
        differs |= any(abs(r_m[a] - r_t[a]) > 1e-9 for a in r_t)
        assert all(np.array_equal(obs_t[a]["goals"], obs_m[a]["goals"]) for a in obs_t)
    assert differs and mine.agents == [] and half.agents == []
    assert team.unwrapped.episode_metrics() == mine.unwrapped.episode_metrics()
    with pytest.raises(ValueError, match="credit"):
        MacroActionEnv(_env(), credit=1.5)


# ---------------------------------------------------------------------- centralised critic


def test_critic_state_key_describes_the_team() -> None:
    env = MacroActionEnv(_env(), period_s=0.6, cell=1.2, critic_state=True)
    obs, _ = env.reset(seed=4)
    g, m = env.controller.grid.n_goals, env.controller.m
    assert env.observation_space("robot_0")["team"].shape == (g + 5 * m,)
    for i, agent in enumerate(env.agents):
        team = obs[agent]["team"]
        assert env.observation_space(agent).contains(obs[agent])
        np.testing.assert_array_equal(team[g + 4 * m :], np.eye(m)[i])
        np.testing.assert_array_equal(team[: g + 4 * m], obs["robot_0"]["team"][: g + 4 * m])
    total, _ = env.controller._belief_masses()
    np.testing.assert_allclose(obs["robot_0"]["team"][:g], total, atol=1e-6)
    plain = MacroActionEnv(_env(), period_s=0.6, cell=1.2)
    assert "team" not in plain.reset(seed=4)[0]["robot_0"]


def test_central_critic_acts_on_the_robots_own_observation(
    small_scenario: ScenarioConfig, tmp_path: Path
) -> None:
    import torch

    from train.central import CentralCriticPolicy
    from train.config import TrainConfigError
    from train.trainer import _fresh, make_vec_env

    raw = _tiny_macro(small_scenario, tmp_path)
    central = {"env.macro.critic_state": True, "policy.critic": "central", "eval.every": 0}
    cfg = load_train_config(raw, {**central, "policy.top_candidate_prior": 0.7})
    venv = make_vec_env(cfg)
    venv.seed(0)
    model = _fresh(cfg, venv)
    assert isinstance(model.policy, CentralCriticPolicy)
    obs = venv.reset()
    venv.close()
    torch.manual_seed(0)
    for p in model.policy.parameters():  # move off the initialisation: every weight matters
        p.data.add_(0.3 * torch.randn_like(p))
    other = {**obs, "team": np.random.default_rng(0).random(obs["team"].shape).astype(np.float32)}
    with torch.no_grad():
        t, _ = model.policy.obs_to_tensor(obs)
        u, _ = model.policy.obs_to_tensor(other)
        probs = model.policy.get_distribution(t).distribution.probs
        values = model.policy.predict_values(t)
        assert torch.equal(probs, model.policy.get_distribution(u).distribution.probs)
        assert not torch.allclose(values, model.policy.predict_values(u))
    result = train(load_train_config(raw, central), tmp_path / "run")
    env = acp_env.parallel_env(small_scenario, overrides={"episode.max_time": 20.0})
    policy = make_sb3_policy(env, model=result.model_path)
    assert isinstance(policy, MacroPolicy) and policy.controller.critic_state
    assert run_episode(env, policy, seed=7).metrics["n_decisions"] == 20
    with pytest.raises(TrainConfigError, match="critic_state"):
        load_train_config(raw, {"policy.critic": "central"})


@pytest.mark.parametrize(
    ("name", "term"),
    [
        ("macro_short", None),
        ("macro_no_time", "reward.time"),
        ("macro_no_contact", "reward.collision"),
    ],
)
def test_reward_ablations_of_the_chosen_design_remove_one_term(name: str, term: str | None) -> None:
    from acp_env.config import config_dir

    main = load_train_config(config_dir() / "train" / "macro_two_rooms.yaml")
    ablation = load_train_config(config_dir() / "train" / "ablations" / f"{name}.yaml")
    changed = {
        k for k in main.env.overrides if main.env.overrides[k] != ablation.env.overrides.get(k)
    }
    assert changed == ({term} if term else set())
    if term:
        assert ablation.env.overrides[term] == 0.0
    assert ablation.env.macro == main.env.macro and ablation.policy == main.policy
    assert ablation.seed == main.seed and ablation.env.copies == main.env.copies
    assert ablation.eval.modes == ("mean", "sampled") and ablation.eval.first_seed == 1_000_000
    a, m = ablation.hyperparameters, main.hyperparameters
    assert a.model_dump(exclude={"learning_rate_end"}) == m.model_dump(
        exclude={"learning_rate_end"}
    )
    fraction = ablation.total_steps / main.total_steps
    expected_end = m.learning_rate + fraction * (m.learning_rate_end - m.learning_rate)
    assert a.learning_rate_end == pytest.approx(expected_end, rel=1e-4)


@pytest.mark.parametrize(
    ("name", "credit", "central", "gamma"),
    [
        ("learn_prior06", 0.0, False, 0.994),
        ("learn_credit", 1.0, False, 0.994),
        ("learn_credit_g097", 1.0, False, 0.97),
        ("learn_central_credit", 1.0, True, 0.994),
    ],
)
def test_learning_runs_change_only_their_levers(
    name: str, credit: float, central: bool, gamma: float
) -> None:
    from acp_env.config import config_dir

    main = load_train_config(config_dir() / "train" / "macro_two_rooms.yaml")
    run = load_train_config(config_dir() / "train" / "ablations" / f"{name}.yaml")
    assert run.env.overrides == main.env.overrides and run.seed == main.seed
    assert run.env.macro is not None and main.env.macro is not None
    assert run.env.macro.model_dump(exclude={"credit", "critic_state"}) == (
        main.env.macro.model_dump(exclude={"credit", "critic_state"})
    )
    assert run.env.macro.credit == credit and run.env.macro.critic_state == central
    assert run.policy.critic == ("central" if central else "shared")
    assert run.policy.top_candidate_prior == 0.6 and run.hyperparameters.gamma == gamma
    assert run.hyperparameters.learning_rate == 3e-4
    assert run.eval.reference == "macro_greedy" and run.eval.modes == ("mean", "sampled")
