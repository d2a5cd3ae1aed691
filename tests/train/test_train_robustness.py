"""``acp train --resume`` and the ``sb3`` method under faults (issue 12): a kill between a
checkpoint and its evaluation, a kill while ``best/`` is replaced, damaged artefacts, bad
models, values that are not YAML, a worker that dies. Each ends in one clear message, and a
resume falls back to the older intact checkpoint."""

from __future__ import annotations

import csv
import json
import pickle
import zipfile
from pathlib import Path
from typing import Any

import pytest
from test_training import _tiny

from acp_env.cli import EXIT_BAD_INPUT, EXIT_ENVIRONMENT
from acp_env.cli import main as acp_main
from acp_env.config import ScenarioConfig
from train.cli import main as train_main
from train.config import load_train_config
from train.policy import make_sb3_policy
from train.trainer import BEST_DIR, ResumeError, checkpoints_newest_first, train

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")

SHIPPED = Path(__file__).resolve().parents[2] / "models" / "ppo_two_rooms"


def _fake_evaluate(factory: Any, config: Any, method: str) -> list[dict[str, Any]]:
    row = {"seed": 0, "completion_time_s": None, "final_accessible_mass": 0.5}
    return [{**row, "collisions": 0, "steps": 1, "wall_time_s": 0.0, "method": method,
             "team_return": 1.0}]  # fmt: skip


def _sb3_steps(out: Path) -> list[int]:
    with (out / "eval.csv").open() as f:
        return sorted(int(r["num_timesteps"]) for r in csv.DictReader(f) if r["method"] == "sb3")


def _raw(small_scenario: ScenarioConfig, tmp_path: Path, **top: Any) -> dict[str, Any]:
    raw = _tiny(small_scenario, tmp_path)
    raw["checkpoint"] = {"every": 128, "keep": 3}
    return {**raw, **top}


