"""``acp eval``: run an experiment into a results folder, resumably, then summarise and plot.

>>> from acp_eval import run_experiment
>>> report = run_experiment("configs/experiments/smoke.yaml", "runs/smoke", workers=2)

The results folder ``DIR``:

=======================  ========================================================================
``episodes.csv``         one row per finished episode (:mod:`~acp_eval.results`)
``experiment.yaml``      the experiment as run (the file's text)
``meta.json``            package and Python versions, the machine, and one entry per run
                         (backend, workers, episodes run / failed, start and end)
``traces/ID.npz``        per-step traces when ``traces: true`` (or ``--traces``)
``snapshots/*.npz``      the data of the Fig. 2-style snapshot (``acp plot`` redraws it)
``summary.csv`` / .md    per (scenario, method, mode, grid point) statistics
``plots/*.png``          the figures (:mod:`~acp_eval.plots`)
=======================  ========================================================================

One run per folder: the run holds an exclusive lock on ``DIR/.lock`` from the first write to
the last (:func:`~acp_eval.results.lock_folder`); a second ``acp eval`` on the same
folder is refused. Nothing is written before the lock is held and the backend is up.

Order of work: validate everything first (the experiment, every scenario variant, every method
with its options: a bad one is an :class:`ExperimentError` before any episode runs), write the
experiment and the metadata, run the episodes not yet in ``episodes.csv`` (``resume``), append
each row as it arrives, then write the summary, the snapshot and the plots.

An interruption (Ctrl-C, or SIGTERM) stops the run and raises :class:`RunInterrupted`; every row
written so far stays, and ``resume=True`` runs the rest.

The local backend starts its workers with ``spawn``: a script that calls :func:`run_experiment`
needs the usual ``if __name__ == "__main__":`` guard (the ``acp`` command has it).
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import hashlib
import importlib.util
import json
import platform
import signal
import sys
import threading
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

import acp_env
from acp_eval.backends import EpisodeFn, backend_session, default_workers, run_specs
from acp_eval.config import ExperimentConfig, ExperimentError, load_experiment
from acp_eval.episode import EpisodeOutcome, run_spec
from acp_eval.results import (
    EPISODES_FILE,
    EpisodeLog,
    ResultsError,
    columns_for,
    lock_folder,
    read_raw,
    repair,
    rewrite_without,
)
from acp_eval.specs import EpisodeSpec, expand

__all__ = ["RunInterrupted", "RunReport", "check_methods", "prepare", "run_experiment"]

TRACES_DIR = "traces"
MAX_WORKERS_PER_CORE = 4  # --workers above this many per core is refused (local backend)


@dataclass
class RunReport:
    """What a run did. Counts are episodes; ``wall_time_s`` [s] is the whole call."""

    out_dir: Path
    total: int  # episodes in the experiment
    already_done: int  # found in episodes.csv and skipped
    ran: int  # finished in this run (ok or error)
    failed: int  # of those, status=error
    interrupted: bool = False
    wall_time_s: float = 0.0

    @property
    def remaining(self) -> int:
        return self.total - self.already_done - self.ran


class RunInterrupted(KeyboardInterrupt):
    """The run was interrupted; ``report`` says how far it got (the rows written are kept)."""

    def __init__(self, report: RunReport) -> None:
        super().__init__("interrupted")
        self.report = report


# ---------------------------------------------------------------------- validation


def check_methods(specs: list[EpisodeSpec]) -> None:
    """Build every distinct (policy, options) once on its first scenario; fail on a bad one.

    Catches unknown policies, unknown or bad options and policies that do not import, before
    any episode runs.
    """
    from acp_env.env import ACPParallelEnv
    from acp_env.policies import available_policies, make_policy

    names = available_policies()
    seen: set[str] = set()
    for spec in specs:
        key = json.dumps([spec.method, spec.policy, spec.options], sort_keys=True, default=str)
        if key in seen:
            continue
        seen.add(key)
        where = f"method '{spec.method}'"
        if spec.policy not in names:
            raise ExperimentError(
                f"{where}: unknown policy '{spec.policy}'; registered policies "
                f"are {names} (entry-point group 'acp_env.policies')"
            )
        try:
            env = ACPParallelEnv(spec.config)
            make_policy(spec.policy, env, **spec.options)
            env.close()
        except ValueError as exc:
            raise ExperimentError(f"{where} on scenario '{spec.scenario}': {exc}") from None
        except Exception as exc:  # e.g. a policy module that does not import
            raise ExperimentError(
                f"{where}: policy '{spec.policy}' could not be built: {type(exc).__name__}: {exc}"
            ) from None


def prepare(
    experiment: ExperimentConfig | str | Path | Mapping[str, Any],
    base_dir: Path | None = None,
) -> tuple[ExperimentConfig, list[EpisodeSpec], str]:
    """Load (if needed), expand and check an experiment: (config, specs, YAML text to save)."""
    if isinstance(experiment, ExperimentConfig):
        config, base = experiment, base_dir or Path.cwd()
        text = yaml.safe_dump(
            config.model_dump(mode="json", exclude_defaults=True), sort_keys=False
        )
    else:
        config, base, text = load_experiment(experiment)
        base = base_dir or base
    specs = expand(config, base)
    check_methods(specs)
    return config, specs, text


# ---------------------------------------------------------------------- the results folder


def _now() -> str:
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")


def _package_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("acp")
    except PackageNotFoundError:
        return acp_env.__version__


def _meta(
    out_dir: Path, config: ExperimentConfig, text: str, columns: list[str], ids: list[str]
) -> dict[str, Any]:
    import numpy

    path = out_dir / "meta.json"
    runs: list[dict[str, Any]] = []
    if path.is_file():
        with contextlib.suppress(ValueError, OSError):
            runs = list(json.loads(path.read_text(encoding="utf-8")).get("runs", []))
    return {
        "experiment": config.name,
        "experiment_sha256": hashlib.sha256(text.encode("utf-8")).hexdigest(),
        "acp_version": _package_version(),
        "python": sys.version.split()[0],
        "numpy": numpy.__version__,
        "platform": platform.platform(),
        "n_episodes": len(ids),
        "columns": columns,
        "episode_ids": ids,  # the summary and the plots use these rows of episodes.csv only
        "runs": runs,
    }


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``path`` through a sibling ``.tmp`` file and a rename; on failure (a full disk)
    the ``.tmp`` is removed and ``path`` is left as it was."""
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _write_json(path: Path, data: Any) -> None:
    write_text_atomic(path, json.dumps(data, indent=2) + "\n")


