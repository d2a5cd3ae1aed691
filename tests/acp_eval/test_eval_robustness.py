"""``acp eval`` under misuse (issue 12): one run per folder, filesystem faults, bad values,
unreachable backends. Every case is one clean message and a documented exit status."""

from __future__ import annotations

import csv
import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_eval_runner import quick_experiment

from acp_env.cli import EXIT_BAD_INPUT, EXIT_ENVIRONMENT, main
from acp_eval.results import LOCK_FILE, FolderBusy, lock_folder, read_raw
from acp_eval.runner import run_experiment


def _data_rows(path: Path) -> int:
    return max(0, len(path.read_text().splitlines()) - 1) if path.exists() else 0


def test_a_second_run_on_a_locked_folder_is_refused_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    out = tmp_path / "run"
    out.mkdir()
    with lock_folder(out):
        assert main(["eval", "smoke", "--out", str(out), "--no-progress"]) == EXIT_BAD_INPUT
        err = capsys.readouterr().err
        assert "in use by another acp eval run" in err and f"pid {os.getpid()}" in err
        with pytest.raises(FolderBusy):
            run_experiment(quick_experiment(1), out, resume=True, progress=False)
    assert sorted(p.name for p in out.iterdir()) == [LOCK_FILE]  # no row, no meta
    # the lock went with the holder: the folder is usable again
    report = run_experiment(quick_experiment(2, max_time=1.0), out, workers=1, progress=False)
    assert report.ran == 2


