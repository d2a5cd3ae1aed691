"""Shared fixtures: a small hand-made, non-square floor plan with known geometry.

``small_map`` (all lengths in metres, wall thickness 0.3 m, raster cell 0.05 m)::

    y
    4.3 ┌──────────┐
        │  closet  │  x 1.0..2.5, y 3.3..4.3, NOT accessible
    3.3 └──┐    ┌──┘
    3.0 ───┘door└──────────────────────     closet door: x 1.45..2.05, y 3.0..3.3
        │                               │ ┌─────────────┐ 2.0
        │          west                 door   east     │   west-east door:
        │   x 0..6, y 0..3              │ │ x 6.3..9.3  │   x 6.0..6.3, y 1.1..1.9
        │                               │ │ y 0..2      │
    0.0 └───────────────────────────────┘ └─────────────┘
        0                               6 6.3           9.3  x

The rooms differ in size and the map is wider than tall, so swapped axes fail the tests.
"""

from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any

import pytest

from acp_env.config import MapConfig, ScenarioConfig
from acp_env.maps import FloorPlan

# One numba cache for the whole run (and the next ones), shared with the subprocesses the tests
# start, so compiled kernels are built once: set before the
# first kernel is compiled (acp_env imports numba only then).
os.environ.setdefault(
    "NUMBA_CACHE_DIR", str(Path(__file__).resolve().parent.parent / ".pytest_cache" / "numba")
)

SMALL_MAP: dict[str, Any] = {
    "wall_thickness": 0.3,
    "cell_size": 0.05,
    "rooms": [
        {"name": "west", "x": [0.0, 6.0], "y": [0.0, 3.0], "accessible": True},
        {"name": "east", "x": [6.3, 9.3], "y": [0.0, 2.0], "accessible": True},
        {"name": "closet", "x": [1.0, 2.5], "y": [3.3, 4.3], "accessible": False},
    ],
    "doors": [
        {"rooms": ["west", "east"], "at": 1.5, "width": 0.8},
        {"rooms": ["west", "closet"], "at": 1.75, "width": 0.6},
    ],
}

SMALL_SCENARIO: dict[str, Any] = {
    "name": "small",
    "map": SMALL_MAP,
    "robots": {
        "count": 2,
        "radius": 0.3,
        "max_speed": 2.0,
        "starts": [[1.0, 1.0], [3.0, 1.5], [5.0, 2.0], [7.5, 1.0]],
    },
    "target": {"start_rooms": ["closet"], "sigma": 0.05},
    "filter": {"n_particles": 300, "sigma": 0.15},
    "episode": {"mode": "clear", "dt": 0.2, "max_time": 60.0},
}


@pytest.fixture
def small_scenario_data() -> dict[str, Any]:
    """A fresh, mutable copy of a raw scenario on the small map."""
    return copy.deepcopy(SMALL_SCENARIO)


@pytest.fixture(scope="session")
def small_floorplan() -> FloorPlan:
    return FloorPlan(MapConfig.model_validate(SMALL_MAP))


@pytest.fixture(scope="session")
def small_scenario() -> ScenarioConfig:
    return ScenarioConfig.model_validate(SMALL_SCENARIO)


# ------------------------------------------------------------------ parallel runs (pytest-xdist)
def pytest_configure(config: pytest.Config) -> None:
    """With ``-n N`` (the Makefile's ``pytest`` target), the controlling process first runs
    ``acp warmup`` in a subprocess: on a cold cache it compiles every kernel family in parallel
    into the shared cache above, instead of each test worker compiling the same kernels at the
    same time; on a warm one it only loads them (a few seconds). Nothing is imported here."""
    workers = getattr(config.option, "numprocesses", None)
    if hasattr(config, "workerinput") or not workers:
        return
    if os.environ.get("ACP_BACKEND", "numba").strip().lower() == "numpy":
        return
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-m", "acp_env.cli", "warmup"],
        cwd=Path(__file__).resolve().parent.parent,
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
    if proc.returncode != 0:  # the tests that need the kernels then fail (or compile) by themselves
        print(f"acp warmup before the tests failed: {proc.stderr.strip()[-1000:]}", file=sys.stderr)


# ------------------------------------------------------------------ process exit after the run
# One CI run (860 passed) ended in "Segmentation fault" (exit 139) *after* pytest's summary:
# a crash in interpreter teardown, where torch, numba/llvmlite, Ray, pygame and pymunk, all
# loaded into this one process, run their native destructors in an order none of them controls
# (the same class of crash as pytorch/pytorch#84756). With ``ACP_TEST_HARD_EXIT=1`` (the
# Makefile's ``pytest`` target sets it) the process leaves with pytest's own exit status once
# pytest is done; plain ``pytest`` keeps the normal teardown, and ``PYTHONFAULTHANDLER=1`` (also
# set by the Makefile) prints the native stack if a teardown crash ever happens there.
_EXIT_STATUS: list[int] = []


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    _EXIT_STATUS.append(int(exitstatus))


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config: pytest.Config) -> None:
    if os.environ.get("ACP_TEST_HARD_EXIT") == "1" and _EXIT_STATUS:
        import sys

        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_EXIT_STATUS[-1])