def _existing(
    out_dir: Path,
    columns: list[str],
    resume: bool,
    retry_errors: bool,
) -> tuple[set[str], int]:
    """Episode ids already in ``episodes.csv`` (after repair); and the rows dropped by repair."""
    path = out_dir / EPISODES_FILE
    if not path.exists() or path.stat().st_size == 0:
        return set(), 0
    if not resume and read_raw(path) == (columns, []):
        return set(), 0  # a header and no episode (a run stopped before its first): no results
    if not resume:
        raise ResultsError(
            f"{path} already holds results: pass --resume to run only the "
            "missing episodes, or choose another --out"
        )
    dropped = repair(path)
    header, rows = read_raw(path)
    if header != columns:
        raise ResultsError(
            f"cannot resume into {out_dir}: its episodes.csv has the columns "
            f"{header}, this experiment writes {columns} (the grid changed?); "
            "use another --out"
        )
    if retry_errors:
        failed = {r["episode_id"] for r in rows if r.get("status") == "error"}
        if failed:
            rewrite_without(path, failed)
            rows = [r for r in rows if r["episode_id"] not in failed]
    return {r["episode_id"] for r in rows}, dropped


def _save_trace(out_dir: Path, outcome: EpisodeOutcome) -> None:
    import numpy as np

    if outcome.trace is None:
        return
    folder = out_dir / TRACES_DIR
    folder.mkdir(exist_ok=True)
    target = folder / f"{outcome.row['episode_id']}.npz"
    tmp = folder / f"{outcome.row['episode_id']}.tmp.npz"
    try:
        np.savez_compressed(tmp, allow_pickle=False, **outcome.trace)
        tmp.replace(target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """Treat SIGTERM like Ctrl-C while the run is on (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


class _LineProgress:
    """The progress bar's interface without tqdm (an extra): one line per finished episode."""

    def __init__(self, total: int, initial: int, enabled: bool) -> None:
        self.total, self.n, self.enabled = total, initial, enabled
        self.postfix = ""

    def write(self, message: str) -> None:
        print(message, file=sys.stderr, flush=True)

    def set_postfix(self, refresh: bool = False, **values: Any) -> None:
        self.postfix = ", ".join(f"{k}={v}" for k, v in values.items())

    def update(self, n: int = 1) -> None:
        self.n += n
        if self.enabled:
            tail = f" ({self.postfix})" if self.postfix else ""
            self.write(f"episodes: {self.n}/{self.total}{tail}")

    def close(self) -> None:
        pass


def _progress(total: int, initial: int, enabled: bool) -> Any:
    """A tqdm bar on stderr, or plain lines when tqdm (the ``eval`` extra) is not installed."""
    try:
        from tqdm import tqdm
    except ImportError:
        return _LineProgress(total, initial, enabled)
    return tqdm(
        total=total,
        initial=initial,
        unit="ep",
        desc="episodes",
        disable=not enabled,
        dynamic_ncols=True,
        smoothing=0.1,
        file=sys.stderr,
    )


# ---------------------------------------------------------------------- the run


def run_experiment(
    experiment: ExperimentConfig | str | Path | Mapping[str, Any],
    out_dir: str | Path,
    *,
    workers: int | None = None,
    backend: str = "local",
    address: str | None = None,
    resume: bool = False,
    retry_errors: bool = False,
    traces: bool | None = None,
    progress: bool = True,
    finish: bool = True,
    episode_fn: EpisodeFn = run_spec,
    base_dir: Path | None = None,
    episode_wall_time_s: float | None = None,
) -> RunReport:
    """Run every episode of ``experiment`` not yet in ``out_dir/episodes.csv``.

    ``workers``: local processes (default: the cores) or Ray tasks in flight (default: the
    cluster's CPUs). ``resume``: keep the rows there and run the rest (without it an existing
    results file is an error); ``retry_errors``: with ``resume``, run failed episodes again.
    ``traces`` overrides the experiment's ``traces``, ``episode_wall_time_s`` [s] its
    per-episode wall-time limit (an episode past it is recorded as an error). ``finish``:
    write the summary, the snapshot and the plots at the end. ``episode_fn`` runs one spec
    (tests inject failures).

    Raises :class:`ExperimentError` / :class:`ResultsError` for bad input before anything runs,
    :class:`RunInterrupted` on Ctrl-C or SIGTERM.
    """
    t_start = time.perf_counter()
    check_workers(workers, backend)
    config, specs, text = prepare(experiment, base_dir)
    specs = _with_run_overrides(specs, traces, episode_wall_time_s)
    options = _RunOptions(workers, backend, address, resume, retry_errors, progress, episode_fn)
    out = Path(out_dir)
    make_results_folder(out)
    with lock_folder(out):
        # nothing is written before the folder is ours and the backend is up
        report = _run_locked(config, specs, text, out, options, t_start)
        if finish:
            finish_results(out, config, specs, progress)
    report.wall_time_s = time.perf_counter() - t_start
    return report


@dataclass(frozen=True)
class _RunOptions:
    """The arguments of :func:`run_experiment` that say how the episodes run."""

    workers: int | None
    backend: str
    address: str | None
    resume: bool
    retry_errors: bool
    progress: bool
    episode_fn: EpisodeFn


def _with_run_overrides(
    specs: list[EpisodeSpec], traces: bool | None, episode_wall_time_s: float | None
) -> list[EpisodeSpec]:
    """``specs`` with the command line's ``--traces`` and ``--episode-timeout`` (neither
    changes an episode id)."""
    if traces is not None:
        specs = [dataclasses.replace(s, traces=traces) for s in specs]
    if episode_wall_time_s is not None:
        if not episode_wall_time_s > 0:
            raise ValueError(f"--episode-timeout must be > 0 s, got {episode_wall_time_s}")
        specs = [dataclasses.replace(s, wall_time_limit_s=episode_wall_time_s) for s in specs]
    return specs


def check_workers(workers: int | None, backend: str) -> None:
    """``workers`` must be >= 1 and, on the local backend, at most
    :data:`MAX_WORKERS_PER_CORE` × the cores (each worker is a process with an env)."""
    if workers is None:
        return
    if workers < 1:
        raise ValueError(f"--workers must be >= 1, got {workers}")
    limit = MAX_WORKERS_PER_CORE * default_workers()
    if backend == "local" and workers > limit:
        raise ValueError(
            f"--workers {workers} is more than {MAX_WORKERS_PER_CORE} x the "
            f"{default_workers()} core(s) of this machine (at most {limit}); each worker is "
            "a process running one episode"
        )


def make_results_folder(out: Path) -> None:
    """Create ``out`` and its parents; a path that cannot be a folder is a
    :class:`ResultsError` (bad input), any other ``OSError`` (read-only, no space) propagates."""
    if out.exists() and not out.is_dir():
        raise ResultsError(f"--out {out} exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise ResultsError(f"--out {out}: a parent of this path is a file, not a folder") from None


def _run_locked(
    config: ExperimentConfig,
    specs: list[EpisodeSpec],
    text: str,
    out: Path,
    options: _RunOptions,
    t_start: float,
) -> RunReport:
    """The run proper, in a folder this process holds the lock of: the episodes not yet done,
    with one entry in ``meta.json`` that records how far the run got, whatever stops it."""
    columns = columns_for(config.grid)
    todo = _episodes_to_run(out, columns, specs, options)
    report = RunReport(out, len(specs), len(specs) - len(todo), 0, 0)
    # the backend comes up before anything is written (an unreachable Ray fails first), and
    # only if there is something to run
    with backend_session(options.backend if todo else "local", options.workers, options.address):
        write_text_atomic(out / "experiment.yaml", text)
        meta = _meta(out, config, text, columns, [s.episode_id for s in specs])
        run_entry = _run_entry(options, len(todo))
        meta["runs"].append(run_entry)
        _write_json(out / "meta.json", meta)
        try:
            _run_episodes(todo, out, columns, options, report)
        finally:
            report.wall_time_s = time.perf_counter() - t_start
            run_entry.update(
                ran=report.ran,
                failed=report.failed,
                finished=_now(),
                interrupted=report.interrupted,
            )
            with contextlib.suppress(OSError):  # e.g. a full disk: do not hide the first error
                _write_json(out / "meta.json", meta)
    return report


def _episodes_to_run(
    out: Path, columns: list[str], specs: list[EpisodeSpec], options: _RunOptions
) -> list[EpisodeSpec]:
    """The specs whose rows ``episodes.csv`` does not hold yet (after repairing it); says on
    stderr what repair dropped and which rows belong to no episode of this experiment."""
    done_ids, repaired = _existing(out, columns, options.resume, options.retry_errors)
    if repaired:
        print(
            f"acp eval: dropped {repaired} partly written row(s) from {out / EPISODES_FILE}; "
            "those episodes run again",
            file=sys.stderr,
        )
    stale = len(done_ids - {s.episode_id for s in specs})
    if stale:
        print(
            f"acp eval: {stale} row(s) in {out / EPISODES_FILE} are not episodes of this "
            "experiment (it changed since); they are kept there but left out of the "
            "summary and the plots",
            file=sys.stderr,
        )
    return [s for s in specs if s.episode_id not in done_ids]


def _run_entry(options: _RunOptions, to_run: int) -> dict[str, Any]:
    """This run's entry of ``meta.json``, before any episode ran."""
    local = options.backend == "local"
    return {
        "started": _now(),
        "backend": options.backend,
        "address": options.address,
        "workers": options.workers or (default_workers() if local else None),
        "to_run": to_run,
        "ran": 0,
        "failed": 0,
        "finished": None,
        "interrupted": False,
    }


def _run_episodes(
    todo: list[EpisodeSpec],
    out: Path,
    columns: list[str],
    options: _RunOptions,
    report: RunReport,
) -> None:
    """Run ``todo`` on the backend, appending each row as it arrives; Ctrl-C or SIGTERM stops
    the run with :class:`RunInterrupted` (the rows written stay)."""
    bar = _progress(report.total, report.already_done, options.progress)
    try:
        with _sigterm_as_interrupt(), EpisodeLog(out / EPISODES_FILE, columns) as log:
            outcomes = run_specs(
                todo, options.episode_fn, options.backend, options.workers, options.address
            )
            try:
                for outcome in outcomes:
                    _record(outcome, out, log, report, bar)
            finally:
                close = getattr(outcomes, "close", None)
                if close is not None:
                    close()
    except KeyboardInterrupt:
        report.interrupted = True
        raise RunInterrupted(report) from None
    finally:
        bar.close()


def _record(
    outcome: EpisodeOutcome, out: Path, log: EpisodeLog, report: RunReport, bar: Any
) -> None:
    """One finished episode: its trace, then its row; a failure is said on the bar."""
    _save_trace(out, outcome)  # first, so that a row's trace is always there
    log.write(outcome.row)
    report.ran += 1
    row = outcome.row
    if row.get("status") != "ok":
        report.failed += 1
        bar.write(
            f"episode {row.get('episode_id')} ({row.get('scenario')}, {row.get('method')}, "
            f"seed {row.get('seed')}) failed: {row.get('message')}"
        )
    bar.set_postfix(failed=report.failed, refresh=False)
    bar.update(1)


def finish_results(
    out: Path, config: ExperimentConfig, specs: list[EpisodeSpec], verbose: bool = True
) -> None:
    """Summary tables, the snapshot (if enabled) and every plot of a results folder.

    Without matplotlib (the ``eval`` extra) only the summary is written, with a note saying so.
    """
    from acp_eval.snapshot import capture_snapshot
    from acp_eval.summary import write_summary

    write_summary(out)
    if importlib.util.find_spec("matplotlib") is None:
        print(
            f"acp eval: {out / 'summary.md'} written; plots skipped: matplotlib is not "
            "installed (pip install 'acp[eval]', then `acp plot DIR`)",
            file=sys.stderr,
        )
        return
    from acp_eval.plots import plot_all

    if config.snapshot.enabled:
        try:
            capture_snapshot(config, specs, out)
        except Exception as exc:  # a figure must not fail the run whose rows are written
            print(f"acp eval: snapshot skipped: {type(exc).__name__}: {exc}", file=sys.stderr)
    written = plot_all(out)
    if verbose:
        print(
            f"acp eval: {out / 'summary.md'}, {len(written)} plot(s) in {out / 'plots'}",
            file=sys.stderr,
        )
