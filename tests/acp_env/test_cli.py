"""Smoke tests of the ``acp`` command line: help, a short demo, clean errors with exit status 2."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from acp_env.cli import main

ACP = Path(sys.executable).with_name("acp")  # the console script of this environment


def run_acp(*args: str) -> subprocess.CompletedProcess[str]:
    command = [str(ACP)] if ACP.exists() else [sys.executable, "-m", "acp_env.cli"]
    env = {**os.environ, "SDL_VIDEODRIVER": "dummy", "MPLBACKEND": "Agg"}
    return subprocess.run(
        [*command, *args], capture_output=True, text=True, timeout=300, env=env, check=False
    )


def test_help_lists_the_subcommands() -> None:
    proc = run_acp("--help")
    assert proc.returncode == 0, proc.stderr
    for command in ("demo", "render", "bench"):
        assert command in proc.stdout


def test_demo_runs_and_prints_metrics() -> None:
    proc = run_acp("demo", "--no-gif", "--set", "episode.max_time=4")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("acp demo: two_rooms, method ")
    assert re.search(r"^\s+steps\s+20$", proc.stdout, re.MULTILINE), proc.stdout
    for key in ("completion_time_s", "collisions_robot_wall", "final_entropy", "team_return"):
        assert re.search(rf"^\s+{key}\s+\S+", proc.stdout, re.MULTILINE), key
    assert "Traceback" not in proc.stderr


def test_a_bad_scenario_field_is_one_clean_message_and_exit_2() -> None:
    proc = run_acp("demo", "--no-gif", "--set", "filter.n_particles=0")
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and proc.stdout.count("\n") <= 1
    assert proc.stderr.startswith("acp demo: error: scenario 'two_rooms' is invalid:")
    assert "filter.n_particles: Input should be greater than or equal to 1 (got 0)" in proc.stderr


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--set", "filter.n_particles=0"], "filter.n_particles: Input should be greater than"),
        (["--set", "robots.cont=3"], "robots.cont: unknown key (got 3); expected one of: count"),
        (["--set", "robots.count"], "--set 'robots.count': expected KEY=VALUE"),
        (["--set", "robots.count.x=1"], "robots.count is a value, not a block"),
        (["--set", "sensor.fn=0.6", "--set", "sensor.fp=0.5"], "fn + fp must be < 1"),
        (["--scenario", "three_rooms"], "unknown scenario 'three_rooms'"),
        (["--method", "nope"], "unknown policy 'nope'"),
        (["--method", "random", "--option", "horizon=3"], "does not accept options ['horizon']"),
        (["--method", "random", "--option", "horizon"], "--option 'horizon': expected NAME=VALUE"),
    ],
)
def test_bad_input_exits_2_with_one_message(
    args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["demo", "--no-gif", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("acp demo: error: ")
    assert message in err, err
    assert "Traceback" not in err


def test_demo_in_process(capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        main(
            [
                "demo",
                "--no-gif",
                "--method",
                "random",
                "--seed",
                "3",
                "--set",
                "episode.max_time=2",
                "--set",
                "robots.count=2",
            ]
        )
        == 0
    )
    out, err = capsys.readouterr()
    assert out.splitlines()[0] == "acp demo: two_rooms, method random, seed 3"
    assert re.search(r"^\s+steps\s+10$", out, re.MULTILINE)
    assert re.search(r"^\s+completion_time_s\s+—$", out, re.MULTILINE)  # NaN prints as a dash
    # progress on stderr (not a terminal here: whole lines), the episode's end last
    lines = err.splitlines()
    assert lines and all(line.startswith("  step ") for line in lines)
    assert lines[-1].startswith("  step 10/10, 2.0 s simulated, accessible mass ")


def test_unknown_subcommand_is_an_argparse_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["fly"])
    assert info.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_ctrl_c_wrapped_by_a_compiled_kernel_is_an_interruption(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """numba's dispatcher hands a KeyboardInterrupt raised inside a kernel on as a SystemError
    caused by it: the CLI must still say "interrupted" and exit 130, not print a traceback."""
    import argparse

    from acp_env.cli import dispatch

    def ctrl_c_in_a_kernel(args: argparse.Namespace) -> int:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as exc:
            raise SystemError("CPUDispatcher returned a result with an exception set") from exc

    def a_real_system_error(args: argparse.Namespace) -> int:
        raise SystemError("not an interruption")

    assert dispatch(argparse.Namespace(command="train", func=ctrl_c_in_a_kernel)) == 130
    assert capsys.readouterr().err == "acp train: interrupted\n"
    with pytest.raises(SystemError, match="not an interruption"):
        dispatch(argparse.Namespace(command="train", func=a_real_system_error))


def test_interruption_finds_the_ctrl_c_behind_a_chain() -> None:
    from acp_env.backend import interruption

    ctrl_c = KeyboardInterrupt()
    wrapped = SystemError("dispatcher")
    wrapped.__cause__ = ctrl_c
    outer = RuntimeError("outer")
    outer.__context__ = wrapped
    assert interruption(outer) is ctrl_c
    assert interruption(ValueError("plain")) is None
    loop = ValueError("a")
    loop.__context__ = ValueError("b")
    loop.__context__.__context__ = loop  # a cycle must end, not spin
    assert interruption(loop) is None
