"""One episode of an experiment, run in a worker: spec in, a results row (and a trace) out.

:func:`run_spec` is what the local process pool and the Ray tasks execute. It never raises for a
failing episode: an exception becomes a row with ``status="error"`` and a one-line message, so
one broken episode does not stop a run. Rows are plain dicts (the parent process alone writes the
CSV); traces are small arrays the parent saves as ``.npz``.

Metrics the runner adds to the env's and the policy's (``acp_env.rollout.run_episode``):

* ``clear_time_s`` [s]: first time the belief mass in the accessible region fell below
  ``episode.clear_threshold``, in any mode (NaN if never). In ``clear`` mode it equals
  ``completion_time_s``.
* ``success`` (1/0): ``clear`` and ``find`` modes — the episode completed within ``max_time``;
  ``track`` — the target was detected at least once.
* ``guards_distinct_doors`` (1/0, NaN when not applicable): at the end every robot stands within
  ``guard_radius_m`` of a door of a room robots cannot enter, nearest door first, and no two robots
  guard the same room (paper V-C). Applicable with at least 2 robots and at least as many such
  rooms as robots.
"""

from __future__ import annotations

import contextlib
import json
import math
import signal
import threading
import time
import traceback
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from acp_env.env import ACPParallelEnv
from acp_env.maps import FloorPlan
from acp_eval.results import METRIC_COLUMNS, spec_columns
from acp_eval.specs import EpisodeSpec

__all__ = [
    "EpisodeOutcome",
    "EpisodeTimeout",
    "TraceRecorder",
    "error_outcome",
    "guard_rooms",
    "guards_distinct_doors",
    "run_spec",
]

MAX_MESSAGE_CHARS = 1000


@dataclass
class EpisodeOutcome:
    """What a worker sends back: one results row, and the per-step trace if it was asked for."""

    row: dict[str, Any]
    trace: dict[str, NDArray[Any]] | None = None


class TraceRecorder:
    """Per-step record of one episode (an ``on_step`` callback of ``run_episode``).

    Keeps, per env step (and once after reset): ``time_s`` [s], ``entropy`` [nats] (the env's
    spatial belief entropy), ``accessible_mass`` (belief mass where robots can go) and
    ``detections`` (true detections by all robots that step).
    """

    def __init__(self, clear_threshold: float) -> None:
        self.clear_threshold = clear_threshold
        self.time_s: list[float] = []
        self.entropy: list[float] = []
        self.accessible_mass: list[float] = []
        self.detections: list[int] = []
        self.clear_time_s = math.nan  # [s] first time the accessible mass fell below threshold

    def __call__(self, env: ACPParallelEnv, infos: dict[str, dict[str, Any]]) -> None:
        if not infos:
            return
        first = next(iter(infos.values()))
        mass = float(first["accessible_mass"])
        self.time_s.append(float(env.sim_time))
        self.entropy.append(float(first["entropy"]))
        self.accessible_mass.append(mass)
        self.detections.append(sum(int(info["detected"]) for info in infos.values()))
        if math.isnan(self.clear_time_s) and mass < self.clear_threshold:
            self.clear_time_s = float(env.sim_time)

    def arrays(self) -> dict[str, NDArray[Any]]:
        """The trace as arrays of equal length (one entry per step, the reset first)."""
        return {
            "time_s": np.asarray(self.time_s, dtype=np.float64),
            "entropy": np.asarray(self.entropy, dtype=np.float64),
            "accessible_mass": np.asarray(self.accessible_mass, dtype=np.float64),
            "detections": np.asarray(self.detections, dtype=np.int16),
        }


def _guardable_doors(floorplan: FloorPlan) -> tuple[list[int], NDArray[np.float64]]:
    """Doors from a room robots can enter into one they cannot: (closed room per door, centres).

    Centres: (k, 2) [m]. A door between two closed rooms cannot be guarded and is left out.
    """
    rooms: list[int] = []
    centres: list[tuple[float, float]] = []
    for door in floorplan.doors:
        shut = [r for r in (door.a, door.b) if not floorplan.room_accessible[r]]
        if not door.robot_passable and len(shut) == 1:
            rooms.append(shut[0])
            centres.append(door.rect.center)
    return rooms, np.asarray(centres, dtype=np.float64).reshape(-1, 2)


def guard_rooms(
    floorplan: FloorPlan, robot_positions: NDArray[np.float64], radius_m: float
) -> list[int | None]:
    """Per robot, the closed room whose door is nearest, if that door is within ``radius_m``.

    ``robot_positions``: (m, 2) [m]; distances are to the door's centre [m].
    """
    rooms, centres = _guardable_doors(floorplan)
    out: list[int | None] = []
    for xy in np.asarray(robot_positions, dtype=np.float64).reshape(-1, 2):
        if not rooms:
            out.append(None)
            continue
        d = np.hypot(*(centres - xy).T)
        j = int(np.argmin(d))
        out.append(rooms[j] if d[j] <= radius_m else None)
    return out


def guards_distinct_doors(
    floorplan: FloorPlan, robot_positions: NDArray[np.float64], radius_m: float
) -> float:
    """1.0 if every robot guards a different closed room's door, 0.0 if not, NaN if n/a.

    Not applicable (NaN) with fewer than 2 robots or fewer guardable closed rooms than robots.
    """
    n_robots = len(robot_positions)
    rooms, _ = _guardable_doors(floorplan)
    if n_robots < 2 or len(set(rooms)) < n_robots:
        return math.nan
    guarded = guard_rooms(floorplan, robot_positions, radius_m)
    ok = all(g is not None for g in guarded) and len(set(guarded)) == n_robots
    return 1.0 if ok else 0.0


