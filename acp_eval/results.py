"""``episodes.csv``: its columns, appending rows that survive a kill, reading them back, resume.

One row per episode, written by the parent process only, each one ``writerow`` then flush then
``os.fsync``: a run killed at any moment leaves a valid file, at worst with a truncated last line,
which :func:`repair` drops (that episode is run again on ``--resume``). Messages are kept on one
line, so one row is one line.

Columns, in order:

=====================  ==========================================================================
spec                   ``episode_id`` (stable hash, see :mod:`~acp_eval.specs`),
                       ``status`` (ok | error), ``scenario`` and ``method`` (labels), ``policy``
                       (registered name), ``mode``, ``seed``, ``n_robots``, ``n_particles``,
                       ``horizon`` (the method option, blank if not given), ``sigma`` (the PF's
                       random-walk σ [m])
grid                   one column per grid key, named as the key (``robots.count``, ``horizon``
                       shares the column above)
metrics                :data:`METRIC_COLUMNS` (DESIGN.md "Metrics" and the runner's own)
tail                   ``message`` (the error, one line), ``overrides`` and ``options`` (JSON:
                       every scenario override and method option of the episode),
                       ``extra_metrics`` (JSON: any other metric the env or the policy reported)
=====================  ==========================================================================

Cells: blank for missing or NaN, booleans as 1 / 0, floats as Python's shortest round-trip repr,
lists and dicts as JSON.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from acp_env.yaml_io import short_repr
from acp_eval.config import SPEC_COLUMNS, TAIL_COLUMNS
from acp_eval.specs import EpisodeSpec

__all__ = [
    "EPISODES_FILE",
    "LOCK_FILE",
    "METRIC_COLUMNS",
    "SPEC_COLUMNS",
    "TAIL_COLUMNS",
    "TIMING_COLUMNS",
    "EpisodeLog",
    "FolderBusy",
    "ResultsError",
    "columns_for",
    "experiment_rows",
    "format_cell",
    "grid_columns",
    "load_rows",
    "lock_folder",
    "read_raw",
    "repair",
    "rewrite_without",
    "spec_columns",
    "unique_rows",
]

EPISODES_FILE = "episodes.csv"
LOCK_FILE = ".lock"

METRIC_COLUMNS: tuple[str, ...] = (
    "completion_time_s",  # [s] clear: accessible region cleared; find: first true detection
    "first_detection_time_s",  # [s]
    "clear_time_s",  # [s] accessible mass first below the threshold, any mode
    "success",  # 1/0: completed (clear, find) or detected (track) within max_time
    "collisions_robot_robot",  # contact events
    "collisions_robot_wall",
    "max_overlap_particles",  # DWAA: most particles claimed by two robots at one round
    "unassigned_particles",  # DWAA: most particles claimed by none at one round
    "mean_plan_ms",  # [ms] per plan (allocation included)
    "p95_plan_ms",  # [ms]
    "steps",  # env steps
    "sim_time_s",  # [s] simulated
    "final_entropy",  # [nats] spatial belief entropy at the end
    "final_accessible_mass",  # belief mass left where robots can go
    "tracking_error_m",  # [m] mean |belief mean - target| after the first detection
    "guards_distinct_doors",  # 1/0/blank: each robot guards a different closed room (V-C)
    "pf_collapses",  # particle-filter weight collapses recovered
    "team_return",  # summed team reward
    "wall_time_s",  # [s] the episode loop
    "setup_time_s",  # [s] building the env and the policy
)
TIMING_COLUMNS: frozenset[str] = frozenset(
    {"mean_plan_ms", "p95_plan_ms", "wall_time_s", "setup_time_s"}
)
"""Columns measured on the wall clock: the only ones that differ between identical runs."""

_INT_COLUMNS = frozenset({"seed", "n_robots", "n_particles"})
_FIXED = frozenset(SPEC_COLUMNS) | frozenset(METRIC_COLUMNS) | frozenset(TAIL_COLUMNS)


class ResultsError(ValueError):
    """A results folder cannot be used as asked (e.g. resuming with other columns)."""


class FolderBusy(ResultsError):
    """Another run holds the results folder's lock."""


