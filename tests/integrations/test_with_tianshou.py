"""Tianshou 2.x: ``PettingZooEnv`` (on the AEC env) + ``Collector``.

One env copy and a plain ``ReplayBuffer``: Tianshou's ``VectorReplayBuffer`` (needed for several
copies) JIT-compiles its numba kernels on creation, about 20 s here, which says nothing about acp.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from integration_helpers import require

import acp_env
from acp_env.config import ScenarioConfig

ts_env = require("tianshou.env")
ts_data = require("tianshou.data")
ts_base = require("tianshou.algorithm.algorithm_base")
ts_marl = require("tianshou.algorithm.multiagent.marl")


class UniformPolicy(ts_base.Policy):
    """Uniform actions in [-1, 1]^2, one generator per policy (no global RNG)."""

    def __init__(self, action_space: Any, seed: int) -> None:
        super().__init__(action_space=action_space)
        self.rng = np.random.default_rng(seed)

    def forward(self, batch: Any, state: Any = None, **kwargs: Any) -> Any:
        return ts_data.Batch(act=self.rng.uniform(-1, 1, (len(batch), 2)).astype(np.float32))


def test_collector_runs_whole_episodes(small_scenario: ScenarioConfig) -> None:
    def make() -> Any:
        return ts_env.PettingZooEnv(acp_env.env(small_scenario, max_cycles=10))

    env = make()
    assert env.agents == ["robot_0", "robot_1"]
    policy = ts_marl.MultiAgentPolicy(
        {a: UniformPolicy(env.action_space, seed=i) for i, a in enumerate(env.agents)}
    )
    venv = ts_env.DummyVectorEnv([make])
    venv.seed([0])
    collector = ts_data.Collector(policy, venv, ts_data.ReplayBuffer(100))
    stats = collector.collect(n_step=60, reset_before_collect=True)
    # AEC: one step per robot turn, so an episode of 10 env steps is 20 Tianshou steps
    assert stats.n_collected_steps == 60 and len(collector.buffer) == 60
    assert stats.n_collected_episodes == 3 and set(stats.lens) == {20}
    assert stats.returns.shape == (3, 2)  # one return per robot: the team reward, the same
    np.testing.assert_allclose(stats.returns[:, 0], stats.returns[:, 1])
