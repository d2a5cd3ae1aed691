"""The Ray backend gives the same rows as the local one (one Ray session for the module)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from acp_eval.results import read_raw
from acp_eval.runner import run_experiment

ray = pytest.importorskip("ray")

from eval_helpers import comparable  # noqa: E402  (after the skip; same folder)


@pytest.fixture(scope="module")
def ray_session() -> Iterator[None]:
    ray.init(num_cpus=2, include_dashboard=False, logging_level="WARNING")
    yield
    ray.shutdown()


def test_ray_and_local_give_identical_rows(ray_session: None, tmp_path: Path) -> None:
    ray_report = run_experiment("smoke", tmp_path / "ray", backend="ray", workers=2, progress=False)
    local = run_experiment(
        "smoke", tmp_path / "local", backend="local", workers=2, progress=False, finish=False
    )
    assert ray_report.failed == 0 and ray_report.ran == local.ran == ray_report.total
    assert comparable(read_raw(tmp_path / "ray" / "episodes.csv")[1]) == comparable(
        read_raw(tmp_path / "local" / "episodes.csv")[1]
    )
    assert ray.is_initialized()  # the backend leaves a Ray it did not start running
    assert (tmp_path / "ray" / "plots").is_dir()
    assert len(list((tmp_path / "ray" / "traces").glob("*.npz"))) == ray_report.total


def test_ray_resume_skips_what_is_there(ray_session: None, tmp_path: Path) -> None:
    first = run_experiment("smoke", tmp_path, backend="ray", progress=False, finish=False)
    again = run_experiment(
        "smoke", tmp_path, backend="ray", resume=True, progress=False, finish=False
    )
    assert again.ran == 0 and again.already_done == first.total
