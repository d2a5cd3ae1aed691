"""The ``Policy`` protocol and the registry of policies found through entry points.

A policy controls every robot of one env through the same action space as a learned agent::

    policy = make_policy("random", env, seed=0)
    policy.reset(seed=0)
    actions = policy.act(observations, infos)   # {agent: (2,) float32 in [-1, 1]}

Policies are discovered through the entry-point group ``acp_env.policies`` (declared in
``pyproject.toml``), the way Gymnasium registers environments by string entry point: the
scripted planners live in ``baselines`` and the learned ones in ``train``, and this package
imports neither.
"""

from __future__ import annotations

from importlib.metadata import EntryPoint, entry_points
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

__all__ = ["ENTRY_POINT_GROUP", "Policy", "RandomPolicy", "available_policies", "make_policy"]

ENTRY_POINT_GROUP = "acp_env.policies"

Actions = dict[str, NDArray[np.float32]]


@runtime_checkable
class Policy(Protocol):
    """Acts for the live robots of one env; scripted and learned policies alike."""

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode (call after ``env.reset``); ``seed`` seeds the policy's RNG."""

    def act(self, observations: dict[str, Any], infos: dict[str, dict[str, Any]]) -> Actions:
        """One action per live agent in ``observations``."""


def _entry_points() -> dict[str, EntryPoint]:
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def available_policies() -> list[str]:
    """Names of every registered policy (installed packages' ``acp_env.policies`` entries)."""
    return sorted(_entry_points())


def make_policy(name: str, env: Any, **kwargs: Any) -> Policy:
    """Build the policy registered as ``name`` for ``env`` with keyword options ``kwargs``."""
    eps = _entry_points()
    if name not in eps:
        raise ValueError(
            f"unknown policy '{name}'; registered policies are {sorted(eps)} "
            f"(entry-point group '{ENTRY_POINT_GROUP}')"
        )
    from acp_env.registration import load_entry_point  # acp's own, even where a user file shadows

    factory = load_entry_point(eps[name])
    try:
        policy: Policy = factory(env, **kwargs)
    except TypeError as exc:
        raise ValueError(
            f"policy '{name}' does not accept options {sorted(kwargs)}: {exc}"
        ) from None
    return policy


class RandomPolicy:
    """Classic floor: each robot holds a uniformly random velocity for ``hold_s`` seconds.

    A new command is drawn from the action box every ``hold_s`` seconds of simulated time
    (``hold_s = dt`` gives i.i.d. actions each step).
    """

    def __init__(self, env: Any, seed: int | None = None, hold_s: float = 1.0) -> None:
        if not hold_s > 0:
            raise ValueError(f"hold_s must be > 0 [s], got {hold_s}")
        self.env = env.unwrapped
        self.hold_steps = max(1, round(hold_s / self.env.dt))
        self._rng = np.random.default_rng(seed)
        self._current: Actions = {}
        self._age = 0

    def reset(self, seed: int | None = None) -> None:
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self._current = {}
        self._age = 0

    def act(self, observations: dict[str, Any], infos: dict[str, dict[str, Any]]) -> Actions:
        if self._age % self.hold_steps == 0 or set(observations) - set(self._current):
            self._current = {
                a: self._rng.uniform(-1.0, 1.0, 2).astype(np.float32)
                for a in self.env.possible_agents
            }
        self._age += 1
        return {a: self._current[a] for a in observations}
