"""Numba-compiled kernels of the planners (imported only under the numba backend, which
:mod:`acp_env.backend` alone decides).

One module per area: ``allocation`` (the DWAA ``divide`` loop and the consistent variant of
:mod:`baselines.allocation`), ``rrt`` (the entropy RRT* growth loop of
:mod:`baselines.rrt_star`). Each kernel and every compiled function it calls live in the same file
(numba's on-disk cache is keyed on the file); the decorators and the cache-dir fallback are
:mod:`acp_env._kernels`'. ``warm`` compiles them all (entry point ``acp_env.warmups``, run by
``acp warmup`` and before ``acp bench`` times anything). This package imports numba only in
those modules, so importing it costs nothing under the numpy backend.
"""

from __future__ import annotations

from types import ModuleType

from acp_env.backend import compiled

__all__ = ["allocation_kernels", "rrt_kernels"]


def allocation_kernels() -> ModuleType | None:
    """:mod:`baselines._kernels.allocation` if the numba backend is active, else None."""
    return compiled("baselines._kernels.allocation")


def rrt_kernels() -> ModuleType | None:
    """:mod:`baselines._kernels.rrt` if the numba backend is active, else None."""
    return compiled("baselines._kernels.rrt")
