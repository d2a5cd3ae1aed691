"""Integration tests with RL libraries acp does not depend on (the ``integrations`` extra).

``make test`` installs the extra and sets ``ACP_REQUIRE_INTEGRATIONS=1``, so a library that is
missing there fails the run; elsewhere a missing library skips its tests with the reason.
Budgets are tiny: these tests check that the libraries accept the env, not that they learn.
"""

from __future__ import annotations

import pytest

import acp_env
from acp_env.config import ScenarioConfig


@pytest.fixture
def tiny_env(small_scenario: ScenarioConfig) -> acp_env.ACPParallelEnv:
    """Two robots on the small map, 10 steps an episode: every library sees episode ends."""
    return acp_env.parallel_env(small_scenario, max_cycles=10)