def test_resume_runs_the_evaluation_a_kill_lost_at_the_checkpoint_step(
    small_scenario: ScenarioConfig, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import train.evaluation as evaluation

    monkeypatch.setattr(evaluation, "evaluate", _fake_evaluate)
    raw = _raw(small_scenario, tmp_path, total_steps=384)
    raw["eval"] = {**raw["eval"], "every": 256}
    out = tmp_path / "run"
    real_call = evaluation.Evaluator.__call__

    def killed_at_256(self: Any, num_timesteps: int) -> None:
        if num_timesteps == 256:
            raise KeyboardInterrupt  # the checkpoint of step 256 is written, its eval is not
        real_call(self, num_timesteps)

    monkeypatch.setattr(evaluation.Evaluator, "__call__", killed_at_256)
    with pytest.raises(KeyboardInterrupt):
        train(load_train_config(raw), out)
    assert checkpoints_newest_first(out)[0].name == "step_000000000256"
    assert not (out / "eval.csv").exists()
    monkeypatch.setattr(evaluation.Evaluator, "__call__", real_call)
    done = train(load_train_config(raw), out, resume=True)
    assert done.num_timesteps == 384
    assert _sb3_steps(out) == [256]  # the lost one, once; none due at 384
    train(load_train_config(raw), out, resume=True)  # nothing to do: no second copy
    assert _sb3_steps(out) == [256]


def test_a_kill_while_best_is_replaced_leaves_a_complete_model(
    small_scenario: ScenarioConfig, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import train.evaluation as evaluation
    import train.trainer as trainer

    monkeypatch.setattr(evaluation, "evaluate", _fake_evaluate)
    raw = _raw(small_scenario, tmp_path)
    out = tmp_path / "run"
    model = trainer._fresh(load_train_config(raw), trainer.make_vec_env(load_train_config(raw)))
    cfg = load_train_config(raw)
    (out / BEST_DIR).mkdir(parents=True)
    trainer._save(model, cfg, out / BEST_DIR, True)
    before = (out / BEST_DIR / "model.zip").read_bytes()
    real_rename = Path.rename

    def killed(self: Path, target: Any) -> Any:
        if self.name == f"{BEST_DIR}.tmp":
            raise KeyboardInterrupt  # between moving the old best aside and renaming the new
        return real_rename(self, target)

    monkeypatch.setattr(Path, "rename", killed)
    with pytest.raises(KeyboardInterrupt):
        trainer._save(model, cfg, out / BEST_DIR, True)
    monkeypatch.setattr(Path, "rename", real_rename)
    assert not (out / BEST_DIR).exists()
    assert (out / f"{BEST_DIR}.old" / "model.zip").read_bytes() == before
    trainer._recover(out / BEST_DIR)
    assert (out / BEST_DIR / "model.zip").read_bytes() == before


@pytest.mark.parametrize("damage", ["truncated-pkl", "zip-without-data", "not-a-zip"])
def test_resume_falls_back_to_the_older_intact_checkpoint(
    small_scenario: ScenarioConfig,
    tmp_path: Path,
    capsys: pytest.CaptureFixture,
    damage: str,
) -> None:
    raw = _raw(small_scenario, tmp_path)  # 256 steps: checkpoints 128 and 256
    out = tmp_path / "run"
    train(load_train_config(raw), out)
    newest, older = checkpoints_newest_first(out)[:2]
    assert (newest.name, older.name) == ("step_000000000256", "step_000000000128")
    if damage == "truncated-pkl":
        pkl = newest / "vecnormalize.pkl"
        pkl.write_bytes(pkl.read_bytes()[:50])
    elif damage == "zip-without-data":
        with zipfile.ZipFile(newest / "model.zip", "w") as z:
            z.writestr("readme.txt", "no SB3 data here")
    else:
        (newest / "model.zip").write_bytes(b"garbage")
    capsys.readouterr()
    done = train(load_train_config({**raw, "total_steps": 384}), out, resume=True)
    err = capsys.readouterr().err
    assert f"checkpoint {newest} is damaged" in err and f"resuming from {older}" in err
    assert done.num_timesteps == 384  # from 128: 256 steps more
    assert "Traceback" not in err


def test_resume_with_no_intact_checkpoint_is_one_clear_error(
    small_scenario: ScenarioConfig, tmp_path: Path
) -> None:
    raw = _raw(small_scenario, tmp_path)
    out = tmp_path / "run"
    train(load_train_config(raw), out)
    for folder in checkpoints_newest_first(out):
        (folder / "model.zip").write_bytes(b"garbage")
    with pytest.raises(ResumeError, match=r"no checkpoint of .* loads: step_000000000256"):
        train(load_train_config(raw), out, resume=True)


def test_a_garbled_run_config_is_one_clear_error(
    small_scenario: ScenarioConfig, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    raw = _raw(small_scenario, tmp_path)
    out = tmp_path / "run"
    train(load_train_config(raw), out)
    (out / "config.yaml").write_text("name: [unclosed\n")
    path = tmp_path / "tiny.yaml"
    path.write_text(json.dumps(raw))
    assert train_main(["train", str(path), "--out", str(out), "--resume"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "config.yaml is damaged" in err and "Traceback" not in err


def test_train_set_values_that_are_not_yaml_are_bad_input(capsys: pytest.CaptureFixture) -> None:
    assert train_main(["train", "smoke", "--set", "total_steps=[unclosed"]) == EXIT_BAD_INPUT
    assert "the value is not valid YAML" in capsys.readouterr().err


def test_a_dead_env_worker_is_an_environment_failure(
    small_scenario: ScenarioConfig,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture,
) -> None:
    import train.trainer as trainer
    from train.vec_env import WorkerDied

    raw = _raw(small_scenario, tmp_path)
    raw["env"] = {**raw["env"], "workers": 1}
    venv = trainer.make_vec_env(load_train_config(raw))
    try:
        venv.reset()
        process = venv.venv._processes[0]  # type: ignore[attr-defined]
        process.kill()
        process.join()
        actions = venv.action_space.sample()[None].repeat(venv.num_envs, 0)
        with pytest.raises(WorkerDied, match=r"env worker process 0 exited \(exit code -9\)"):
            venv.step(actions)  # sending to the dead worker: a BrokenPipeError before
    finally:
        venv.close()

    def died(*args: object, **kwargs: object) -> None:
        raise WorkerDied("env worker process 0 exited (exit code -9) before replying")

    monkeypatch.setattr(trainer, "train", died)
    path = tmp_path / "tiny.yaml"
    path.write_text(json.dumps(raw))
    assert train_main(["train", str(path), "--out", str(tmp_path / "r")]) == EXIT_ENVIRONMENT
    err = capsys.readouterr().err
    assert "exited (exit code -9)" in err and "--resume" in err


# ---------------------------------------------------------------------- the sb3 method


def test_render_with_a_model_that_is_not_one_is_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    bad = tmp_path / "model.zip"
    bad.write_bytes(b"not a zip")
    argv = ["render", "two_rooms", "--method", "sb3", "--out", str(tmp_path / "e.gif")]
    assert acp_main([*argv, "--option", f"model={bad}"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert f"{bad} is not a zip file" in err and "Traceback" not in err
    assert acp_main(["demo", "--no-gif", "--method", "sb3", "--option", f"model={bad}"]) == 2


def test_the_wrong_algorithm_for_a_model_is_named(capsys: pytest.CaptureFixture) -> None:
    argv = ["demo", "--no-gif", "--method", "sb3", "--option", f"model={SHIPPED}"]
    assert acp_main([*argv, "--option", "algorithm=sac"]) == EXIT_BAD_INPUT
    assert "is a PPO model, not SAC" in capsys.readouterr().err


def test_a_damaged_policy_json_names_itself(tmp_path: Path) -> None:
    import acp_env

    folder = tmp_path / "m"
    folder.mkdir()
    (folder / "model.zip").write_bytes((SHIPPED / "model.zip").read_bytes())
    (folder / "policy.json").write_text("{not json")
    env = acp_env.parallel_env("two_rooms")
    with pytest.raises(ValueError, match=r"policy.json is not valid JSON"):
        make_sb3_policy(env, model=folder)


class _Marker:
    """Unpickling this touches a file: stands for any code a pickle may run."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __reduce__(self) -> tuple[Any, ...]:
        return (Path.touch, (self.path,))


def _folder_with_normalizer(tmp_path: Path, content: bytes) -> Path:
    folder = tmp_path / "model"
    folder.mkdir()
    (folder / "model.zip").write_bytes((SHIPPED / "model.zip").read_bytes())
    info = json.loads((SHIPPED / "policy.json").read_text())
    (folder / "policy.json").write_text(json.dumps({**info, "normalizer": "vecnormalize.pkl"}))
    (folder / "vecnormalize.pkl").write_bytes(content)
    return folder


def test_the_normaliser_is_unpickled_only_when_an_episode_runs(tmp_path: Path) -> None:
    import acp_env

    marker = tmp_path / "ran"
    folder = _folder_with_normalizer(tmp_path, pickle.dumps(_Marker(marker)))
    env = acp_env.parallel_env("two_rooms_end")
    policy = make_sb3_policy(env, model=folder)  # what validating an experiment does
    assert not marker.exists()
    with pytest.raises((ValueError, AttributeError)):
        policy.reset(seed=0)  # an episode starts: now the (trusted) file is loaded
    assert marker.exists()


def test_a_truncated_normaliser_is_found_without_unpickling(tmp_path: Path) -> None:
    import acp_env

    folder = _folder_with_normalizer(tmp_path, pickle.dumps(list(range(100)))[:40])
    with pytest.raises(ValueError, match=r"vecnormalize.pkl is not a complete pickle"):
        make_sb3_policy(acp_env.parallel_env("two_rooms"), model=folder)
