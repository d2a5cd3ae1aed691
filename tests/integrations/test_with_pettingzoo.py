"""PettingZoo's conversions: ``parallel_to_aec`` and back, checked by PettingZoo's API tests."""

from __future__ import annotations

import numpy as np
from pettingzoo.test import parallel_api_test, parallel_seed_test
from pettingzoo.utils import aec_to_parallel, parallel_to_aec

import acp_env
from acp_env.config import ScenarioConfig


def test_parallel_to_aec_round_trip(small_scenario: ScenarioConfig) -> None:
    def round_trip() -> object:
        return aec_to_parallel(parallel_to_aec(acp_env.parallel_env(small_scenario, max_cycles=8)))

    env = round_trip()
    parallel_api_test(env, num_cycles=20)
    parallel_seed_test(round_trip, num_cycles=20)
    # the round trip plays the same episode as the env itself
    direct = acp_env.parallel_env(small_scenario, max_cycles=8)
    a, _ = env.reset(seed=5)
    b, _ = direct.reset(seed=5)
    actions = {agent: np.array([0.5, -0.25], np.float32) for agent in direct.agents}
    while direct.agents:
        a, ra, *_ = env.step(actions)
        b, rb, *_ = direct.step(actions)
        assert ra == rb
        for agent in b:
            np.testing.assert_array_equal(a[agent]["belief"], b[agent]["belief"])
    assert env.agents == []
