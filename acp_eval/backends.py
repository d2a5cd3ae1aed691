"""Where episodes run: a local process pool or Ray core tasks. Both yield outcomes as they finish.

A backend takes the specs still to run and an episode function (``spec -> EpisodeOutcome``,
:func:`acp_eval.episode.run_spec` unless a test injects another) and yields one outcome
per spec in completion order. At most ``2 × workers`` (local) or ``workers`` (Ray) episodes are
in flight, so an interruption (``KeyboardInterrupt``) stops the submitting at once; the backend
then cancels what is queued and stops the workers, and the episodes that were running are lost
(they run again on ``--resume``).

* ``local``: :class:`concurrent.futures.ProcessPoolExecutor` with ``spawn`` workers that ignore
  SIGINT (the parent handles Ctrl-C) and exit by themselves within a second if the parent is
  killed. Workers run with single-threaded BLAS (``OMP_NUM_THREADS``
  and friends set to 1 unless already set) so that N workers use N cores.
* ``ray``: one Ray task per episode (``num_cpus=1``). ``ray.init(address=...)`` joins a cluster;
  without an address a local Ray is started with ``workers`` CPUs and shut down afterwards. A Ray
  already initialised by the caller is used as is. Nodes of a cluster need ``acp`` installed;
  workers return rows, so nothing is written on them.

Results do not depend on the backend: each episode is seeded by its own seed alone.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Literal

from acp_eval.episode import EpisodeOutcome, error_outcome
from acp_eval.specs import EpisodeSpec

__all__ = [
    "BACKENDS",
    "RAY_CONNECT_TIMEOUT_S",
    "BackendError",
    "EpisodeFn",
    "backend_session",
    "connect_ray",
    "default_workers",
    "run_local",
    "run_ray",
    "run_specs",
]

EpisodeFn = Callable[[EpisodeSpec], EpisodeOutcome]
Backend = Literal["local", "ray"]
BACKENDS: tuple[str, ...] = ("local", "ray")

_THREAD_VARS = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "NUMEXPR_NUM_THREADS",
)


class BackendError(RuntimeError):
    """The backend itself failed (a worker process died, Ray is not installed, ...)."""


def default_workers() -> int:
    """The number of CPU cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _watch_parent(parent_pid: int, period_s: float) -> None:
    while True:
        time.sleep(period_s)
        if os.getppid() != parent_pid:  # the parent died (e.g. kill -9): do not linger
            os._exit(1)


