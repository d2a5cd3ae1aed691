"""The parameter-sharing VecEnv adapter: seeding, episode ends, SB3 wrappers, worker processes."""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3 import PPO
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecCheckNan, VecMonitor, VecNormalize

from acp_env.config import ScenarioConfig, load_scenario
from train.features import BeliefCNN
from train.vec_env import SharedPolicyVecEnv, SubprocSharedPolicyVecEnv, TeamSpec

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")


@pytest.fixture
def spec(small_scenario: ScenarioConfig) -> TeamSpec:
    """Two robots, 300 particles, 1 s episodes (5 steps of 0.2 s)."""
    return TeamSpec(load_scenario(small_scenario, overrides={"episode.max_time": 1.0}))


def _equal(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    return set(a) == set(b) and all(np.array_equal(a[k], b[k]) for k in a)


def test_slots_and_spaces(spec: TeamSpec) -> None:
    venv = SharedPolicyVecEnv(spec, n_copies=3)
    assert venv.n_agents == 2 and venv.num_envs == 6
    obs = venv.reset()
    assert obs["belief"].shape == (6, *venv.observation_space["belief"].shape)
    assert obs["state"].shape == (6, 8) and obs["belief"].dtype == np.float32
    # slot k*m + i is robot i of copy k: the "self" channel differs between a copy's robots
    assert not np.array_equal(obs["belief"][0, 3], obs["belief"][1, 3])
    venv.close()


def test_seed_gives_seed_plus_copy_and_reproduces(spec: TeamSpec) -> None:
    venv = SharedPolicyVecEnv(spec, n_copies=3)
    assert list(venv.seed(7)) == [7, 7, 8, 8, 9, 9]
    first = venv.reset()
    assert venv._seeds == [None] * 6  # used once, as SB3 does
    venv.seed(7)
    again = venv.reset()
    assert _equal(first, again)
    # distinct copies: the particle filters (channel 0) start differently
    beliefs = first["belief"][::2, 0]
    assert not np.array_equal(beliefs[0], beliefs[1])
    assert not np.array_equal(beliefs[1], beliefs[2])
    # and a copy reset with seed s equals a fresh copy 0 seeded with s
    other = SharedPolicyVecEnv(spec, n_copies=1)
    other.seed(8)
    assert _equal(other.reset(), {k: v[2:4] for k, v in first.items()})
    venv.close()
    other.close()


def test_episode_end_keeps_final_info_and_resets(spec: TeamSpec) -> None:
    venv = SharedPolicyVecEnv(spec, n_copies=2)
    venv.seed(0)
    venv.reset()
    actions = np.zeros((4, 2), np.float32)
    for _ in range(4):
        _, rewards, dones, infos = venv.step(actions)
        assert not dones.any() and rewards.dtype == np.float32
        assert all(not info["TimeLimit.truncated"] for info in infos)
    obs, rewards, dones, infos = venv.step(actions)  # the 5th step: 1 s, truncated
    assert dones.all()
    for slot, info in enumerate(infos):
        assert info["TimeLimit.truncated"] is True
        assert "episode" not in info  # SB3's VecMonitor owns that key
        assert info["episode_metrics"]["steps"] == 5
        terminal = info["terminal_observation"]
        assert terminal["state"][7] == pytest.approx(1.0)  # time fraction at the end
        assert obs["state"][slot, 7] == 0.0  # ...while obs is the new episode's
        assert "episode_metrics" not in venv.reset_infos[slot]
    assert rewards[0] == rewards[1]  # the team reward for both robots of copy 0


def test_subprocess_matches_in_process(spec: TeamSpec) -> None:
    local = SharedPolicyVecEnv(spec, n_copies=3)
    remote = SubprocSharedPolicyVecEnv(spec, n_copies=3, n_workers=2)
    try:
        assert [len(c) for c in remote.chunks] == [2, 1]
        for venv in (local, remote):
            venv.seed(11)
        assert _equal(local.reset(), remote.reset())
        rng = np.random.default_rng(0)
        for _ in range(7):  # across an episode end
            actions = rng.uniform(-1, 1, (6, 2)).astype(np.float32)
            a, b = local.step(actions), remote.step(actions)
            assert _equal(a[0], b[0])
            np.testing.assert_array_equal(a[1], b[1])
            np.testing.assert_array_equal(a[2], b[2])
        assert remote.get_attr("n_robots") == [2] * 6
        assert remote.get_attr("sim_time", indices=[5])[0] == pytest.approx(0.4)
        states = remote.env_method("state", indices=[0, 1, 4])
        assert np.array_equal(states[0], states[1]) and not np.array_equal(states[0], states[2])
    finally:
        local.close()
        remote.close()


def test_worker_exception_is_raised_not_hung(spec: TeamSpec) -> None:
    venv = SubprocSharedPolicyVecEnv(spec, n_copies=2, n_workers=2)
    try:
        venv.reset()
        with pytest.raises(ValueError, match="not finite"):
            venv.step(np.full((4, 2), np.nan, np.float32))
        venv.reset()  # the workers are still alive and answer
    finally:
        venv.close()
    assert all(not p.is_alive() for p in venv._processes)


def test_vec_check_nan_catches_nan_actions(spec: TeamSpec) -> None:
    venv = VecCheckNan(SharedPolicyVecEnv(spec, n_copies=2), raise_exception=True)
    venv.reset()
    actions = np.zeros((4, 2), np.float32)
    actions[3, 1] = np.nan
    with pytest.raises(ValueError, match="nan"):
        venv.step(actions)


def test_sb3_wrappers_and_evaluate_policy(spec: TeamSpec) -> None:
    venv = VecNormalize(
        VecMonitor(SharedPolicyVecEnv(spec, n_copies=2)), norm_obs=True, norm_obs_keys=["state"]
    )
    model = PPO(
        "MultiInputPolicy",
        venv,
        n_steps=8,
        batch_size=16,
        n_epochs=1,
        seed=0,
        policy_kwargs={
            "features_extractor_class": BeliefCNN,
            "features_extractor_kwargs": {
                "channels": (2, 4),
                "pool": (2, 2),
                "features_dim": 8,
                "state_features": 4,
            },
            "net_arch": [8],
        },
    )
    model.learn(64)
    assert model.num_timesteps == 64
    assert len(model.ep_info_buffer) > 0 and "r" in model.ep_info_buffer[0]
    mean, std = evaluate_policy(model, venv, n_eval_episodes=4)
    assert np.isfinite(mean) and np.isfinite(std)
    venv.close()


def test_bad_arguments(spec: TeamSpec) -> None:
    with pytest.raises(ValueError, match="n_copies"):
        SharedPolicyVecEnv(spec, n_copies=0)
    with pytest.raises(ValueError, match="n_workers"):
        SubprocSharedPolicyVecEnv(spec, n_copies=1, n_workers=2)
