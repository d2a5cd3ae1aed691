"""PettingZoo's own test utilities on every shipped scenario (render_test lives in test_render)."""

from __future__ import annotations

import warnings

import pettingzoo
import pytest
from pettingzoo.test import (
    api_test,
    max_cycles_test,
    parallel_api_test,
    parallel_seed_test,
    seed_test,
    state_test,
)

import acp_env
from acp_env.config import ScenarioConfig

SCENARIOS = acp_env.list_scenarios()
HAS_REGISTRY = hasattr(pettingzoo, "parallel_registry")  # pettingzoo >= 1.28
needs_registry = pytest.mark.skipif(not HAS_REGISTRY, reason="pettingzoo < 1.28: no registry")
SHORT = {"episode.max_time": 3.0}  # 15 steps: the API tests also see the episode end


@pytest.fixture(autouse=True)
def _warnings_are_errors():
    """PettingZoo reports many API problems only as warnings."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        if not HAS_REGISTRY:  # pettingzoo 1.26's api_test warns on any Dict observation
            warnings.filterwarnings("ignore", "Observation is not a NumPy array")
            warnings.filterwarnings("ignore", "Observation space for each agent probably")
        yield


@pytest.mark.parametrize("name", SCENARIOS)
def test_parallel_api(name: str) -> None:
    parallel_api_test(acp_env.parallel_env(name), num_cycles=60)
    parallel_api_test(acp_env.parallel_env(name, **SHORT), num_cycles=60)


@pytest.mark.parametrize("name", SCENARIOS)
def test_parallel_seed(name: str) -> None:
    parallel_seed_test(lambda: acp_env.parallel_env(name), num_cycles=15)
    # across the episode end too
    parallel_seed_test(lambda: acp_env.parallel_env(name, **SHORT), num_cycles=30)


@pytest.mark.parametrize("name", SCENARIOS)
def test_aec_api(name: str) -> None:
    api_test(acp_env.env(name), num_cycles=30)
    api_test(acp_env.env(name, **SHORT), num_cycles=30)


@pytest.mark.parametrize("name", SCENARIOS)
def test_aec_seed_and_state(name: str) -> None:
    seed_test(lambda: acp_env.env(name), num_cycles=15)
    seed_test(lambda: acp_env.env(name, **SHORT), num_cycles=30)
    state_test(acp_env.env(name), acp_env.parallel_env(name), num_cycles=10)


def test_apis_on_a_hand_made_scenario(small_scenario: ScenarioConfig) -> None:
    parallel_api_test(acp_env.ACPParallelEnv(small_scenario), num_cycles=40)
    parallel_seed_test(lambda: acp_env.parallel_env(small_scenario), num_cycles=20)
    api_test(acp_env.env(small_scenario, **SHORT), num_cycles=30)


@needs_registry
def test_registered_with_pettingzoo() -> None:
    for name in SCENARIOS:
        env = pettingzoo.make("parallel", f"acp/{name}-v0")
        assert isinstance(env, acp_env.ACPParallelEnv) and env.config.name == name
    aec = pettingzoo.make("aec", "acp/search-v0", **{"robots.count": 2})
    assert aec.possible_agents == ["robot_0", "robot_1"]


def test_max_cycles() -> None:
    """PettingZoo's own test: ``parallel_env(max_cycles=4)`` and ``env(max_cycles=4)``."""
    max_cycles_test(acp_env)
    if not HAS_REGISTRY:
        return
    env = pettingzoo.make("parallel", "acp/two_rooms-v0", max_cycles=50)
    assert env.max_steps == 50 and env.max_time == pytest.approx(50 * env.dt)
    env.reset(seed=0)
    steps = 0
    while env.agents:
        _, _, terminations, truncations, _ = env.step({a: [0.0, 0.0] for a in env.agents})
        steps += 1
    assert steps == 50 and all(truncations.values()) and not any(terminations.values())
