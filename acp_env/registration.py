"""Registration with PettingZoo's and Gymnasium's registries, done when ``acp_env`` is imported.

=============================  ==============================================================
PettingZoo (``parallel``,      ``acp/search-v0`` (any scenario: ``scenario=...``) and
``aec``)                       ``acp/<scenario>-v0`` for every shipped scenario
Gymnasium                      ``acp/SingleRobot-v0``: :class:`train.wrappers.SingleRobotEnv`
=============================  ==============================================================

Nothing heavy is imported at registration (string entry points). In a fresh interpreter,
``gymnasium.make("acp_env:acp/SingleRobot-v0")`` imports ``acp_env`` first (Gymnasium's
``module:id`` form); Gymnasium ≥ 1.0 has no plugin entry points any more, so there is no way to
register without that import. PettingZoo's registry came with pettingzoo 1.28: with an older
pettingzoo, ``acp_env.parallel_env`` works and the ids are not registered.

The Gymnasium entry point loads ``train.wrappers`` from the folder ``acp_env`` was installed in,
also when a file of the user's named ``train.py`` (or ``baselines.py``) would shadow ``train``
(or ``baselines``) on ``sys.path``: a script called ``train.py`` that makes the env just works.
Policies (``acp_env.policies`` entry points into ``baselines`` and ``train``) load the same way.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from importlib.metadata import EntryPoint
from pathlib import Path
from types import ModuleType
from typing import Any

import gymnasium
import pettingzoo

__all__ = [
    "SINGLE_ROBOT_ID",
    "import_acp_module",
    "load_entry_point",
    "register",
    "single_robot_env",
]

SINGLE_ROBOT_ID = "acp/SingleRobot-v0"

# the folder holding acp's top-level packages: site-packages, or the repository (editable)
_ROOT = Path(__file__).resolve().parents[1]
_PACKAGES = ("acp_env", "baselines", "train")


def _is_ours(module: ModuleType | None) -> bool:
    paths = getattr(module, "__path__", None) or []
    return any(Path(p).resolve().parent == _ROOT for p in paths)


def _resolves_to_ours(package: str) -> bool:
    """Whether ``import package`` gives acp's package (found without importing anything)."""
    if package in sys.modules:
        return _is_ours(sys.modules[package])
    spec = importlib.util.find_spec(package)
    locations = (spec.submodule_search_locations or []) if spec is not None else []
    return any(Path(p).resolve().parent == _ROOT for p in locations)


def import_acp_module(name: str) -> ModuleType:
    """Import acp's module ``name`` (e.g. ``"train.wrappers"``) even where a user file shadows it.

    A module of the user's that holds one of acp's top-level names (``train``, ``baselines``) in
    ``sys.modules`` or first on ``sys.path`` is neither imported nor replaced: acp's packages are
    imported from their own folder, and ``sys.modules`` gets the user's module back afterwards.
    """
    shadowed = [p for p in _PACKAGES if not _resolves_to_ours(p)]
    if not shadowed:
        return importlib.import_module(name)
    users = {p: sys.modules.pop(p, None) for p in shadowed}
    sys.path.insert(0, str(_ROOT))
    try:
        return importlib.import_module(name)
    finally:
        sys.path.remove(str(_ROOT))
        for package, module in users.items():
            sys.modules.pop(package, None)
            if module is not None:
                sys.modules[package] = module


def load_entry_point(entry_point: EntryPoint) -> Any:
    """``entry_point.load()``, through :func:`import_acp_module` for acp's own packages."""
    if entry_point.module.partition(".")[0] not in _PACKAGES:
        return entry_point.load()
    obj: Any = import_acp_module(entry_point.module)
    for attr in (entry_point.attr or "").split("."):
        obj = getattr(obj, attr) if attr else obj
    return obj


def single_robot_env(**kwargs: Any) -> gymnasium.Env:
    """The entry point of ``acp/SingleRobot-v0``: ``train.wrappers.SingleRobotEnv(**kwargs)``."""
    env: gymnasium.Env = import_acp_module("train.wrappers").SingleRobotEnv(**kwargs)
    return env


def register(scenarios: list[str]) -> None:
    """Register the PettingZoo ids (when pettingzoo has a registry) and the Gymnasium id."""
    if hasattr(pettingzoo, "parallel_registry"):  # pettingzoo >= 1.28
        for name in ["search", *scenarios]:
            kwargs = {} if name == "search" else {"scenario": name}
            env_id = f"acp/{name}-v0"
            if env_id not in pettingzoo.parallel_registry:
                pettingzoo.register("parallel", env_id, "acp_env:parallel_env", kwargs=kwargs)
                pettingzoo.register("aec", env_id, "acp_env:env", kwargs=kwargs)
    if SINGLE_ROBOT_ID not in gymnasium.registry:
        # the env truncates itself at episode.max_time, so no TimeLimit wrapper is added
        gymnasium.register(
            SINGLE_ROBOT_ID,
            entry_point="acp_env.registration:single_robot_env",
            disable_env_checker=False,
        )
