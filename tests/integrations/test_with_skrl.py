"""skrl: its PettingZoo wrapper (torch tensors in and out, flattened observations, ``state()``)."""

from __future__ import annotations

import numpy as np
from integration_helpers import require

import acp_env

torch = require("torch")
skrl_wrappers = require("skrl.envs.wrappers.torch")


def test_pettingzoo_wrapper_steps_to_the_episode_end(tiny_env: acp_env.ACPParallelEnv) -> None:
    env = skrl_wrappers.wrap_env(tiny_env, wrapper="pettingzoo")
    assert env.possible_agents == ["robot_0", "robot_1"]
    size = sum(int(np.prod(s.shape)) for s in tiny_env.observation_space("robot_0").values())
    observations, infos = env.reset()
    assert {a: o.shape for a, o in observations.items()} == {
        "robot_0": (1, size),
        "robot_1": (1, size),
    }
    assert infos["robot_0"]["pf_collapse"] == 0
    for step in range(1, 11):
        actions = {a: torch.zeros((1, 2)) for a in env.possible_agents}
        observations, rewards, terminated, truncated, infos = env.step(actions)
        assert rewards["robot_0"].shape == (1, 1)
        assert bool(truncated["robot_0"]) == (step == 10) and not bool(terminated["robot_1"])
    states = env.state()  # the global state, once per agent
    assert {a: s.shape for a, s in states.items()} == {
        a: (1, tiny_env.state_space.shape[0]) for a in env.possible_agents
    }
    np.testing.assert_array_equal(states["robot_0"].numpy()[0], tiny_env.state())
    observations, _ = env.reset()
    assert set(observations) == set(env.possible_agents)
