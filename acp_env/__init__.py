"""acp_env: a PettingZoo environment for active cooperative perception (multi-robot search).

>>> import acp_env
>>> env = acp_env.parallel_env(scenario="two_rooms")
>>> observations, infos = env.reset(seed=0)
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pettingzoo
from pettingzoo.utils import parallel_to_aec, wrappers

from acp_env.config import ScenarioConfig, ScenarioError, list_scenarios, load_scenario
from acp_env.env import ACPParallelEnv
from acp_env.registration import register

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
    "scenario_config",
]

__version__ = "0.1.0"

Scenario = str | Path | Mapping[str, Any] | ScenarioConfig


def parallel_env(
    scenario: Scenario = "two_rooms",
    render_mode: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    max_cycles: int | None = None,
    **kw_overrides: Any,
) -> ACPParallelEnv:
    """The parallel env for a shipped scenario name, a YAML path, a mapping or a config.

    Overrides are dotted paths, given as a mapping (``overrides={"robots.count": 3}``) or as
    keywords (``**{"robots.count": 3}``, or ``__``-joined: ``robots__count=3``).
    ``max_cycles`` (PettingZoo's argument) ends the episode after that many steps: it sets
    ``episode.max_time`` to ``max_cycles · episode.dt``.
    """
    return ACPParallelEnv(
        scenario_config(scenario, {**(overrides or {}), **kw_overrides}, max_cycles),
        render_mode=render_mode,
    )


def raw_env(
    scenario: Scenario = "two_rooms",
    render_mode: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    max_cycles: int | None = None,
    **kw_overrides: Any,
) -> pettingzoo.AECEnv:
    """The AEC env without PettingZoo's order-enforcing wrapper."""
    return parallel_to_aec(
        parallel_env(scenario, render_mode, overrides, max_cycles, **kw_overrides)
    )


def env(
    scenario: Scenario = "two_rooms",
    render_mode: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    max_cycles: int | None = None,
    **kw_overrides: Any,
) -> pettingzoo.AECEnv:
    """The AEC env (``parallel_to_aec``) with PettingZoo's order-enforcing wrapper."""
    return wrappers.OrderEnforcingWrapper(
        raw_env(scenario, render_mode, overrides, max_cycles, **kw_overrides)
    )


def scenario_config(
    scenario: Scenario,
    overrides: Mapping[str, Any] | None = None,
    max_cycles: int | None = None,
) -> ScenarioConfig:
    """The validated config of ``scenario`` with ``overrides`` and ``max_cycles`` [steps] applied.

    Raises :class:`ScenarioError` for a bad field, a ``max_cycles`` that is not a positive integer,
    or ``max_cycles`` given together with ``episode.max_time``.
    """
    config = load_scenario(scenario, overrides=overrides)
    if max_cycles is None:
        return config
    if isinstance(max_cycles, bool) or not isinstance(max_cycles, int | np.integer):
        raise ScenarioError(
            f"max_cycles must be a positive integer (env steps), got {max_cycles!r}"
        )
    if max_cycles < 1:
        raise ScenarioError(f"max_cycles must be a positive integer (env steps), got {max_cycles}")
    keys = {k.replace("__", ".") for k in overrides or {}}
    if "episode.max_time" in keys:
        raise ScenarioError("give max_cycles (env steps) or episode.max_time (seconds), not both")
    max_time = int(max_cycles) * config.episode.dt
    return load_scenario(config, overrides={"episode.max_time": max_time})


register(list_scenarios())