@contextlib.contextmanager
def lock_folder(out_dir: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``out_dir`` (``out_dir/.lock``, ``fcntl.flock``) while inside.

    One run per folder: a second ``acp eval`` on the same ``--out`` is refused with
    :class:`FolderBusy` instead of appending the same episodes again. The lock belongs to the
    open file, so the kernel releases it when the process dies (kill -9 included); the file
    itself stays (it holds the pid of the last run, for the message). Where ``fcntl`` does not
    exist (Windows) no lock is taken.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not on POSIX
        yield
        return
    path = Path(out_dir) / LOCK_FILE
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode("ascii", errors="replace").strip()
            raise FolderBusy(
                f"{out_dir} is in use by another acp eval run"
                + (f" (pid {holder})" if holder.isdigit() else "")
                + ": wait for it to finish, or choose another --out"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)
        yield
    finally:
        os.close(fd)  # releases the lock


def columns_for(grid_keys: Iterable[str]) -> list[str]:
    """The CSV header for an experiment with these grid keys."""
    extra = [k for k in grid_keys if k not in _FIXED]
    return [*SPEC_COLUMNS, *extra, *METRIC_COLUMNS, *TAIL_COLUMNS]


def grid_columns(header: Sequence[str]) -> list[str]:
    """The grid-parameter columns of a header (every column that is not a fixed one)."""
    return [c for c in header if c not in _FIXED]


def _json(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)


def spec_columns(spec: EpisodeSpec) -> dict[str, Any]:
    """The spec part of a row: identity, labels, the main parameters, grid values, JSON."""
    cfg = spec.config
    row: dict[str, Any] = {
        "episode_id": spec.episode_id,
        "status": "",
        "scenario": spec.scenario,
        "method": spec.method,
        "policy": spec.policy,
        "mode": cfg.episode.mode,
        "seed": spec.seed,
        "n_robots": cfg.robots.count,
        "n_particles": cfg.filter.n_particles,
        "horizon": spec.options.get("horizon"),
        "sigma": cfg.filter.sigma,
    }
    for key, value in spec.params.items():
        if key not in _FIXED:
            row[key] = value
    row["overrides"] = _json(spec.overrides)
    row["options"] = _json(spec.options)
    return row


def format_cell(value: Any) -> str:
    """One CSV cell: blank for None/NaN, 1/0 for booleans, repr for floats, JSON for containers."""
    if isinstance(value, np.generic):
        value = value.item()
    if value is None:
        return ""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    if isinstance(value, list | tuple | dict):
        return _json(value)
    return " ".join(str(value).splitlines())


class EpisodeLog:
    """Appends rows to ``episodes.csv``; each row is on disk before :meth:`write` returns."""

    def __init__(self, path: Path, columns: Sequence[str]) -> None:
        self.path = Path(path)
        self.columns = list(columns)
        new = not self.path.exists() or self.path.stat().st_size == 0
        self._file: TextIO = self.path.open("a", newline="", encoding="utf-8")
        self._writer = csv.writer(self._file, lineterminator="\n")
        if new:
            self._put(self.columns)

    def _put(self, cells: Sequence[str]) -> None:
        self._writer.writerow(cells)
        self._file.flush()
        os.fsync(self._file.fileno())

    def write(self, row: Mapping[str, Any]) -> None:
        """Append one row (missing columns blank); flushed and fsynced."""
        unknown = set(row) - set(self.columns)
        if unknown:
            raise ResultsError(f"row has columns not in {self.path.name}: {sorted(unknown)}")
        self._put([format_cell(row.get(c)) for c in self.columns])

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def __enter__(self) -> EpisodeLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _replace_text(path: Path, text: str) -> None:
    """Replace ``path`` by ``text`` atomically (a synced sibling ``.tmp`` renamed over it);
    a failed write (a full disk) removes the ``.tmp`` and leaves ``path`` as it was."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    try:
        with tmp.open("w", encoding="utf-8", newline="") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def repair(path: Path) -> int:
    """Make ``path`` a valid CSV after a kill: drop a truncated last line and broken rows.

    Returns the number of rows dropped (a partial last line counts as one).
    """
    path = Path(path)
    if not path.exists():
        return 0
    data = path.read_bytes()
    dropped = 0
    if data and not data.endswith(b"\n"):
        cut = data.rfind(b"\n") + 1
        with path.open("r+b") as f:
            f.truncate(cut)
            f.flush()
            os.fsync(f.fileno())
        data, dropped = data[:cut], 1
    if not data:
        return dropped
    lines = data.decode("utf-8", errors="replace").splitlines(keepends=True)
    width = len(next(csv.reader([lines[0]])))
    good = [lines[0]] + [ln for ln in lines[1:] if len(next(csv.reader([ln]), [])) == width]
    if len(good) != len(lines):
        dropped += len(lines) - len(good)
        _replace_text(path, "".join(good))
    return dropped


def read_raw(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    """The header and the rows of an episodes file, cells as text (no repair).

    A file that is not UTF-8 CSV is a :class:`ResultsError` naming it.
    """
    try:
        with Path(path).open(newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            rows = [dict(r) for r in reader]
            return list(reader.fieldnames or []), rows
    except UnicodeDecodeError as exc:
        raise ResultsError(
            f"{path} is not UTF-8 text (byte {exc.start}: {exc.reason}): not an episodes file"
        ) from None
    except csv.Error as exc:
        raise ResultsError(f"{path} is not a valid CSV file ({exc})") from None


def _parse_cell(column: str, text: str) -> Any:
    if column in _INT_COLUMNS:
        return int(text) if text else None
    if column in METRIC_COLUMNS or column in {"horizon", "sigma"}:
        return float(text) if text else math.nan
    if column in _FIXED:
        return text
    if text == "":  # a grid column
        return None
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def load_rows(path: Path | str) -> tuple[list[str], list[dict[str, Any]]]:
    """The header and the rows of ``episodes.csv`` with numbers parsed (NaN where blank).

    Grid cells are parsed as JSON where they are JSON (numbers, lists), else kept as text.
    """
    path = Path(path)
    if path.is_dir():
        path = path / EPISODES_FILE
    if not path.is_file():
        raise ResultsError(f"no results at {path}: run `acp eval EXPERIMENT.yaml --out DIR` first")
    header, raw = read_raw(path)
    rows: list[dict[str, Any]] = []
    for line, r in enumerate(raw, start=2):  # line 1 is the header
        if None in r or any(v is None for v in r.values()):
            continue  # a torn or broken row (repair drops it)
        row: dict[str, Any] = {}
        for c in header:
            try:
                row[c] = _parse_cell(c, r.get(c) or "")
            except ValueError:
                raise ResultsError(
                    f"{path}, line {line}, column {c}: {short_repr(r.get(c))} is not a number"
                ) from None
        rows.append(row)
    return header, rows


def unique_rows(rows: Sequence[dict[str, Any]]) -> tuple[list[dict[str, Any]], list[str]]:
    """One row per ``episode_id`` (the last written wins, at the place of the first), and the
    ids that appeared more than once, sorted. A folder run by one ``acp eval`` at a time has no
    duplicates; a file concatenated by hand, or written before runs were locked, may."""
    last: dict[str, dict[str, Any]] = {}
    counts: dict[str, int] = {}
    for row in rows:
        key = row["episode_id"]
        last[key] = row
        counts[key] = counts.get(key, 0) + 1
    return list(last.values()), sorted(k for k, n in counts.items() if n > 1)


def experiment_rows(
    out_dir: Path | str, duplicates: list[str] | None = None
) -> tuple[list[str], list[dict[str, Any]]]:
    """:func:`load_rows` of ``out_dir``, one row per episode id (:func:`unique_rows`; the ids
    that repeat are appended to ``duplicates`` if given), restricted to the episodes of the
    experiment last run there (``meta.json``'s ``episode_ids``): rows an edited experiment no
    longer has (an older model, a dropped seed) stay in ``episodes.csv`` for a later
    ``--resume`` but are not summarised or plotted. Without that list (a hand-made folder)
    every row counts."""
    out = Path(out_dir)
    header, rows = load_rows(out)
    rows, repeated = unique_rows(rows)
    if duplicates is not None:
        duplicates.extend(repeated)
    meta = out / "meta.json"
    if meta.is_file():
        try:
            ids = json.loads(meta.read_text(encoding="utf-8")).get("episode_ids")
        except ValueError as exc:
            raise ResultsError(f"{meta} is not valid JSON ({exc}); rerun acp eval") from None
        if ids is not None:
            wanted = set(ids)
            rows = [r for r in rows if r["episode_id"] in wanted]
    return header, rows


def rewrite_without(path: Path, drop_ids: set[str]) -> int:
    """Rewrite ``path`` atomically without the rows whose ``episode_id`` is in ``drop_ids``."""
    with Path(path).open(newline="", encoding="utf-8") as f:
        lines = f.read().splitlines(keepends=True)
    if not lines:
        return 0
    keep = [lines[0]]
    for ln in lines[1:]:
        cells = next(csv.reader(io.StringIO(ln)), [])
        if not cells or cells[0] not in drop_ids:
            keep.append(ln)
    _replace_text(Path(path), "".join(keep))
    return len(lines) - len(keep)
