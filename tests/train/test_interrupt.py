"""``acp train`` stopped by Ctrl-C (SIGINT) before its first checkpoint: a rerun takes it."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from acp_env.config import ScenarioConfig
from train.config import load_train_config
from train.trainer import CONFIG_FILE, latest_checkpoint, train

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")

ACP = [sys.executable, "-c", "import sys; from acp_env.cli import main; sys.exit(main())"]


def tiny_config(small_scenario: ScenarioConfig, tmp_path: Path, total_steps: int) -> Path:
    scenario = tmp_path / "small.yaml"
    scenario.write_text(yaml.safe_dump(small_scenario.model_dump(mode="json")))  # inf as .inf
    config = {
        "name": "tiny",
        "total_steps": total_steps,
        "seed": 0,
        "env": {"copies": 1, "teammates": "random", "scenario": str(scenario)},
        "policy": {"channels": [2, 2], "pool": [2, 2], "features_dim": 4, "net_arch": [4]},
        "ppo": {"n_steps": 16, "batch_size": 32, "n_epochs": 1},
        "checkpoint": {"every": 10**9},  # none before the interruption
        "eval": {"at_end": False, "reference": None},
        "progress_bar": False,
    }
    path = tmp_path / "tiny.yaml"
    path.write_text(json.dumps(config))
    return path


def test_ctrl_c_before_the_first_checkpoint_leaves_a_folder_a_rerun_accepts(
    small_scenario: ScenarioConfig, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    long_run = tiny_config(small_scenario, tmp_path, total_steps=10**7)
    env = {**os.environ, "SDL_VIDEODRIVER": "dummy"}
    proc = subprocess.Popen(
        [*ACP, "train", str(long_run), "--out", str(out)],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # a shell's background job inherits SIGINT ignored, and Python then keeps it ignored
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.monotonic() + 120
    while not (out / "tb").exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)  # learning has started: the logger made tb/
    assert proc.poll() is None, proc.communicate()
    time.sleep(3.0)  # well inside learning: past the first env steps (and any kernel loading)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "interrupted" in stderr, stderr[-3000:]
    assert (out / CONFIG_FILE).is_file() and latest_checkpoint(out) is None
    # a rerun and a --resume both start the run afresh
    short_run = load_train_config(tiny_config(small_scenario, tmp_path, total_steps=32))
    result = train(short_run, out, resume=True)
    assert result.num_timesteps == 32 and (out / "model.zip").is_file()
    # a folder that holds a trained model is still refused without --resume
    with pytest.raises(ValueError, match="already holds a run"):
        train(short_run, out)
