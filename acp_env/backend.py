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
import json
import os
import subprocess
import sys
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
    "interruption",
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
    warmed = False  # warmup() ran in this process (its kernels are in the on-disk cache)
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
            interrupt = interruption(exc)  # but Ctrl-C during the self-test is not a failure
            if interrupt is not None:
                raise interrupt from None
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


def interruption(exc: BaseException) -> KeyboardInterrupt | None:
    """The ``KeyboardInterrupt`` (Ctrl-C, or a handler's subclass of it) behind ``exc``, if any.

    A signal handler that raises while a compiled kernel runs does not surface as its own
    exception: numba's dispatcher reports ``SystemError: ... returned a result with an exception
    set`` and chains the handler's exception as the cause. Callers that must tell Ctrl-C from a
    failure look through the chain with this.
    """
    seen: set[int] = set()
    current: BaseException | None = exc
    while current is not None and id(current) not in seen:
        if isinstance(current, KeyboardInterrupt):
            return current
        seen.add(id(current))
        current = current.__cause__ or current.__context__
    return None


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
ENV_TASK = "acp_env"  # the env's own warm-up, one task (its parts share kernels)


def _warmup_entry_points() -> dict[str, Any]:
    """The registered warm-ups (entry-point group ``acp_env.warmups``), by name."""
    from importlib.metadata import entry_points

    return {ep.name: ep for ep in sorted(entry_points(group=WARMUP_GROUP), key=lambda e: e.name)}


def _warm_module(ep: Any) -> ModuleType:
    module: ModuleType = importlib.import_module(ep.module)
    return module


def _warm_tasks() -> list[tuple[float, tuple[str, str | None]]]:
    """The warm-up split into tasks that compile independently: the env's whole warm-up, then
    every part of each registered warm-up whose module defines ``PARTS`` (name -> callable; the
    entry point itself otherwise), in that order, each with its ``COSTS`` hint from its module
    (part name -> relative compile time; 1.0 if not given)."""
    from acp_env._kernels import warm

    costed: list[tuple[float, tuple[str, str | None]]] = [
        (sum(warm.COSTS.values()), (ENV_TASK, None))
    ]
    for name, ep in _warmup_entry_points().items():
        try:
            module = _warm_module(ep)
        except Exception as exc:
            raise RuntimeError(
                f"the warm-up {name!r} ({ep.value}, entry point group {WARMUP_GROUP}) could not "
                f"be imported: {type(exc).__name__}: {exc}"
            ) from exc
        parts = getattr(module, "PARTS", None)
        costs = getattr(module, "COSTS", {})
        if not isinstance(parts, dict):
            costed.append((1.0, (name, None)))
            continue
        costed.extend((float(costs.get(part, 1.0)), (name, part)) for part in parts)
    return costed


def _run_warm_task(task: tuple[str, str | None]) -> dict[str, float]:
    """Run one task of :func:`_warm_tasks` under the numba backend; seconds per part."""
    group, part = task
    with use_backend("numba"):
        if group == ENV_TASK:
            from acp_env._kernels.warm import run_all

            return run_all()
        ep = _warmup_entry_points()[group]
        try:
            if part is None:
                return dict(ep.load()())
            t0 = time.perf_counter()
            _warm_module(ep).PARTS[part]()
            return {part: time.perf_counter() - t0}
        except Exception as exc:
            what = ep.name if part is None else f"{ep.name}: {part}"
            raise RuntimeError(
                f"the warm-up {what!r} ({ep.value}, entry point group {WARMUP_GROUP}) "
                f"failed: {type(exc).__name__}: {exc}"
            ) from exc


def _usable_cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


# run by each worker of :func:`_compile_in_parallel`: argv[1] is JSON {"path": the parent's
# sys.path (so the child imports the same packages), "task": [group, part]}
_WORKER = """
import json, sys
spec = json.loads(sys.argv[1])
sys.path[:] = spec["path"]
from acp_env.backend import _run_warm_task
print(json.dumps(_run_warm_task(tuple(spec["task"]))))
"""


