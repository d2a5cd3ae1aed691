"""Mixed teams, the allocation channel and the single-agent Gymnasium env."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import acp_env
import train
from acp_env.config import ScenarioConfig
from acp_env.policies import available_policies
from baselines.allocation import consistent_owners
from train.wrappers import AllocationChannel, MixedTeamEnv, SingleRobotEnv

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")

needs_pf_dwaa = pytest.mark.skipif(
    "pf_dwaa" not in available_policies(), reason="pf_dwaa is not registered"
)


def _rollout(env: MixedTeamEnv, seed: int, steps: int) -> list[np.ndarray]:
    env.reset(seed=seed)
    rng = np.random.default_rng(1)
    states = []
    for _ in range(steps):
        env.step({a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents})
        states.append(env.unwrapped.robot_positions.copy())
    return states


def test_mixed_team_exposes_only_learners(small_scenario: ScenarioConfig) -> None:
    env = MixedTeamEnv(
        acp_env.ACPParallelEnv(small_scenario), scripted=["robot_0"], teammates="random"
    )
    assert env.possible_agents == ["robot_1"] and env.scripted == ["robot_0"]
    obs, infos = env.reset(seed=0)
    assert set(obs) == set(infos) == {"robot_1"}
    start = env.unwrapped.robot_positions.copy()
    obs, rewards, terms, truncs, infos = env.step({"robot_1": np.zeros(2, np.float32)})
    assert set(obs) == set(rewards) == set(terms) == set(truncs) == {"robot_1"}
    moved = np.hypot(*(env.unwrapped.robot_positions - start).T)
    assert moved[0] > 0.01  # the scripted robot is driven by its policy
    assert moved[1] < 0.05  # the learner was told to stand still
    with pytest.raises(ValueError, match="scripted robot"):
        env.step({"robot_0": np.zeros(2, np.float32), "robot_1": np.zeros(2, np.float32)})


def test_mixed_team_is_reproducible(small_scenario: ScenarioConfig) -> None:
    env = MixedTeamEnv(acp_env.ACPParallelEnv(small_scenario), ["robot_1"], "random")
    a, b = _rollout(env, 3, 10), _rollout(env, 3, 10)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    c = _rollout(env, 4, 10)
    assert not all(np.array_equal(x, y) for x, y in zip(a, c, strict=True))


def test_mixed_team_bad_arguments(small_scenario: ScenarioConfig) -> None:
    base = acp_env.ACPParallelEnv(small_scenario)
    with pytest.raises(ValueError, match="unknown robot"):
        MixedTeamEnv(base, ["robot_7"], "random")
    with pytest.raises(ValueError, match="at least one must learn"):
        MixedTeamEnv(base, ["robot_0", "robot_1"], "random")


@pytest.mark.parametrize("variant", ["consistent", "paper"])
def test_allocation_channel(small_scenario: ScenarioConfig, variant: str) -> None:
    env = AllocationChannel(acp_env.ACPParallelEnv(small_scenario), variant)  # type: ignore[arg-type]
    obs, _ = env.reset(seed=0)
    for _ in range(3):
        obs, *_ = env.step({a: np.array([0.5, 0.2], np.float32) for a in env.agents})
    for agent, o in obs.items():
        assert o["belief"].shape[0] == 5
        assert o in env.observation_space(agent)
        mine = o["belief"][4]
        assert mine.max() == pytest.approx(1.0)
        assert np.all(o["belief"][0][mine > 0] > 0)  # a subset of the belief's support
    if variant == "consistent":  # a partition: the robots' cells together are the belief's
        pf = env.unwrapped.belief
        owners = consistent_owners(pf.positions, pf.weights, 2, (-25.0, 0.0), (25.0, 0.0))
        assert set(np.unique(owners)) == {0, 1}
        union = (obs["robot_0"]["belief"][4] > 0) | (obs["robot_1"]["belief"][4] > 0)
        np.testing.assert_array_equal(union, obs["robot_0"]["belief"][0] > 0)


def test_single_robot_env_passes_checkers(small_scenario: ScenarioConfig) -> None:
    env = SingleRobotEnv(small_scenario, controlled="robot_1", teammates="random")
    gym_check_env(env, skip_render_check=True)
    sb3_check_env(env)
    assert env.observation_space["belief"].shape[0] == 4


def test_single_robot_env_registered(small_scenario: ScenarioConfig) -> None:
    assert train.SINGLE_ROBOT_ID in gymnasium.registry
    env = gymnasium.make(
        train.SINGLE_ROBOT_ID,
        scenario=small_scenario,
        teammates="random",
        allocation_channel=True,
        overrides={"episode.max_time": 1.0},
    )
    obs, _ = env.reset(seed=0)
    assert obs["belief"].shape[0] == 5
    for _ in range(5):
        obs, _, terminated, truncated, info = env.step(env.action_space.sample())
    assert truncated and not terminated
    assert "episode" not in info and info["episode_metrics"]["steps"] == 5
    assert info["episode_metrics"] == env.unwrapped.team.unwrapped.last_episode_metrics
    env.close()


@needs_pf_dwaa
def test_single_robot_env_with_dwaa_teammates(small_scenario: ScenarioConfig) -> None:
    env = SingleRobotEnv(
        small_scenario,
        controlled="robot_0",
        teammates="pf_dwaa",
        teammate_options={"horizon": 5, "n_iterations": 30},
    )
    gym_check_env(env, skip_render_check=True)


def test_single_robot_macro_env_passes_checkers(small_scenario: ScenarioConfig) -> None:
    macro = {"period_s": 1.0, "cell": 1.0, "candidates": 4}
    env = SingleRobotEnv(small_scenario, controlled="robot_1", teammates="random", macro=macro)
    gym_check_env(env, skip_render_check=True)
    sb3_check_env(env)
    assert env.action_space == gymnasium.spaces.Discrete(4)
    assert env.observation_space["goals"].shape == (4, 10)
    env.reset(seed=0)
    start = env.team.unwrapped.robot_positions.copy()
    _, _, _, _, info = env.step(0)
    assert info["macro_env_steps"] == 5  # one decision = 1 s = 5 env steps, teammates included
    moved = np.linalg.norm(env.team.unwrapped.robot_positions - start, axis=1)
    assert moved[0] > 0 and moved[1] > 0  # a scripted teammate and the learner both moved
    with pytest.raises(ValueError, match="allocation raster"):
        SingleRobotEnv(small_scenario, teammates="random", macro=macro, allocation_channel=True)


def test_wrappers_answer_their_own_spaces(small_scenario: ScenarioConfig) -> None:
    """MixedTeamEnv, AllocationChannel and MacroActionEnv share SpacesWrapper's accessors."""
    from train.macro import MacroActionEnv
    from train.wrappers import SpacesWrapper

    base = acp_env.parallel_env(small_scenario)
    mixed = MixedTeamEnv(base, ["robot_0"], "random")
    macro = MacroActionEnv(
        MixedTeamEnv(acp_env.parallel_env(small_scenario), ["robot_0"], "random")
    )
    channel = AllocationChannel(acp_env.parallel_env(small_scenario))
    for env in (mixed, macro, channel):
        assert isinstance(env, SpacesWrapper)
        for a in env.possible_agents:
            assert env.observation_space(a) is env.observation_spaces[a]
            assert env.action_space(a) is env.action_spaces[a]
    assert mixed.possible_agents == macro.possible_agents == ["robot_1"]
    assert channel.observation_space("robot_0")["belief"].shape[0] == 5
    assert channel.action_space("robot_0") == base.action_space("robot_0")


def test_single_robot_env_bad_robot(small_scenario: ScenarioConfig) -> None:
    with pytest.raises(ValueError, match="unknown robot"):
        SingleRobotEnv(small_scenario, controlled="robot_5", teammates="random")