def _init_worker(parent_pid: int) -> None:
    """Worker start: leave Ctrl-C to the parent; exit when the parent is gone."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(
        target=_watch_parent, args=(parent_pid, 0.5), daemon=True, name="acp-eval-parent-watch"
    ).start()


@contextlib.contextmanager
def _single_threaded_blas() -> Iterator[None]:
    """Set the BLAS thread variables to 1 (where unset) for workers started inside; restore."""
    saved = {k: os.environ.get(k) for k in _THREAD_VARS}
    for k in _THREAD_VARS:
        os.environ.setdefault(k, "1")
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _stop(executor: ProcessPoolExecutor, finished: bool) -> None:
    """Shut the pool down; after an interruption also terminate the workers still running."""
    if finished:
        executor.shutdown(wait=True)
        return
    processes = list((getattr(executor, "_processes", None) or {}).values())
    # taken before shutdown(), which drops the pool's reference to its manager thread
    manager = getattr(executor, "_executor_manager_thread", None)
    executor.shutdown(wait=False, cancel_futures=True)
    for p in processes:  # the pool has no public kill; its worker processes are ours
        if p.is_alive():
            p.terminate()
    for p in processes:
        p.join(timeout=5)
    # Let the manager thread finish closing its wake-up pipe now: at interpreter exit
    # concurrent.futures writes to that pipe, and racing its close printed an OSError
    # (EBADF) traceback after a clean Ctrl-C (seen under load, CPython 3.11).
    if manager is not None:
        manager.join(timeout=5)


def run_local(
    specs: Sequence[EpisodeSpec],
    fn: EpisodeFn,
    workers: int,
) -> Iterator[EpisodeOutcome]:
    """Run ``specs`` on ``workers`` local processes; yield outcomes in completion order."""
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if not specs:
        return
    import multiprocessing

    todo = iter(specs)
    pending: dict[Future[EpisodeOutcome], EpisodeSpec] = {}
    finished = False
    with _single_threaded_blas():
        executor = ProcessPoolExecutor(
            min(workers, len(specs)),
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_init_worker,
            initargs=(os.getpid(),),
        )

        def submit_next() -> None:
            spec = next(todo, None)
            if spec is not None:
                pending[executor.submit(fn, spec)] = spec

        try:
            for _ in range(2 * workers):
                submit_next()
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    spec = pending.pop(future)
                    try:
                        outcome = future.result()
                    except BrokenProcessPool as exc:
                        raise BackendError(
                            f"a worker process died ({exc}); the rows written "
                            "so far are kept, rerun with --resume"
                        ) from None
                    except Exception as exc:  # e.g. an outcome that does not pickle
                        outcome = error_outcome(spec, f"worker: {type(exc).__name__}: {exc}")
                    submit_next()
                    yield outcome
            finished = True
        finally:
            _stop(executor, finished)


RAY_CONNECT_TIMEOUT_S = 10.0  # [s] to reach a Ray cluster's address before giving up


def _probe(address: str, timeout_s: float) -> None:
    """Fail fast when ``host:port`` (or ``ray://host:port``) accepts no TCP connection.

    Ray itself retries an unreachable address for ever; this says so in ``timeout_s``.
    ``auto`` and other forms without a port are left to Ray.
    """
    import socket

    hostport = address.removeprefix("ray://")
    host, sep, port = hostport.rpartition(":")
    if not sep or not port.isdigit() or not host:
        return
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s):
            pass
    except OSError as exc:
        raise BackendError(
            f"cannot reach the Ray cluster at --address {address} within {timeout_s:g} s "
            f"({exc.strerror or type(exc).__name__}); start it with `ray start --head` or "
            "leave --address out to start a local Ray"
        ) from None


def connect_ray(workers: int | None, address: str | None) -> bool:
    """Initialise Ray (join ``address``, or start a local Ray with ``workers`` CPUs) unless it
    is initialised already; True if this call started it (the caller then shuts it down)."""
    try:
        import ray
    except ImportError:
        raise BackendError("the Ray backend needs Ray: pip install 'acp[ray]'") from None
    if ray.is_initialized():
        return False
    kwargs: dict[str, Any] = {"include_dashboard": False, "logging_level": logging.WARNING}
    if address is not None:
        _probe(address, RAY_CONNECT_TIMEOUT_S)
        kwargs["address"] = address
    else:
        kwargs["num_cpus"] = workers or default_workers()
    try:
        ray.init(**kwargs)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        raise BackendError(f"Ray did not start ({type(exc).__name__}: {exc})") from None
    return True


@contextlib.contextmanager
def backend_session(backend: str, workers: int | None, address: str | None) -> Iterator[None]:
    """Bring the backend up for the length of a run: Ray is joined (or started) on entry, so
    that an unreachable cluster fails before anything is written, and shut down on exit if
    this session started it. The local backend needs nothing here."""
    if backend != "ray":
        yield
        return
    started = connect_ray(workers, address)
    try:
        yield
    finally:
        if started:
            import ray

            ray.shutdown()


def run_ray(
    specs: Sequence[EpisodeSpec], fn: EpisodeFn, workers: int | None, address: str | None = None
) -> Iterator[EpisodeOutcome]:
    """Run ``specs`` as Ray tasks; yield outcomes in completion order.

    ``address``: a Ray cluster (``"auto"``, ``"ray://host:10001"``); None starts a local Ray with
    ``workers`` CPUs (all cores if None) unless Ray is already initialised
    (:func:`backend_session` does it beforehand in ``acp eval``).
    """
    if not specs:
        return
    started = connect_ray(workers, address)
    import ray

    task = ray.remote(num_cpus=1, max_retries=2)(fn)
    limit = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
    todo = iter(specs)
    pending: dict[Any, EpisodeSpec] = {}

    def submit_next() -> None:
        spec = next(todo, None)
        if spec is not None:
            pending[task.remote(spec)] = spec

    try:
        for _ in range(limit):
            submit_next()
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                spec = pending.pop(ref)
                try:
                    outcome = ray.get(ref)
                except Exception as exc:  # a task that crashed its worker, or was cancelled
                    outcome = error_outcome(spec, f"ray: {type(exc).__name__}: {exc}")
                submit_next()
                yield outcome
    finally:
        for ref in pending:
            with contextlib.suppress(Exception):
                ray.cancel(ref, force=True)
        if started:
            ray.shutdown()


def run_specs(
    specs: Sequence[EpisodeSpec],
    fn: EpisodeFn,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
) -> Iterator[EpisodeOutcome]:
    """Dispatch to :func:`run_local` (``workers`` default: the cores) or :func:`run_ray`."""
    if backend == "local":
        if address is not None:
            raise ValueError("--address is for the Ray backend (--backend ray)")
        return run_local(specs, fn, workers or default_workers())
    if backend == "ray":
        return run_ray(specs, fn, workers, address)
    raise ValueError(f"unknown backend {backend!r}; expected one of {list(BACKENDS)}")