def _run_worker(task: tuple[str, str | None]) -> dict[str, float]:
    """One task in a fresh interpreter (not multiprocessing: no re-import of ``__main__``)."""
    spec = json.dumps({"path": sys.path, "task": list(task)})
    proc = subprocess.run(
        [sys.executable, "-c", _WORKER, spec],
        capture_output=True,
        text=True,
        check=False,
        env={**os.environ, ENV_VAR: "numba"},
    )
    if proc.returncode != 0:
        name = task[0] if task[1] is None else f"{task[0]}: {task[1]}"
        raise RuntimeError(
            f"the warm-up {name!r} failed in its worker process (exit status "
            f"{proc.returncode}): {proc.stderr.strip()[-2000:]}"
        )
    seconds: dict[str, float] = json.loads(proc.stdout.strip().splitlines()[-1])
    return seconds


def _compile_in_parallel(
    tasks: list[tuple[float, tuple[str, str | None]]], workers: int
) -> dict[str, float]:
    """Run ``tasks`` in ``workers`` fresh interpreters at a time, which fill the shared on-disk
    cache; seconds per part as measured there. The costliest start first, so that the last
    task to start is a short one."""
    from concurrent.futures import ThreadPoolExecutor

    seconds: dict[str, float] = {}
    longest_first = [task for _, task in sorted(tasks, key=lambda c: -c[0])]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        for result in pool.map(_run_worker, longest_first):
            seconds.update(result)
    return seconds


def _cache_was_cold() -> bool:
    """True if this process compiled the self-test kernel instead of loading it from the cache
    (then the cache is cold, at least for the env's kernels, and a parallel compile pays)."""
    from acp_env._kernels import env

    dispatcher: Any = env.pairwise_sum  # a numba dispatcher (typed as the Python function)
    misses: int = sum(dispatcher.stats.cache_misses.values())
    return misses > 0


def warmup(workers: int | None = None) -> dict[str, Any]:
    """Compile (or load from the cache) every kernel by running a tiny workload through them:
    the env's (:mod:`acp_env._kernels.warm`), then each package's warm-up registered in the
    entry-point group ``acp_env.warmups`` (a callable ``() -> {part: seconds}``, run under the
    numba backend), in name order.

    ``workers``: with a cold cache (this process compiled the self-test kernel), the warm-up's
    tasks (:func:`_warm_tasks`) first compile in this many fresh processes at once, which write
    the shared on-disk cache; then this process runs the warm-up itself, loading every kernel
    from the cache (the same machine code). Default: the CPUs this process may use, at most one
    per task; 1 (or no on-disk cache, or a warm cache when ``workers`` is not given) compiles
    everything here, one kernel after the other.

    Returns ``{"seconds": total, "parts": {name: seconds here}, "compiled": {name: seconds in
    the worker processes} (empty if none ran), "workers": processes used (0: none),
    "cache_dir": where the cache is}``. Raises ``RuntimeError`` if numba is not available or a
    warm-up fails (naming it), ``ValueError`` if ``workers`` < 1.
    """
    if workers is not None and (
        not isinstance(workers, int) or isinstance(workers, bool) or workers < 1
    ):
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    if not numba_available():
        raise RuntimeError(f"numba is not available: {_state.numba_error}")
    from acp_env._kernels import cache_dir

    t0 = time.perf_counter()
    compiled_seconds: dict[str, float] = {}
    n_workers = 0
    tasks = _warm_tasks()
    if workers is None:
        cold = _cache_was_cold() and not _state.warmed
        workers = min(_usable_cpus(), len(tasks)) if cold else 1
    if workers > 1 and cache_dir() is not None:
        n_workers = min(workers, len(tasks))
        compiled_seconds = _compile_in_parallel(tasks, n_workers)
    parts: dict[str, float] = {}
    for _, task in tasks:
        parts.update(_run_warm_task(task))
    _state.warmed = True
    return {
        "seconds": time.perf_counter() - t0,
        "parts": parts,
        "compiled": compiled_seconds,
        "workers": n_workers,
        "cache_dir": cache_dir(),
    }
