"""Compute backends: the numpy reference implementation and numba-compiled kernels.

The env's per-step work (particle filter, sensor readings, belief summaries, observation
rasters) and the planners' (DWAA allocation, the RRT* growth loop) run either as plain numpy (the
reference, always available) or as compiled kernels (``acp_env._kernels``; other packages' through
:func:`compiled`, e.g. ``baselines._kernels``; numba ``@njit``: serial, ``fastmath`` off). Both give
the same results: particles, resampling indices, readings and observations bit for bit; values
that pass through ``log``/``exp`` agree to ~1e-15 relative (numpy's SIMD ``log``/``exp`` and the C
library's differ in the last bit on some CPUs), which is far below anything an episode depends on.

Selection: the environment variable ``ACP_BACKEND=numpy|numba`` (default ``numba``), read at
first use, or :func:`set_backend` / :func:`use_backend` at run time. If numba is missing or its
self-test fails, the numpy backend is used and ONE warning says why.

Compiled kernels are cached on disk (numba ``cache=True``): in the package's ``__pycache__``,
``NUMBA_CACHE_DIR`` or ``~/.cache/numba``, whichever is writable; if none is (a read-only
install), a temporary directory for this process. ``acp warmup`` compiles every kernel: the
env's and those of every package registered in the entry-point group ``acp_env.warmups``.
"""

from __future__ import annotations

import importlib
import os
import time
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from types import ModuleType
from typing import Any, ClassVar

__all__ = [
    "BACKENDS",
    "WARMUP_GROUP",
    "BackendWarning",
    "compiled",
    "env_kernels",
    "get_backend",
    "numba_available",
    "set_backend",
    "use_backend",
    "warmup",
]

BACKENDS = ("numpy", "numba")
ENV_VAR = "ACP_BACKEND"


class BackendWarning(UserWarning):
    """The numba backend was asked for but cannot be used (the numpy backend runs instead)."""


class _State:
    name: str | None = None  # resolved backend, None until first use
    numba_ok: bool | None = None  # numba importable and self-tested
    numba_error: str = ""
    warned = False
    env: ModuleType | None = None  # acp_env._kernels.env once imported
    modules: ClassVar[dict[str, ModuleType]] = {}  # other packages' kernel modules, by name


_state = _State()


def _check_name(name: str, source: str) -> str:
    if name not in BACKENDS:
        raise ValueError(f"{source} must be one of {list(BACKENDS)}, got {name!r}")
    return name


def numba_available() -> bool:
    """True if numba imports and the compiled kernels pass their self-test (checked once)."""
    if _state.numba_ok is None:
        try:
            from acp_env._kernels import self_test

            self_test()
        except Exception as exc:  # any failure (missing, broken LLVM, wrong result) falls back
            _state.numba_ok = False
            _state.numba_error = f"{type(exc).__name__}: {exc}"
        else:
            _state.numba_ok = True
    return _state.numba_ok


def _resolve(name: str) -> str:
    if name == "numba" and not numba_available():
        if not _state.warned:
            _state.warned = True
            warnings.warn(
                f"acp: the numba backend is not available ({_state.numba_error}); using the "
                f"numpy backend (same results, slower). Install numba or set {ENV_VAR}=numpy "
                "to silence this warning.",
                BackendWarning,
                stacklevel=3,
            )
        return "numpy"
    return name


def get_backend() -> str:
    """The active backend, ``"numpy"`` or ``"numba"`` (from ``ACP_BACKEND`` at first use)."""
    if _state.name is None:
        requested = _check_name(os.environ.get(ENV_VAR, "numba").strip().lower(), ENV_VAR)
        _state.name = _resolve(requested)
    return _state.name


def set_backend(name: str) -> str:
    """Switch the process's backend; returns the backend in effect (numpy if numba fails)."""
    _state.name = _resolve(_check_name(name, "backend"))
    return _state.name


@contextmanager
def use_backend(name: str) -> Iterator[str]:
    """``with use_backend("numpy"): ...`` runs the block on one backend, then restores the old."""
    previous = get_backend()
    try:
        yield set_backend(name)
    finally:
        _state.name = previous


def env_kernels() -> ModuleType | None:
    """The compiled env kernels (``acp_env._kernels.env``) if the numba backend is active."""
    if (_state.name or get_backend()) != "numba":
        return None
    if _state.env is None:
        from acp_env._kernels import env

        _state.env = env
    return _state.env


def compiled(module: str) -> ModuleType | None:
    """The compiled kernel module named ``module`` (e.g. ``"baselines._kernels.rrt"``, imported
    on first use) if the numba backend is active, else None: how other packages' kernels are
    switched by this one backend setting (``acp_env`` never imports them itself)."""
    if (_state.name or get_backend()) != "numba":
        return None
    found = _state.modules.get(module)
    if found is None:
        found = _state.modules[module] = importlib.import_module(module)
    return found


WARMUP_GROUP = "acp_env.warmups"


def warmup() -> dict[str, Any]:
    """Compile (or load from the cache) every kernel by running a tiny workload through them:
    the env's (:mod:`acp_env._kernels.warm`), then each package's warm-up registered in the
    entry-point group ``acp_env.warmups`` (a callable ``() -> {part: seconds}``, run under the
    numba backend), in name order.

    Returns ``{"seconds": total, "parts": {name: seconds}, "cache_dir": where the cache is}``.
    Raises ``RuntimeError`` if numba is not available or a registered warm-up fails (naming it).
    """
    if not numba_available():
        raise RuntimeError(f"numba is not available: {_state.numba_error}")
    from importlib.metadata import entry_points

    from acp_env._kernels import cache_dir
    from acp_env._kernels.warm import run_all

    t0 = time.perf_counter()
    with use_backend("numba"):
        parts = run_all()
        for ep in sorted(entry_points(group=WARMUP_GROUP), key=lambda e: e.name):
            try:
                parts.update(ep.load()())
            except Exception as exc:
                raise RuntimeError(
                    f"the warm-up {ep.name!r} ({ep.value}, entry point group {WARMUP_GROUP}) "
                    f"failed: {type(exc).__name__}: {exc}"
                ) from exc
    return {"seconds": time.perf_counter() - t0, "parts": parts, "cache_dir": cache_dir()}
