"""``acp eval`` end to end on the local backend: smoke run, determinism, resume, failures,
interruption by Ctrl-C and by kill."""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from eval_helpers import comparable

from acp_env.cli import main
from acp_eval.config import load_experiment
from acp_eval.episode import EpisodeOutcome, run_spec
from acp_eval.results import load_rows, read_raw, repair
from acp_eval.runner import run_experiment
from acp_eval.specs import EpisodeSpec, expand


def failing_on_seed_1(spec: EpisodeSpec) -> EpisodeOutcome:
    """An episode function with an injected failure (module level: spawn workers import it)."""
    if spec.seed == 1:
        raise RuntimeError("injected failure")
    return run_spec(spec)


def quick_experiment(n_seeds: int, max_time: float = 6.0) -> dict[str, object]:
    return {
        "name": "quick",
        "scenarios": [
            {
                "name": "two_rooms",
                "overrides": {
                    "robots.count": 2,
                    "filter.n_particles": 200,
                    "episode.max_time": max_time,
                },
            }
        ],
        "methods": [{"name": "random"}],
        "seeds": n_seeds,
        "snapshot": {"enabled": False},
    }


@pytest.fixture(scope="module")
def smoke(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The shipped smoke experiment through the CLI, local backend, 2 workers."""
    out = tmp_path_factory.mktemp("smoke") / "run"
    assert main(["eval", "smoke", "--out", str(out), "--workers", "2", "--no-progress"]) == 0
    return out


@pytest.fixture(scope="module")
def smoke_specs() -> list[EpisodeSpec]:
    config, base, _ = load_experiment("smoke")
    return expand(config, base)


def test_smoke_writes_every_result_file(smoke: Path, smoke_specs: list[EpisodeSpec]) -> None:
    _, rows = load_rows(smoke)
    assert sorted(r["episode_id"] for r in rows) == sorted(s.episode_id for s in smoke_specs)
    assert {r["status"] for r in rows} == {"ok"}
    assert {r["method"] for r in rows} == {"random", "pf_dwaa"}
    config_text = load_experiment("smoke").text
    assert (smoke / "experiment.yaml").read_text() == config_text
    meta = json.loads((smoke / "meta.json").read_text())
    assert meta["acp_version"] and meta["n_episodes"] == len(smoke_specs)
    assert meta["runs"][-1]["ran"] == len(smoke_specs) and not meta["runs"][-1]["interrupted"]
    for name in ("summary.csv", "summary.md"):
        assert (smoke / name).stat().st_size > 0
    assert len(list((smoke / "traces").glob("*.npz"))) == len(smoke_specs)
    pngs = sorted(p.name for p in (smoke / "plots").glob("*.png"))
    assert "snapshot_two_rooms__pf_dwaa.png" in pngs
    assert any(p.startswith("traces_") for p in pngs)
    assert any(p.startswith("methods_") for p in pngs)


def test_results_do_not_depend_on_the_number_of_workers(smoke: Path, tmp_path: Path) -> None:
    run_experiment("smoke", tmp_path / "one", workers=1, progress=False, finish=False)
    one = comparable(read_raw(tmp_path / "one" / "episodes.csv")[1])
    two = comparable(read_raw(smoke / "episodes.csv")[1])
    assert one == two


def test_plot_redraws_from_the_files(
    smoke: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    copy = tmp_path / "copy"
    shutil.copytree(smoke, copy, ignore=shutil.ignore_patterns("plots", "summary.*"))
    assert main(["plot", str(copy)]) == 0
    assert (copy / "summary.md").is_file()
    assert len(list((copy / "plots").glob("*.png"))) == len(list((smoke / "plots").glob("*.png")))


def test_resume_after_an_interruption_runs_exactly_the_missing_episodes(
    smoke: Path, tmp_path: Path
) -> None:
    out = tmp_path / "resumed"
    out.mkdir()
    lines = (smoke / "episodes.csv").read_text().splitlines(keepends=True)
    kept, partial = lines[:3], lines[3][:40]  # header, two rows, then a torn third row
    (out / "episodes.csv").write_text("".join(kept) + partial)
    report = run_experiment("smoke", out, workers=2, resume=True, progress=False, finish=False)
    assert report.already_done == 2 and report.ran == report.total - 2
    text = (out / "episodes.csv").read_text()
    assert text.startswith("".join(kept))  # the rows that were there are untouched
    _, rows = read_raw(out / "episodes.csv")
    ids = [r["episode_id"] for r in rows]
    assert len(ids) == len(set(ids)) == report.total
    assert comparable(rows) == comparable(read_raw(smoke / "episodes.csv")[1])
    again = run_experiment("smoke", out, resume=True, progress=False, finish=False)
    assert again.ran == 0 and again.already_done == report.total


def test_an_existing_results_file_needs_resume(smoke: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["eval", "smoke", "--out", str(smoke), "--no-progress"]) == 2
    assert "--resume" in capsys.readouterr().err


def test_a_failing_episode_is_recorded_and_the_others_go_on(tmp_path: Path) -> None:
    report = run_experiment(
        quick_experiment(4), tmp_path, workers=2, progress=False, episode_fn=failing_on_seed_1
    )
    assert (report.ran, report.failed) == (4, 1)
    _, rows = load_rows(tmp_path)
    by_seed = {r["seed"]: r for r in rows}
    assert by_seed[1]["status"] == "error"
    assert "RuntimeError: injected failure" in by_seed[1]["message"]
    assert all(by_seed[s]["status"] == "ok" for s in (0, 2, 3))
    summary = (tmp_path / "summary.md").read_text()
    assert "(+1 errors)" in summary
    # --resume --retry-errors runs the failed one again (now with the real episode function)
    again = run_experiment(
        quick_experiment(4),
        tmp_path,
        workers=1,
        resume=True,
        retry_errors=True,
        progress=False,
        finish=False,
    )
    assert (again.ran, again.failed) == (1, 0)
    _, rows = load_rows(tmp_path)
    assert sorted(r["seed"] for r in rows) == [0, 1, 2, 3]
    assert {r["status"] for r in rows} == {"ok"}


def _data_rows(path: Path) -> int:
    return max(0, len(path.read_text().splitlines()) - 1) if path.exists() else 0


def _as_from_a_shell() -> None:
    """In the child before exec: SIGINT as from a shell (default disposition, not blocked).

    An ignored or blocked SIGINT is inherited across exec; in full `make test` sessions the
    child twice ran to the end (exit 0) after SIGINT, as it does when the signal is ignored or
    blocked, while the test alone passed. This keeps the test independent of that state."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, [signal.SIGINT])
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["ctrl-c", "kill-9"])
def test_an_interrupted_run_keeps_a_valid_file_and_resumes(tmp_path: Path, sig: int) -> None:
    exp = tmp_path / "exp.yaml"
    exp.write_text(json.dumps(quick_experiment(24, max_time=40.0)))  # JSON is YAML
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "acp_env.cli",
            "eval",
            str(exp),
            "--out",
            str(out),
            "--workers",
            "2",
            "--no-progress",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        preexec_fn=_as_from_a_shell,
    )
    deadline = time.monotonic() + 60
    while _data_rows(out / "episodes.csv") < 3 and proc.poll() is None:
        assert time.monotonic() < deadline, "no rows appeared"
        time.sleep(0.05)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    if sig == signal.SIGINT:
        state = (signal.getsignal(signal.SIGINT), signal.pthread_sigmask(signal.SIG_BLOCK, []))
        assert proc.returncode == 130, f"pytest's SIGINT handler and mask: {state}"
        assert "interrupted" in err and "--resume" in err and "Traceback" not in err
    else:
        assert proc.returncode == -signal.SIGKILL
    repair(out / "episodes.csv")  # a kill may leave a torn last line; resume does this too
    header, rows = read_raw(out / "episodes.csv")
    done = len(rows)
    assert 3 <= done < 24
    assert all(len(r) == len(header) and r["status"] == "ok" for r in rows)
    report = run_experiment(exp, out, workers=2, resume=True, progress=False, finish=False)
    assert report.already_done == done and report.ran == 24 - done
    ids = [r["episode_id"] for r in read_raw(out / "episodes.csv")[1]]
    assert len(ids) == len(set(ids)) == 24


