"""episodes.csv: cell format, crash-safe appending, repair of a truncated file, reading back."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from acp_eval.results import (
    METRIC_COLUMNS,
    EpisodeLog,
    columns_for,
    format_cell,
    grid_columns,
    load_rows,
    repair,
    rewrite_without,
)


def test_cells() -> None:
    assert format_cell(None) == "" and format_cell(math.nan) == ""
    assert format_cell(True) == "1" and format_cell(np.bool_(False)) == "0"
    assert format_cell(3) == "3" and format_cell(np.int64(4)) == "4"
    assert float(format_cell(0.1 + 0.2)) == 0.1 + 0.2  # round trip
    assert format_cell([1, 2]) == "[1,2]"
    assert format_cell("two\nlines") == "two lines"


def test_columns_put_the_grid_between_the_spec_and_the_metrics() -> None:
    cols = columns_for(["robots.count", "horizon"])
    assert cols.index("robots.count") < cols.index(METRIC_COLUMNS[0])
    assert cols.count("horizon") == 1  # the grid key shares the spec column
    assert grid_columns(cols) == ["robots.count"]
    for name in (
        "scenario",
        "method",
        "n_robots",
        "n_particles",
        "horizon",
        "sigma",
        "seed",
        "completion_time_s",
        "first_detection_time_s",
        "collisions_robot_robot",
        "collisions_robot_wall",
        "max_overlap_particles",
        "unassigned_particles",
        "mean_plan_ms",
        "p95_plan_ms",
        "steps",
        "wall_time_s",
        "final_entropy",
        "tracking_error_m",
        "status",
        "message",
        "episode_id",
        "guards_distinct_doors",
    ):
        assert name in cols, name


def _row(i: int, **kw: object) -> dict[str, object]:
    return {
        "episode_id": f"id{i}",
        "status": "ok",
        "scenario": "s",
        "method": "m",
        "policy": "random",
        "mode": "clear",
        "seed": i,
        "completion_time_s": 1.5 * i,
        "success": True,
        **kw,
    }


def test_log_appends_and_reads_back(tmp_path: Path) -> None:
    path = tmp_path / "episodes.csv"
    cols = columns_for(["robots.count"])
    with EpisodeLog(path, cols) as log:
        log.write(_row(0, **{"robots.count": 2}))
        log.write(_row(1, message="boom\nbang", status="error", **{"robots.count": 2}))
    with EpisodeLog(path, cols) as log:  # reopening appends, no second header
        log.write(_row(2, **{"robots.count": 2}))
    header, rows = load_rows(path)
    assert header == cols
    assert [r["episode_id"] for r in rows] == ["id0", "id1", "id2"]
    assert rows[2]["completion_time_s"] == 3.0 and rows[0]["success"] == 1.0
    assert math.isnan(rows[0]["tracking_error_m"])
    assert rows[1]["message"] == "boom bang" and rows[1]["robots.count"] == 2
    assert len(path.read_text().splitlines()) == 4


def test_repair_drops_a_truncated_last_line(tmp_path: Path) -> None:
    path = tmp_path / "episodes.csv"
    cols = columns_for([])
    with EpisodeLog(path, cols) as log:
        for i in range(3):
            log.write(_row(i))
    text = path.read_text()
    path.write_text(text[: len(text) - 25])  # killed in the middle of the third row
    assert repair(path) == 1
    _, rows = load_rows(path)
    assert [r["episode_id"] for r in rows] == ["id0", "id1"]
    assert path.read_text().endswith("\n")
    assert repair(path) == 0  # idempotent


def test_repair_drops_a_row_of_the_wrong_width(tmp_path: Path) -> None:
    path = tmp_path / "episodes.csv"
    with EpisodeLog(path, columns_for([])) as log:
        log.write(_row(0))
    with path.open("a") as f:
        f.write("id9,ok,half a row\n")
    assert repair(path) == 1
    assert [r["episode_id"] for r in load_rows(path)[1]] == ["id0"]


def test_rewrite_without(tmp_path: Path) -> None:
    path = tmp_path / "episodes.csv"
    with EpisodeLog(path, columns_for([])) as log:
        for i in range(3):
            log.write(_row(i))
    assert rewrite_without(path, {"id1"}) == 1
    assert [r["episode_id"] for r in load_rows(path)[1]] == ["id0", "id2"]
