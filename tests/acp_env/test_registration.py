"""Registration: ids usable in a fresh interpreter, also beside a user's ``train.py``."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import gymnasium
import pettingzoo

import acp_env

MAKE_SINGLE_ROBOT = """
import sys
import gymnasium
env = gymnasium.make({env_id!r}, teammates="random", overrides={{"episode.max_time": 0.4}})
env.reset(seed=0)
for _ in range(2):
    _, _, terminated, truncated, info = env.step(env.action_space.sample())
assert truncated and info["episode_metrics"]["steps"] == 2
print("made", type(env.unwrapped).__name__)
"""


def run_python(code: str, cwd: Path, script: str | None = None) -> subprocess.CompletedProcess:
    """``python -c code`` (or ``python script`` holding ``code``) in ``cwd``, a fresh process."""
    env = {**os.environ, "SDL_VIDEODRIVER": "dummy", "PYTHONPATH": ""}
    if script is None:
        args = [sys.executable, "-c", code]
    else:
        (cwd / script).write_text(code)
        args = [sys.executable, script]
    return subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


def test_gymnasium_module_prefix_in_a_fresh_interpreter(tmp_path: Path) -> None:
    result = run_python(MAKE_SINGLE_ROBOT.format(env_id="acp_env:acp/SingleRobot-v0"), tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["made", "SingleRobotEnv"]


def test_import_acp_env_registers_without_train(tmp_path: Path) -> None:
    code = "import acp_env, sys\nassert 'train' not in sys.modules\n" + MAKE_SINGLE_ROBOT.format(
        env_id="acp/SingleRobot-v0"
    )
    result = run_python(code, tmp_path)
    assert result.returncode == 0, result.stderr


def test_a_user_script_called_train_py_is_not_shadowed_nor_run_twice(tmp_path: Path) -> None:
    """``python train.py`` that makes the env: the user's module stays theirs, runs once."""
    (tmp_path / "baselines.py").write_text("MINE = True\n")
    code = (
        "print('user script runs')\nimport acp_env, baselines\n"
        + MAKE_SINGLE_ROBOT.format(env_id="acp/SingleRobot-v0")
        + "policy = acp_env.policies.make_policy('pf_dwaa', acp_env.parallel_env('two_rooms'))\n"
        + "assert baselines.MINE and sys.modules['baselines'] is baselines\n"
        + "assert type(policy).__module__.startswith('baselines.')\n"
    )
    result = run_python(code, tmp_path, script="train.py")
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["user", "script", "runs", "made", "SingleRobotEnv"]
    # a user module named train imported first keeps its place in sys.modules
    (tmp_path / "main.py").write_text(
        "import train as mine\nimport sys, acp_env.registration as r\n"
        "wrappers = r.import_acp_module('train.wrappers')\n"
        "assert sys.modules['train'] is mine and hasattr(wrappers, 'SingleRobotEnv')\n"
    )
    result = run_python("", tmp_path, script="main.py")
    assert result.returncode == 0, result.stderr


def test_registries_hold_the_ids() -> None:
    assert "acp/SingleRobot-v0" in gymnasium.registry
    assert gymnasium.spec("acp/SingleRobot-v0").entry_point == (
        "acp_env.registration:single_robot_env"
    )
    if hasattr(pettingzoo, "parallel_registry"):  # pettingzoo >= 1.28
        names = ["search", *acp_env.list_scenarios()]
        assert {f"acp/{n}-v0" for n in names} <= set(pettingzoo.parallel_registry)