def _one_line(text: str) -> str:
    line = " | ".join(part.strip() for part in text.strip().splitlines() if part.strip())
    return line if len(line) <= MAX_MESSAGE_CHARS else line[: MAX_MESSAGE_CHARS - 1] + "…"


def _describe(exc: BaseException) -> str:
    """``Type: message (at file.py:line in function)`` on one line."""
    where = ""
    frames = traceback.extract_tb(exc.__traceback__)
    if frames:
        f = frames[-1]
        parts = f.filename.replace("\\", "/").split("/")
        where = f" (at {'/'.join(parts[-2:])}:{f.lineno} in {f.name})"
    return _one_line(f"{type(exc).__name__}: {exc}{where}")


def error_outcome(spec: EpisodeSpec, message: str) -> EpisodeOutcome:
    """The row of an episode that failed: the spec's columns, ``status=error``, the message."""
    row = spec_columns(spec)
    row.update(status="error", message=_one_line(message))
    return EpisodeOutcome(row)


class EpisodeTimeout(Exception):
    """An episode ran past the experiment's ``episode_wall_time_s``."""


class _WallTimer:
    """Whether the ``SIGALRM`` of :func:`_wall_time_limit` has fired."""

    def __init__(self) -> None:
        self.expired = False


@contextlib.contextmanager
def _wall_time_limit(limit_s: float | None) -> Iterator[_WallTimer]:
    """Raise :class:`EpisodeTimeout` in the block once ``limit_s`` [s] of wall time pass.

    In a process's main thread (pool and Ray workers, a plain script) a ``SIGALRM`` timer
    interrupts even a step that never returns; elsewhere :func:`_deadline_check` after each
    step is the only check. A signal that lands inside a compiled (numba) kernel surfaces as
    a ``SystemError`` from the dispatcher rather than as the handler's exception, so the
    yielded timer says whether it fired, and the caller reports the timeout by that.
    """
    timer = _WallTimer()
    if limit_s is None or threading.current_thread() is not threading.main_thread():
        yield timer
        return

    def expired(signum: int, frame: Any) -> None:
        timer.expired = True
        raise EpisodeTimeout(_timeout_message(limit_s))

    previous = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, limit_s)
    try:
        yield timer
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def _timeout_message(limit_s: float) -> str:
    return f"the episode ran past its wall-time limit of {limit_s:g} s"


def _deadline_check(limit_s: float | None, t0: float, recorder: TraceRecorder) -> Any:
    """``on_step``: record the step, then raise :class:`EpisodeTimeout` past the limit."""

    def on_step(env: ACPParallelEnv, infos: dict[str, dict[str, Any]]) -> None:
        recorder(env, infos)
        if limit_s is not None and time.perf_counter() - t0 > limit_s:
            raise EpisodeTimeout(_timeout_message(limit_s))

    return on_step


def _success(metrics: dict[str, Any], mode: str) -> int:
    key = "first_detection_time_s" if mode == "track" else "completion_time_s"
    value = metrics.get(key, math.nan)
    return int(value is not None and math.isfinite(float(value)))


def run_spec(spec: EpisodeSpec) -> EpisodeOutcome:
    """Run one episode: build the env and the policy, reset both with the spec's seed, step.

    Never raises for an episode that fails (it becomes a ``status=error`` row), nor for one
    past ``spec.wall_time_limit_s`` (an error row saying so); a ``KeyboardInterrupt`` still
    propagates.
    """
    from acp_env.backend import get_backend, interruption
    from acp_env.policies import make_policy
    from acp_env.rollout import run_episode

    # choose the backend (numba's import and self-test) before the clock starts: an alarm
    # inside the self-test would otherwise read as "numba is broken" and fall back to numpy
    get_backend()
    timer = _WallTimer()
    try:
        t0 = time.perf_counter()
        with _wall_time_limit(spec.wall_time_limit_s) as timer:
            config = spec.config
            env = ACPParallelEnv(config)
            policy = make_policy(spec.policy, env, **spec.options)
            setup_s = time.perf_counter() - t0
            recorder = TraceRecorder(config.episode.clear_threshold)
            on_step = _deadline_check(spec.wall_time_limit_s, t0, recorder)
            result = run_episode(env, policy, seed=spec.seed, on_step=on_step)
        metrics = dict(result.metrics)
        metrics["setup_time_s"] = setup_s
        metrics["clear_time_s"] = recorder.clear_time_s
        metrics["success"] = _success(metrics, config.episode.mode)
        metrics["guards_distinct_doors"] = guards_distinct_doors(
            env.floorplan, env.robot_positions, spec.guard_radius_m
        )
        env.close()
    except Exception as exc:  # one failing episode must not stop the run
        interrupt = interruption(exc)  # Ctrl-C inside a compiled kernel: numba's SystemError
        if interrupt is not None:
            raise interrupt from None
        if timer.expired and not isinstance(exc, EpisodeTimeout):
            # the alarm fired inside a compiled kernel: numba re-raised it as a SystemError
            exc = EpisodeTimeout(_timeout_message(spec.wall_time_limit_s or 0.0))
        return error_outcome(spec, _describe(exc))
    row = spec_columns(spec)
    row.update(status="ok", message="")
    row.update(dict.fromkeys(METRIC_COLUMNS))  # a metric the policy does not report is blank
    extra: dict[str, Any] = {}
    for key, value in metrics.items():
        if key in METRIC_COLUMNS:
            row[key] = value
        else:
            extra[key] = value
    row["extra_metrics"] = json.dumps(extra, sort_keys=True, default=_json_default)
    return EpisodeOutcome(row, recorder.arrays() if spec.traces else None)


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)
