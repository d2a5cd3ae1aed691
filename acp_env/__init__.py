"""acp_env: a PettingZoo environment for active cooperative perception (multi-robot search).

>>> import acp_env
>>> env = acp_env.parallel_env(scenario="two_rooms")
>>> observations, infos = env.reset(seed=0)
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pettingzoo
from pettingzoo.utils import parallel_to_aec, wrappers

from acp_env.config import ScenarioConfig, ScenarioError, list_scenarios, load_scenario
from acp_env.env import ACPParallelEnv

__all__ = [
    "ACPParallelEnv",
    "ScenarioConfig",
    "ScenarioError",
    "__version__",
    "env",
    "list_scenarios",
    "load_scenario",
    "parallel_env",
    "raw_env",
]

__version__ = "0.1.0"

Scenario = str | Path | Mapping[str, Any] | ScenarioConfig


def parallel_env(
    scenario: Scenario = "two_rooms",
    render_mode: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    **kw_overrides: Any,
) -> ACPParallelEnv:
    """The parallel env for a shipped scenario name, a YAML path, a mapping or a config.

    Overrides are dotted paths, given as a mapping (``overrides={"robots.count": 3}``) or as
    keywords (``**{"robots.count": 3}``, or ``__``-joined: ``robots__count=3``).
    """
    merged = {**(overrides or {}), **kw_overrides}
    return ACPParallelEnv(load_scenario(scenario, overrides=merged), render_mode=render_mode)


def raw_env(
    scenario: Scenario = "two_rooms",
    render_mode: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    **kw_overrides: Any,
) -> pettingzoo.AECEnv:
    """The AEC env without PettingZoo's order-enforcing wrapper."""
    return parallel_to_aec(parallel_env(scenario, render_mode, overrides, **kw_overrides))


def env(
    scenario: Scenario = "two_rooms",
    render_mode: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    **kw_overrides: Any,
) -> pettingzoo.AECEnv:
    """The AEC env (``parallel_to_aec``) with PettingZoo's order-enforcing wrapper."""
    return wrappers.OrderEnforcingWrapper(raw_env(scenario, render_mode, overrides, **kw_overrides))


def _register() -> None:
    # string entry points: nothing is imported at registration
    for name in ["search", *list_scenarios()]:
        kwargs = {} if name == "search" else {"scenario": name}
        env_id = f"acp/{name}-v0"
        if env_id not in pettingzoo.parallel_registry:
            pettingzoo.register("parallel", env_id, "acp_env:parallel_env", kwargs=kwargs)
            pettingzoo.register("aec", env_id, "acp_env:env", kwargs=kwargs)


_register()
