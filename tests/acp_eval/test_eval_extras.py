"""Without the ``eval`` extra (matplotlib, tqdm) the suite still runs: results, summary, plain
progress lines, and a note that the plots were skipped; ``acp plot`` says what to install."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from typing import Any

import pytest
from test_eval_runner import quick_experiment

from acp_env.cli import main
from acp_eval.results import load_rows
from acp_eval.runner import run_experiment


@pytest.fixture
def no_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make ``import tqdm`` fail and matplotlib look uninstalled, as in a plain install."""
    monkeypatch.setitem(sys.modules, "tqdm", None)  # None in sys.modules -> ImportError
    real = importlib.util.find_spec

    def find_spec(name: str, *args: Any, **kwargs: Any) -> Any:
        return None if name.split(".")[0] == "matplotlib" else real(name, *args, **kwargs)

    monkeypatch.setattr(importlib.util, "find_spec", find_spec)


def test_run_without_the_extra_writes_results_and_summary(
    no_extra: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    report = run_experiment(quick_experiment(2), out, workers=1, progress=True)
    assert report.ran == 2 and report.failed == 0
    _, rows = load_rows(out)
    assert len(rows) == 2
    assert (out / "summary.md").stat().st_size > 0
    assert not (out / "plots").exists() or not list((out / "plots").glob("*.png"))
    err = capsys.readouterr().err
    assert "episodes: 1/2" in err and "episodes: 2/2" in err
    assert "plots skipped: matplotlib is not installed" in err


def test_acp_plot_without_matplotlib_names_the_extra(
    no_extra: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["plot", str(tmp_path)]) == 1
    err = capsys.readouterr().err.strip()
    assert err == "acp plot: error: the figures need matplotlib: pip install 'acp[eval]'"
