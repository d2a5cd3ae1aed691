"""SuperSuit's vector env (``pettingzoo_env_to_vec_env_v1`` + ``concat_vec_envs_v1``) + SB3 PPO.

Two SuperSuit 3.11 problems have workarounds pinned here (no upstream issue matches the first;
the second is SuperSuit issue #89, "Vector environments copies environment state", whose fix
made seeding the user's job):

- seeding through SuperSuit's SB3 wrapper fails: ``PPO(..., seed=s)`` and ``venv.reset(seed=s)``
  call ``ConcatVecEnv.seed``, which SuperSuit removed with the Gymnasium API
  (``AttributeError: 'ConcatVecEnv' object has no attribute 'seed'``). Build PPO without
  ``seed`` (``stable_baselines3.common.utils.set_random_seed(s)`` seeds torch) and seed the
  wrapped ``ConcatVecEnv`` instead: ``venv.venv.reset(seed=s)`` gives copy k the seed ``s + k``.
- unseeded, the copies are cloudpickled from one env and share its generator state: every copy
  plays the same episode. The seeded reset above also fixes that.

acp's own parameter-sharing adapter (``train.vec_env``, used by ``acp train``) has neither.
"""

from __future__ import annotations

import numpy as np
import pytest
from integration_helpers import require

import acp_env

ss = require("supersuit")
sb3 = require("stable_baselines3")
vec_env = require("stable_baselines3.common.vec_env")


def supersuit_venv(env: acp_env.ACPParallelEnv, copies: int = 2):
    venv = ss.pettingzoo_env_to_vec_env_v1(env)
    return ss.concat_vec_envs_v1(venv, copies, num_cpus=0, base_class="stable_baselines3")


def test_ppo_learns_a_few_hundred_steps(tiny_env: acp_env.ACPParallelEnv) -> None:
    inner = supersuit_venv(tiny_env)
    inner.venv.reset(seed=0)  # the seeding workaround (see the module docstring)
    venv = vec_env.VecMonitor(inner)
    assert venv.num_envs == 4  # 2 copies x 2 robots
    model = sb3.PPO("MultiInputPolicy", venv, n_steps=32, batch_size=64, n_epochs=1)
    model.learn(total_timesteps=256)
    assert model.num_timesteps == 256
    # VecMonitor's info["episode"] = {"r", "l", "t"} (acp's infos leave that key alone)
    episodes = list(model.ep_info_buffer)
    assert len(episodes) >= 4 and {e["l"] for e in episodes} == {10}


def test_seeded_copies_differ_and_seeding_through_ppo_still_fails(
    tiny_env: acp_env.ACPParallelEnv,
) -> None:
    venv = supersuit_venv(tiny_env)
    unseeded = venv.reset()
    np.testing.assert_array_equal(unseeded["belief"][0], unseeded["belief"][2])  # issue #89
    obs, _ = venv.venv.reset(seed=0)
    assert not np.array_equal(obs["belief"][0], obs["belief"][2])  # copy 0 vs copy 1, robot 0
    later = venv.reset()  # as PPO.learn resets: each copy continues its own generator
    assert not np.array_equal(later["belief"][0], later["belief"][2])
    again = supersuit_venv(acp_env.parallel_env(tiny_env.config))
    np.testing.assert_array_equal(again.venv.reset(seed=0)[0]["belief"], obs["belief"])
    # the upstream bug the workaround avoids: when these stop raising, drop the workaround
    with pytest.raises(AttributeError, match="'ConcatVecEnv' object has no attribute 'seed'"):
        venv.reset(seed=0)
    with pytest.raises(AttributeError, match="'ConcatVecEnv' object has no attribute 'seed'"):
        sb3.PPO("MultiInputPolicy", venv, n_steps=32, seed=0)
