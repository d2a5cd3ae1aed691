"""Numba-compiled kernels (imported only by the numba backend, see :mod:`acp_env.backend`).

One module per area (``env``: floor-plan geometry, particle filter, sensor, belief summaries,
observation rasters; the planners' kernels live in ``baselines._kernels`` and use the decorators
of this module). Each
kernel and every compiled function it calls live in the same file, so numba's on-disk cache (keyed
on the file) is never stale. Kernels are plain ``@njit`` functions over arrays: serial,
``fastmath`` off, no recursion, no numpy ``Generator`` (random numbers are drawn with numpy by the
caller, from the episode's generator, and passed in as arrays; the particle filter draws its
normals and its resampling uniform in the kernel, from a view of that generator's own PCG64 state
(``pcg64.words_of``): numpy's numbers, numpy's stream).
"""

from __future__ import annotations

import os
import tempfile
import warnings
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba
import numpy as np

__all__ = ["cache_dir", "kernel", "self_test"]

F = TypeVar("F", bound=Callable[..., Any])


def _import_arraymath_without_scipy() -> None:
    """Import ``numba.np.arraymath`` (numba does at its first compile or cache load) without
    its BLAS probe's ``import scipy.linalg``: 0.2 s of a warm start of about 0.9 s, and no
    kernel of acp calls BLAS.

    The probe (``_check_blas``, run once at that import) only picks between numba's BLAS and its
    own loop for ``np.vdot``-style products; here it asks whether ``scipy.linalg`` can be found
    instead of importing it. The real check (``numba.np.linalg.ensure_blas``) is put back at
    once, so a kernel that uses BLAS imports and checks scipy's when it is compiled, as before.
    """
    import importlib.util
    import sys

    if "numba.np.arraymath" in sys.modules:
        return
    import numba.np.linalg as linalg

    def found() -> None:
        if importlib.util.find_spec("scipy.linalg") is None:
            raise ImportError("scipy 0.16+ is required for linear algebra")

    real = linalg.ensure_blas
    linalg.ensure_blas = found
    try:
        import numba.np.arraymath as arraymath
    finally:
        linalg.ensure_blas = real
    arraymath.ensure_blas = real  # type: ignore[attr-defined]  # its name for it, bound at import


_import_arraymath_without_scipy()


class _Cache:
    enabled = True  # False only if not even a temporary cache dir works
    temporary: str | None = None  # the temporary cache dir in use, if any


def _use_temporary_cache_dir() -> None:
    """No cache locator works (read-only install, no writable ~/.cache): cache in a temp dir."""
    _Cache.temporary = tempfile.mkdtemp(prefix="acp-numba-cache-")
    # numba re-reads its config from the environment when that changes: set both
    os.environ["NUMBA_CACHE_DIR"] = _Cache.temporary
    numba.config.CACHE_DIR = _Cache.temporary  # type: ignore[attr-defined]
    warnings.warn(
        "acp: no writable numba cache dir (package dir, NUMBA_CACHE_DIR, ~/.cache); compiled "
        f"kernels are cached in {_Cache.temporary} for this process only. Set NUMBA_CACHE_DIR to "
        "a writable directory to keep them between runs.",
        RuntimeWarning,
        stacklevel=4,
    )


def kernel(fn: F) -> F:
    """``numba.njit(cache=True)`` with a fallback when no cache dir is writable.

    numba raises ``RuntimeError: cannot cache function ...: no locator available`` at decoration
    when it finds nowhere to write the cache; then a temporary cache dir is used, and if even that
    fails, the kernel is compiled without a cache.
    """
    if _Cache.enabled:
        try:
            return cast(F, numba.njit(cache=True)(fn))
        except RuntimeError:
            if _Cache.temporary is None:
                _use_temporary_cache_dir()
                try:
                    return cast(F, numba.njit(cache=True)(fn))
                except RuntimeError:
                    pass
            _Cache.enabled = False
    return cast(F, numba.njit(cache=False)(fn))


def helper(fn: F) -> F:
    """A compiled helper of the kernels (compiled into each caller's cache entry)."""
    return cast(F, numba.njit(fn))


def inline(fn: F) -> F:
    """A small scalar helper inlined into its callers' IR (numba still counts references of
    array arguments at each call, so helpers that take arrays are called per batch)."""
    return cast(F, numba.njit(inline="always")(fn))


def cache_dir() -> str | None:
    """Where compiled kernels are cached (None: not cached)."""
    if not _Cache.enabled:
        return None
    if _Cache.temporary is not None:
        return _Cache.temporary
    configured: str = getattr(numba.config, "CACHE_DIR", "")
    return configured or "package __pycache__ (or ~/.cache/numba)"


def self_test() -> None:
    """Compile and run one small kernel against numpy; raises if the result differs."""
    from acp_env._kernels.env import pairwise_sum

    x = np.linspace(0.0, 1.0, 301) ** 3
    got = pairwise_sum(x, 0, x.size)
    if got != x.sum():
        raise RuntimeError(f"numba self-test: pairwise_sum gave {got!r}, numpy {x.sum()!r}")
