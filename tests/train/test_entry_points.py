"""The three entry points ``train`` declares, plugged into ``acp_env`` as installed ones would be.

``pyproject.toml`` declares ``sb3`` (``acp_env.policies``), ``train`` (``acp_env.commands``) and
``train`` (``acp_env.benchmarks``); these tests resolve the same ``module:attr`` strings through
``importlib.metadata.EntryPoint`` and hand them to ``acp_env``'s discovery, so they pass before
the package is reinstalled with the new entry points.
"""

from __future__ import annotations

import json
from importlib.metadata import EntryPoint
from pathlib import Path
from typing import Any

import pytest
import yaml

import acp_bench.harness
import acp_env
import acp_env.cli
import acp_env.policies
from acp_env.config import ScenarioConfig
from acp_env.rollout import run_episode
from train.policy import SB3Policy

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")

DECLARED = {
    "acp_env.policies": EntryPoint("sb3", "train.policy:make_sb3_policy", "acp_env.policies"),
    "acp_env.commands": EntryPoint("train", "train.cli:register", "acp_env.commands"),
    "acp_env.benchmarks": EntryPoint("train", "train.bench:run", "acp_env.benchmarks"),
}


def _with_declared(real: Any) -> Any:
    def entry_points(group: str) -> list[EntryPoint]:
        found = list(real(group=group))
        if group in DECLARED:
            found = [ep for ep in found if ep.name != DECLARED[group].name] + [DECLARED[group]]
        return found

    return entry_points


@pytest.fixture
def declared(monkeypatch: pytest.MonkeyPatch) -> None:
    for module in (acp_env.cli, acp_env.policies, acp_bench.harness):
        monkeypatch.setattr(module, "entry_points", _with_declared(module.entry_points))


def test_acp_train_then_method_sb3(
    declared: None,
    small_scenario: ScenarioConfig,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    scenario = tmp_path / "small.yaml"
    scenario.write_text(yaml.safe_dump(small_scenario.model_dump(mode="json")))  # inf as .inf
    config = tmp_path / "tiny.yaml"
    config.write_text(
        json.dumps(
            {
                "name": "tiny",
                "total_steps": 128,
                "env": {"scenario": str(scenario), "copies": 2},
                "policy": {
                    "channels": [2, 2],
                    "pool": [1, 2],
                    "features_dim": 4,
                    "state_features": 2,
                    "net_arch": [4],
                },
                "ppo": {"n_steps": 16, "batch_size": 32, "n_epochs": 1},
                "eval": {"at_end": False},
                "progress_bar": False,
            }
        )
    )
    out = tmp_path / "run"
    assert acp_env.cli.main(["train", str(config), "--out", str(out)]) == 0
    assert "acp train tiny: ppo" in capsys.readouterr().out

    assert "sb3" in acp_env.policies.available_policies()
    env = acp_env.ACPParallelEnv(small_scenario)
    policy = acp_env.policies.make_policy("sb3", env, model=str(out / "model.zip"))
    assert isinstance(policy, SB3Policy)
    assert run_episode(env, policy, seed=7).metrics["steps"] > 0


def test_acp_train_bad_input_is_one_line_exit_2(
    declared: None, capsys: pytest.CaptureFixture[str]
) -> None:
    assert acp_env.cli.main(["train", "smoke", "--set", "total_steps=0"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("acp train: error: train config 'smoke' is invalid: total_steps")
    assert "\n" not in err


def test_bench_suite_is_discovered(declared: None) -> None:
    suites = acp_bench.harness.discover_suites()
    assert "train" in suites
    from train.bench import run

    assert suites["train"] is run