def test_cli_exit_status_1_when_episodes_failed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    from acp_eval import runner

    def fake(*args: object, **kwargs: object) -> runner.RunReport:
        return runner.RunReport(tmp_path, total=3, already_done=0, ran=3, failed=1)

    monkeypatch.setattr(runner, "run_experiment", fake)
    assert main(["eval", "smoke", "--out", str(tmp_path), "--no-progress"]) == 1
    assert "1 episode(s) failed" in capsys.readouterr().err


def test_rows_an_edited_experiment_dropped_stay_on_disk_but_out_of_the_summary(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """Rows the experiment no longer has (here a dropped seed; equally an older model) are kept
    for a later --resume but not averaged into the summary."""
    out = tmp_path / "run"
    run_experiment(quick_experiment(3, max_time=1.0), out, workers=1, progress=False)
    report = run_experiment(
        quick_experiment(2, max_time=1.0), out, workers=1, resume=True, progress=False
    )
    assert report.ran == 0 and report.already_done == 2
    assert "not episodes of this experiment" in capsys.readouterr().err
    assert len(load_rows(out)[1]) == 3  # kept on disk
    with (out / "summary.csv").open() as f:
        (line,) = list(csv.DictReader(f))
    assert line["n"] == "2"
    back = run_experiment(
        quick_experiment(3, max_time=1.0), out, workers=1, resume=True, progress=False
    )
    assert back.ran == 0  # the kept row serves again
    with (out / "summary.csv").open() as f:
        assert next(csv.DictReader(f))["n"] == "3"
