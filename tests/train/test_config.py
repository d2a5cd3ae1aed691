"""Training configs: shipped files validate; bad input is one line naming the field."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml

from acp_env.config import config_dir
from acp_env.policies import available_policies
from train.cli import main as train_main
from train.config import TrainConfig, TrainConfigError, list_train_configs, load_train_config

BASE: dict[str, Any] = {
    "total_steps": 100,
    "eval": {"reference": "random"},
    "env": {"teammates": "random"},
}


def _policies(path: Path) -> set[str]:
    data = yaml.safe_load(path.read_text())
    return {
        data.get("eval", {}).get("reference") or "random",
        data.get("env", {}).get("teammates", "random"),
    }


@pytest.mark.parametrize("name", list_train_configs())
def test_shipped_configs_validate(name: str) -> None:
    missing = _policies(config_dir() / "train" / f"{name}.yaml") - set(available_policies())
    if missing:
        pytest.skip(f"policies {sorted(missing)} are not registered")
    cfg = load_train_config(name)
    assert isinstance(cfg, TrainConfig) and cfg.name == name
    learners = cfg.env.scenario_config.robots.count - len(cfg.env.scripted)
    assert learners >= 1 and cfg.n_slots == cfg.env.copies * learners


def test_shipped_configs_exist() -> None:
    assert {"smoke", "ppo_two_rooms"} <= set(list_train_configs())


def test_defaults_and_derived_fields() -> None:
    cfg = load_train_config(BASE, {"env.controlled": ["robot_1", "robot_3"]})
    assert cfg.algorithm == "ppo" and cfg.hyperparameters.n_epochs == 2
    assert cfg.env.scripted == ("robot_0", "robot_2")
    assert cfg.n_slots == 8 * 2
    sac = load_train_config(BASE, {"algorithm": "sac"})
    assert sac.hyperparameters.buffer_size == 20_000


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"ppo.n_steps": 0}, "ppo.n_steps: Input should be greater than or equal to 1 (got 0)"),
        ({"env.copis": 2}, "env.copis: Extra inputs are not permitted"),
        ({"env.controlled": ["robot_9"]}, "env: controlled must list distinct robots"),
        ({"env.overrides": {"robots.count": 0}}, "robots.count: Input should be greater"),
        ({"env.scenario": "nowhere"}, "unknown scenario 'nowhere'"),
        ({"env.workers": 9, "env.copies": 2}, "workers (9) must not exceed copies (2)"),
        ({"sac": {"tau": 0.1}}, "sac: hyperparameters of sac given but algorithm is 'ppo'"),
        ({"eval.reference": "nosuch"}, "reference: unknown policy 'nosuch'"),
        ({"eval.first_seed": 3}, "eval.first_seed: the held-out seeds [3, 8) overlap"),
        ({"policy.net_arch": [0]}, "net_arch: every entry must be in [1, 4096]"),
        ({"algorithm": "dqn"}, "algorithm: Input should be 'ppo' or 'sac'"),
    ],
)
def test_errors_name_the_field_on_one_line(overrides: dict[str, Any], message: str) -> None:
    with pytest.raises(TrainConfigError) as err:
        load_train_config(BASE, overrides)
    text = str(err.value)
    assert message in text and "\n" not in text


def test_missing_total_steps_and_bad_files(tmp_path: Path) -> None:
    with pytest.raises(TrainConfigError, match="total_steps: Field required"):
        load_train_config({})
    bad = tmp_path / "bad.yaml"
    bad.write_text("total_steps: [1,\n")
    with pytest.raises(TrainConfigError, match="not valid YAML"):
        load_train_config(bad)
    with pytest.raises(TrainConfigError, match="not found"):
        load_train_config(tmp_path / "missing.yaml")
    with pytest.raises(TrainConfigError, match="unknown train config 'nosuch'"):
        load_train_config("nosuch")


def test_cli_prints_one_line_and_exits_2(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    assert train_main(["train", "smoke", "--out", str(tmp_path), "--set", "ppo.n_epochs=0"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("acp train: error: train config 'smoke' is invalid: ppo.n_epochs")
    assert "\n" not in err
    assert train_main(["train", "smoke", "--out", str(tmp_path / "none"), "--resume"]) == 2
    assert "holds no run" in capsys.readouterr().err
    assert train_main(["train", "smoke", "--set", "oops"]) == 2
    assert "expected KEY=VALUE" in capsys.readouterr().err