def test_two_concurrent_runs_on_one_folder_never_duplicate_a_row(tmp_path: Path) -> None:
    """The issue's repro: a second ``acp eval`` (even with --resume --retry-errors) on the
    folder a running one writes to is refused while it runs; every id stays unique."""
    exp = tmp_path / "exp.yaml"
    # long enough to outlast the second run's start-up on the compiled env (24 x 40 s episodes
    # ran in about a second after issue 9's speed-ups); the first run is interrupted below
    exp.write_text(json.dumps(quick_experiment(24, max_time=600.0)))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "acp_env.cli", "eval", str(exp), "--out", str(out)]
    first = subprocess.Popen(
        [*cmd, "--workers", "1", "--no-progress", "--no-plots"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 60
        while _data_rows(out / "episodes.csv") < 1 and first.poll() is None:
            assert time.monotonic() < deadline, "the first run wrote no row"
            time.sleep(0.05)
        second = subprocess.run(
            [*cmd, "--workers", "1", "--no-progress", "--resume", "--retry-errors"],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert first.poll() is None, "the first run ended too soon for this test"
        assert second.returncode == EXIT_BAD_INPUT
        assert "in use by another acp eval run" in second.stderr
        assert "Traceback" not in second.stderr
    finally:
        first.send_signal(signal.SIGINT)
        first.communicate(timeout=60)
    ids = [r["episode_id"] for r in read_raw(out / "episodes.csv")[1]]
    assert ids and len(ids) == len(set(ids))


def test_the_summary_counts_each_episode_id_once_and_reports_repeats(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    out = tmp_path / "run"
    run_experiment(quick_experiment(3, max_time=1.0), out, workers=1, progress=False)
    lines = (out / "episodes.csv").read_text().splitlines(keepends=True)
    (out / "episodes.csv").write_text("".join(lines + lines[1:]))  # every row twice
    capsys.readouterr()
    assert main(["plot", str(out)]) == 0
    assert "3 episode id(s) more than once" in capsys.readouterr().err
    with (out / "summary.csv").open() as f:
        (line,) = list(csv.DictReader(f))
    assert line["n"] == "3"
    assert "appear more than once" in (out / "summary.md").read_text()


# ---------------------------------------------------------------------- filesystem faults


def _quick_file(tmp_path: Path) -> str:
    path = tmp_path / "quick.yaml"
    path.write_text(json.dumps(quick_experiment(2, max_time=1.0)))
    return str(path)


@pytest.mark.parametrize("where", ["a file", "under a file", "/dev/null"])
def test_an_out_that_cannot_be_a_folder_is_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture, where: str
) -> None:
    file = tmp_path / "file.txt"
    file.write_text("not a folder")
    out = {"a file": file, "under a file": file / "sub", "/dev/null": Path("/dev/null")}[where]
    code = main(["eval", _quick_file(tmp_path), "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert code == EXIT_BAD_INPUT, err
    assert "Traceback" not in err and str(out) in err
    assert file.read_text() == "not a folder"


def test_acp_plot_on_a_file_is_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    file = tmp_path / "episodes.csv"
    file.write_text("episode_id\n")
    assert main(["plot", str(file)]) == EXIT_BAD_INPUT
    assert "is not a results folder (it is a file)" in capsys.readouterr().err


def _no_space(*args: object, **kwargs: object) -> None:
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), "episodes.csv")


def test_a_full_disk_is_an_environment_failure_and_leaves_no_tmp_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    from acp_eval import results

    out = tmp_path / "run"
    monkeypatch.setattr(results.EpisodeLog, "write", _no_space)
    code = main(
        ["eval", _quick_file(tmp_path), "--out", str(out), "--workers", "1", "--no-progress"]
    )
    err = capsys.readouterr().err
    assert code == EXIT_ENVIRONMENT, err
    assert "No space left on device" in err and "Traceback" not in err
    assert not list(out.glob("*.tmp")) and (out / "meta.json").is_file()


def test_a_write_that_fails_halfway_removes_its_tmp_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from acp_eval import runner

    original = Path.write_text

    def half_then_full(self: Path, data: str, *args: object, **kwargs: object) -> int:
        original(self, data[: len(data) // 2], encoding="utf-8")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self))

    monkeypatch.setattr(Path, "write_text", half_then_full)
    with pytest.raises(OSError, match="No space"):
        runner.write_text_atomic(tmp_path / "meta.json", "{}" * 100)
    assert list(tmp_path.iterdir()) == []


def test_a_read_only_folder_is_an_environment_failure(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    def read_only(self: Path, *args: object, **kwargs: object) -> None:
        raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(self))

    monkeypatch.setattr(Path, "mkdir", read_only)
    code = main(["eval", _quick_file(tmp_path), "--out", str(tmp_path / "ro"), "--no-progress"])
    err = capsys.readouterr().err
    assert code == EXIT_ENVIRONMENT
    assert "Read-only file system" in err and "ro" in err and "Traceback" not in err


# ---------------------------------------------------------------------- backends, values


def test_an_unreachable_ray_address_fails_fast_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    pytest.importorskip("ray")
    out = tmp_path / "run"
    argv = ["eval", _quick_file(tmp_path), "--out", str(out), "--no-progress"]
    code = main([*argv, "--backend", "ray", "--address", "127.0.0.1:1"])
    err = capsys.readouterr().err
    assert code == EXIT_ENVIRONMENT
    assert "cannot reach the Ray cluster at --address 127.0.0.1:1" in err
    assert not (out / "episodes.csv").exists() and not (out / "meta.json").exists()
    # and a plain rerun is not blocked by anything the failed one left
    assert main([*argv, "--workers", "1", "--no-plots"]) == 0


def test_too_many_workers_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    code = main(["eval", _quick_file(tmp_path), "--out", str(tmp_path / "r"), "--workers", "1000"])
    assert code == EXIT_BAD_INPUT
    assert "--workers 1000 is more than" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv",
    [
        ["render", "two_rooms", "--set", "robots.count=@x"],
        ["demo", "--no-gif", "--set", "description=[unclosed"],
        ["demo", "--no-gif", "--option", "horizon={"],
    ],
    ids=["at-sign", "unclosed-list", "option"],
)
def test_set_and_option_values_that_are_not_yaml_are_bad_input(
    argv: list[str], capsys: pytest.CaptureFixture
) -> None:
    assert main(argv) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "the value is not valid YAML" in err and "Traceback" not in err


# ---------------------------------------------------------------------- bounded experiments


def test_an_alias_bomb_experiment_is_refused_quickly(tmp_path: Path) -> None:
    from acp_eval.config import ExperimentError, load_experiment

    bomb = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    bomb += [f"a{k}: &a{k} [{', '.join([f'*a{k - 1}'] * 10)}]" for k in range(1, 9)]
    path = tmp_path / "bomb.yaml"
    path.write_text(
        "\n".join(bomb) + "\nscenarios: [{name: two_rooms}]\nseeds: 1\n"
        "methods: [{name: random, junk: *a8}]\n"
    )
    with pytest.raises(ExperimentError, match="expands through YAML aliases"):
        load_experiment(path)


def test_an_oversized_grid_is_one_clear_error_before_anything_expands(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """The issue's 8 keys x 10 values: a MemoryError after 16 s at 3.6 GB before."""
    experiment = {
        **quick_experiment(2),
        "grid": {f"option_{k}": list(range(10)) for k in range(8)},
    }
    path = tmp_path / "grid.yaml"
    path.write_text(json.dumps(experiment))
    assert main(["eval", str(path), "--out", str(tmp_path / "r"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "200,000,000 episodes" in err and "at most 100,000" in err


def test_too_many_scenario_variants_are_refused_from_the_counts() -> None:
    from acp_eval.config import ExperimentError, load_experiment

    experiment = {
        **quick_experiment(1),
        "grid": {
            "filter.n_particles": list(range(10, 1010)),
            "sensor.fn": [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9],
            "robots.count": [1, 2],
        },
    }
    with pytest.raises(ExperimentError, match=r"20,000 scenario variants .* at most 10,000"):
        load_experiment(experiment)


# ---------------------------------------------------------------------- wall-time limit


def test_an_episode_past_its_wall_time_limit_is_an_error_row(tmp_path: Path) -> None:
    """Episodes in ``track`` mode never terminate: each runs until its wall-time limit (a
    clearing episode of 200 particles can end within 0.5 s on a fast CPU)."""
    experiment = {**quick_experiment(2, max_time=1e5), "episode_wall_time_s": 0.5}
    experiment["scenarios"][0]["overrides"]["episode.mode"] = "track"  # type: ignore[index]
    report = run_experiment(experiment, tmp_path / "r", workers=1, progress=False, finish=False)
    assert (report.ran, report.failed) == (2, 2)
    _, rows = read_raw(tmp_path / "r" / "episodes.csv")
    assert all("wall-time limit of 0.5 s" in r["message"] for r in rows)


def test_a_step_that_never_returns_is_interrupted_by_the_limit(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The SIGALRM path: a policy stuck inside one act() call (no step ever ends)."""
    import acp_env.policies as policies
    from acp_eval.config import load_experiment
    from acp_eval.episode import run_spec
    from acp_eval.specs import expand

    config, base, _ = load_experiment({**quick_experiment(1), "episode_wall_time_s": 0.3})
    (spec,) = expand(config, base)
    woke_up: list[bool] = []

    class Stuck:
        def reset(self, seed: int | None = None) -> None:
            pass

        def act(self, observations: object, infos: object) -> object:
            time.sleep(60)
            woke_up.append(True)  # reached only if nothing interrupted the sleep
            return {}

    monkeypatch.setattr(policies, "make_policy", lambda name, env, **options: Stuck())
    outcome = run_spec(spec)
    assert outcome.row["status"] == "error"
    assert "wall-time limit of 0.3 s" in outcome.row["message"]
    assert woke_up == []


@pytest.mark.parametrize(
    ("option", "value"),
    [("tolerance", -1.0), ("stuck_time_s", float("nan")), ("replan_period_s", 0.0)],
)
def test_follower_options_are_validated_before_anything_runs(
    tmp_path: Path, option: str, value: float
) -> None:
    from acp_eval.config import ExperimentError

    experiment = quick_experiment(1)
    experiment["methods"] = [{"name": "pf_dwaa", option: value}]
    with pytest.raises(ExperimentError, match=rf"{option} must be a (finite )?number > 0"):
        run_experiment(experiment, tmp_path / "r", progress=False)
    assert not (tmp_path / "r").exists()


def test_a_header_only_results_file_does_not_block_a_plain_rerun(tmp_path: Path) -> None:
    """What a run stopped before its first episode (e.g. the Ray hang of old) left behind."""
    from acp_eval.results import columns_for

    out = tmp_path / "r"
    out.mkdir()
    (out / "episodes.csv").write_text(",".join(columns_for([])) + "\n")
    report = run_experiment(quick_experiment(1, max_time=1.0), out, workers=1, progress=False)
    assert report.ran == 1
    assert len(read_raw(out / "episodes.csv")[1]) == 1


def test_a_non_numeric_cell_is_named_by_file_line_and_column(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    out = tmp_path / "run"
    run_experiment(quick_experiment(2, max_time=1.0), out, workers=1, progress=False)
    header, rows = read_raw(out / "episodes.csv")
    rows[1]["steps"] = "lots"
    with (out / "episodes.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, header, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    assert main(["plot", str(out)]) == EXIT_BAD_INPUT
    assert "episodes.csv, line 3, column steps: 'lots' is not a number" in capsys.readouterr().err


def test_a_results_file_that_is_not_text_is_named(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    out = tmp_path / "run"
    out.mkdir()
    (out / "episodes.csv").write_bytes(b"\xff\xfe\x00binary")
    assert main(["plot", str(out)]) == EXIT_BAD_INPUT
    assert "episodes.csv is not UTF-8 text" in capsys.readouterr().err


def test_a_limit_that_fires_inside_a_compiled_kernel_is_still_reported_as_the_limit(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A ``SIGALRM`` that lands inside a numba kernel comes back from the dispatcher as
    ``SystemError: ... returned a result with an exception set`` (seen in CI): the row must
    still name the wall-time limit, not the dispatcher."""
    import acp_env.policies as policies
    from acp_eval.config import load_experiment
    from acp_eval.episode import EpisodeTimeout, run_spec
    from acp_eval.specs import expand

    config, base, _ = load_experiment({**quick_experiment(1), "episode_wall_time_s": 0.2})
    (spec,) = expand(config, base)

    class InsideAKernel:
        def reset(self, seed: int | None = None) -> None:
            pass

        def act(self, observations: object, infos: object) -> object:
            try:
                time.sleep(60)
            except EpisodeTimeout as exc:  # what numba's dispatcher does with it
                raise SystemError("CPUDispatcher returned a result with an exception set") from exc
            return {}

    monkeypatch.setattr(policies, "make_policy", lambda name, env, **options: InsideAKernel())
    outcome = run_spec(spec)
    assert outcome.row["status"] == "error"
    assert outcome.row["message"].startswith("EpisodeTimeout: ")
    assert "wall-time limit of 0.2 s" in outcome.row["message"]


def test_the_backend_is_chosen_before_the_wall_clock_starts(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A numba self-test slower than the limit must not be cut short by the alarm (which
    read as "numba is broken" and silently switched the worker to numpy)."""
    import acp_env._kernels as kernels
    import acp_env.backend as backend
    from acp_eval.config import load_experiment
    from acp_eval.episode import run_spec
    from acp_eval.specs import expand

    real_self_test = kernels.self_test

    def slow_self_test() -> None:
        time.sleep(0.5)
        real_self_test()

    monkeypatch.setattr(kernels, "self_test", slow_self_test)
    monkeypatch.setattr(backend, "_state", backend._State())
    monkeypatch.delenv(backend.ENV_VAR, raising=False)
    config, base, _ = load_experiment(
        {**quick_experiment(1, max_time=1e5), "episode_wall_time_s": 0.3}
    )
    (spec,) = expand(config, base)
    outcome = run_spec(spec)
    assert "wall-time limit of 0.3 s" in outcome.row["message"]
    assert backend.get_backend() == "numba"


def test_ctrl_c_inside_a_compiled_kernel_interrupts_instead_of_failing_the_episode(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Ctrl-C that lands inside a numba kernel arrives as the dispatcher's ``SystemError`` with
    the ``KeyboardInterrupt`` as its cause: the episode must not become an error row (a rerun
    with --resume would then skip it), the interruption must go on up."""
    import acp_env.policies as policies
    from acp_eval.config import load_experiment
    from acp_eval.episode import run_spec
    from acp_eval.specs import expand

    config, base, _ = load_experiment(quick_experiment(1))
    (spec,) = expand(config, base)

    class CtrlCInsideAKernel:
        def reset(self, seed: int | None = None) -> None:
            pass

        def act(self, observations: object, infos: object) -> object:
            try:
                raise KeyboardInterrupt
            except KeyboardInterrupt as exc:
                raise SystemError("CPUDispatcher returned a result with an exception set") from exc

    monkeypatch.setattr(policies, "make_policy", lambda name, env, **options: CtrlCInsideAKernel())
    with pytest.raises(KeyboardInterrupt):
        run_spec(spec)


def test_an_interrupted_local_pool_leaves_no_manager_thread_behind() -> None:
    """After Ctrl-C the pool's manager thread must have closed its wake-up pipe before the
    interpreter exits; racing that close printed an EBADF traceback after a clean Ctrl-C."""
    import threading
    from concurrent.futures import process

    from acp_eval.backends import run_local
    from acp_eval.config import load_experiment
    from acp_eval.specs import expand

    config, base, _ = load_experiment(quick_experiment(6, max_time=5.0))
    outcomes = run_local(expand(config, base), _slow_outcome, workers=2)
    next(outcomes)
    outcomes.close()  # what an interruption does to the generator
    managers = [t for t in threading.enumerate() if isinstance(t, process._ExecutorManagerThread)]
    assert managers == []


def _slow_outcome(spec: object) -> object:
    from acp_eval.episode import error_outcome

    time.sleep(0.2 if spec.seed == spec.seed // 2 * 2 else 2.0)  # type: ignore[attr-defined]
    return error_outcome(spec, "slow")  # type: ignore[arg-type]
