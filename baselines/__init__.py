"""The paper's planners (DWAA allocation, entropy fixed-depth RRT*) and classic baselines.

>>> import acp_env, baselines
>>> env = acp_env.parallel_env("two_rooms")
>>> policy = baselines.make_policy("pf_dwaa", env, horizon=20, variant="consistent")

Policies are registered through the ``acp_env.policies`` entry points (``pyproject.toml``), so
``acp eval`` finds them by name; ``make_policy`` is the same registry.
"""

from __future__ import annotations

from acp_env.policies import Policy, available_policies, make_policy

__all__ = ["Policy", "available_policies", "make_policy"]
