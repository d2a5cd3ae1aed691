"""TorchRL: ``PettingZooWrapper`` + ``check_env_specs`` + a 50-step rollout across episode ends."""

from __future__ import annotations

import numpy as np
from integration_helpers import require

import acp_env

torch = require("torch")
libs = require("torchrl.envs.libs.pettingzoo")
utils = require("torchrl.envs.utils")

INFO_KEYS = {
    "reading",
    "detected",
    "collisions_robot_robot",
    "collisions_robot_wall",
    "entropy",
    "accessible_mass",
    "pf_collapse",
}


def test_pettingzoo_wrapper_specs_and_rollout(tiny_env: acp_env.ACPParallelEnv) -> None:
    env = libs.PettingZooWrapper(env=tiny_env, return_state=True)
    assert env.group_map == {"robot": ["robot_0", "robot_1"]}
    utils.check_env_specs(env, seed=0)
    td = env.rollout(50, break_when_any_done=False)  # 10 steps an episode: 5 episodes
    assert td.batch_size == torch.Size([50])
    robots = td["next", "robot"]
    assert set(robots["info"].keys()) == INFO_KEYS
    assert robots["observation", "belief"].shape[:2] == (50, 2)
    assert td["next", "state"].shape == (50, *tiny_env.state_space.shape)
    truncated = td["next", "truncated"].squeeze(-1).numpy()
    assert np.flatnonzero(truncated).tolist() == [9, 19, 29, 39, 49]
    assert not td["next", "terminated"].any()
