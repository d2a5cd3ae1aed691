"""Tests of acp_env.policies: the Policy protocol, the entry-point registry, RandomPolicy.

(Named test_policy_registry.py, not test_policies.py: tests/ is not a package, so two test
files with one basename, here and in tests/baselines/, would clash.)
"""

from __future__ import annotations

import numpy as np
import pytest

import acp_env
from acp_env.policies import (
    ENTRY_POINT_GROUP,
    Policy,
    RandomPolicy,
    available_policies,
    make_policy,
)


@pytest.fixture
def env() -> acp_env.ACPParallelEnv:
    return acp_env.parallel_env("two_rooms", **{"filter.n_particles": 50})


def test_random_is_registered_through_entry_points(env: acp_env.ACPParallelEnv) -> None:
    assert ENTRY_POINT_GROUP == "acp_env.policies"
    assert "random" in available_policies()
    policy = make_policy("random", env, seed=0)
    assert isinstance(policy, RandomPolicy) and isinstance(policy, Policy)
    obs, infos = env.reset(seed=0)
    policy.reset(seed=0)
    actions = policy.act(obs, infos)
    assert set(actions) == set(env.agents)
    for agent, action in actions.items():
        assert env.action_space(agent).contains(action)
    env.step(actions)


def test_unknown_policy_lists_the_registered_names(env: acp_env.ACPParallelEnv) -> None:
    with pytest.raises(ValueError, match=r"unknown policy 'nope'.*'random'.*acp_env\.policies"):
        make_policy("nope", env)


def test_unknown_options_are_a_value_error(env: acp_env.ACPParallelEnv) -> None:
    with pytest.raises(ValueError, match=r"policy 'random' does not accept options \['horizon'\]"):
        make_policy("random", env, horizon=20)
    with pytest.raises(ValueError, match="hold_s"):
        make_policy("random", env, hold_s=0.0)


def _actions(policy: RandomPolicy, env: acp_env.ACPParallelEnv, n: int) -> list[np.ndarray]:
    obs, infos = env.reset(seed=0)
    out = []
    for _ in range(n):
        actions = policy.act(obs, infos)
        out.append(np.stack([actions[a] for a in env.possible_agents]))
        obs, _, _, _, infos = env.step(actions)
    return out


def test_random_policy_is_reproducible_and_holds_its_command(env: acp_env.ACPParallelEnv) -> None:
    hold = 5  # hold_s = 1 s at dt = 0.2 s
    a = _actions(RandomPolicy(env, seed=3), env, 12)
    b = _actions(RandomPolicy(env, seed=3), env, 12)
    c = _actions(RandomPolicy(env, seed=4), env, 12)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0], c[0])
    for k in range(12):
        assert np.array_equal(a[k], a[k - k % hold])  # constant within a hold period
    assert not np.array_equal(a[0], a[hold])
    assert a[0].dtype == np.float32 and np.abs(np.stack(a)).max() <= 1.0
    # reset(seed) replays, also mid-hold
    policy = RandomPolicy(env, seed=9)
    _actions(policy, env, 3)
    policy.reset(seed=3)
    assert all(np.array_equal(x, y) for x, y in zip(_actions(policy, env, 6), a[:6], strict=True))
    # i.i.d. commands every step with hold_s = dt
    iid = _actions(RandomPolicy(env, seed=1, hold_s=0.2), env, 3)
    assert not np.array_equal(iid[0], iid[1]) and not np.array_equal(iid[1], iid[2])


def test_random_policy_acts_only_for_the_agents_it_is_given(env: acp_env.ACPParallelEnv) -> None:
    obs, infos = env.reset(seed=0)
    policy = RandomPolicy(env, seed=0)
    subset = {a: obs[a] for a in ["robot_1", "robot_3"]}
    assert set(policy.act(subset, infos)) == {"robot_1", "robot_3"}
