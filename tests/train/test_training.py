"""``acp train`` end to end: determinism, smoke run → resume → load → an episode, mixed teams."""

from __future__ import annotations

import csv
import json
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
import yaml
from stable_baselines3.common.logger import configure

import acp_env
from acp_env.cli import main as acp_main
from acp_env.config import ScenarioConfig, config_dir
from acp_env.rollout import run_episode
from train.cli import main as train_main
from train.config import load_train_config
from train.policy import SB3Policy, load_model, make_sb3_policy
from train.trainer import latest_checkpoint, train

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")

TINY: dict[str, Any] = {  # a few seconds: 2 copies x 2 robots of the small map, tiny network
    "name": "tiny",
    "total_steps": 256,
    "seed": 5,
    "env": {"copies": 2, "teammates": "random"},
    "policy": {
        "channels": [2, 4],
        "pool": [2, 2],
        "features_dim": 8,
        "state_features": 4,
        "net_arch": [8],
    },
    "ppo": {"n_steps": 32, "batch_size": 64, "n_epochs": 2},
    "eval": {"at_end": False, "reference": None},
    "progress_bar": False,
}


def _tiny(small_scenario: ScenarioConfig, tmp_path: Path, **env: Any) -> dict[str, Any]:
    path = tmp_path / "small.yaml"
    path.write_text(yaml.safe_dump(small_scenario.model_dump(mode="json")))  # inf as .inf
    return {**TINY, "env": {**TINY["env"], "scenario": str(path), **env}}


def _weights(model_path: Path) -> dict[str, torch.Tensor]:
    return load_model(model_path, "ppo").policy.state_dict()  # type: ignore[no-any-return]


def _same(a: dict[str, torch.Tensor], b: dict[str, torch.Tensor]) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_same_seed_gives_bit_identical_weights(
    small_scenario: ScenarioConfig, tmp_path: Path
) -> None:
    raw = _tiny(small_scenario, tmp_path)
    a = train(load_train_config(raw), tmp_path / "a")
    b = train(load_train_config(raw), tmp_path / "b")
    c = train(load_train_config(raw, {"env.workers": 2}), tmp_path / "c")
    d = train(load_train_config(raw, {"seed": 6}), tmp_path / "d")
    assert a.num_timesteps == 256
    wa = _weights(a.model_path)
    assert _same(wa, _weights(b.model_path))
    assert _same(wa, _weights(c.model_path))  # worker processes change nothing
    assert not _same(wa, _weights(d.model_path))


def _best_step(out: Path, max_time: float = 20.0, threshold: float = 0.01) -> int:
    """The evaluation step of the mean-action team that clears best in eval.csv: the least mean
    time to clear, an uncleared episode counting max_time x (1 + mass left / threshold)."""
    costs: dict[int, list[float]] = {}
    with (out / "eval.csv").open() as f:
        for r in csv.DictReader(f):
            if r["method"] == "sb3":
                t = r["completion_time_s"]
                mass = float(r["final_accessible_mass"])
                cost = float(t) if t else max_time * (1 + mass / threshold)
                costs.setdefault(int(r["num_timesteps"]), []).append(cost)
    return min(costs, key=lambda k: (np.mean(costs[k]), k))  # the first of equal bests


def _assert_best_saved(out: Path) -> None:
    best = out / "best"
    assert {p.name for p in best.iterdir()} == {"model.zip", "vecnormalize.pkl", "policy.json"}
    info = json.loads((best / "policy.json").read_text())
    assert info["num_timesteps"] == _best_step(out)


def test_smoke_train_resume_load_episode(tmp_path: Path) -> None:
    out = tmp_path / "smoke"
    smoke = str(config_dir() / "train" / "smoke.yaml")
    assert train_main(["train", smoke, "--out", str(out)]) == 0
    assert (out / "model.zip").is_file() and (out / "config.yaml").is_file()
    assert list((out / "tb").glob("events.out.tfevents.*"))
    rows = (out / "eval.csv").read_text().splitlines()
    # two evaluations x 2 episodes x (mean action, sampled), the reference once
    assert rows[0].startswith("num_timesteps,method,seed") and len(rows) == 1 + 4 + 2 + 4
    methods = [r.split(",")[1] for r in rows[1:]]
    assert methods.count("sb3") == methods.count("sb3_sampled") == 4
    checkpoint = latest_checkpoint(out)
    assert checkpoint is not None and checkpoint.name == "step_000000004096"
    assert {p.name for p in checkpoint.iterdir()} == {
        "model.zip",
        "vecnormalize.pkl",
        "policy.json",
    }
    _assert_best_saved(out)

    assert (
        train_main(["train", smoke, "--out", str(out), "--resume", "--set", "total_steps=5120"])
        == 0
    )
    _assert_best_saved(out)  # the best of both sessions (eval.csv spans them)
    info = json.loads((out / "policy.json").read_text())
    assert info["num_timesteps"] == 5120 and info["algorithm"] == "ppo"
    assert latest_checkpoint(out).name == "step_000000005120"  # type: ignore[union-attr]
    assert len(list((out / "checkpoints").iterdir())) == 2  # keep: 2

    # the acp eval leg: one episode of method sb3 through the rollout loop
    env = acp_env.parallel_env("two_rooms", **{"episode.max_time": 20.0, "filter.n_particles": 300})
    policy = make_sb3_policy(env, model=out / "model.zip")
    result = run_episode(env, policy, seed=123)
    assert result.metrics["steps"] == 100 and result.metrics["mean_policy_ms"] > 0
    again = run_episode(env, make_sb3_policy(env, model=out), seed=123)
    assert again.metrics["team_return"] == result.metrics["team_return"]

    # and through `acp eval`: method sb3 beside a scripted one, on the same seed
    experiment = tmp_path / "learned.yaml"
    experiment.write_text(
        "scenarios: [{name: two_rooms, overrides: {filter.n_particles: 300}}]\n"
        f"methods: [{{name: sb3, model: '{out / 'model.zip'}'}}, {{name: random}}]\n"
        "seeds: [123]\n"
        "episode: {max_time: 20.0}\n"
    )
    runs = tmp_path / "eval"
    assert (
        acp_main(
            [
                "eval",
                str(experiment),
                "--out",
                str(runs),
                "--workers",
                "1",
                "--no-progress",
                "--no-plots",
            ]
        )
        == 0
    )
    with (runs / "episodes.csv").open() as f:
        rows = {r["method"]: r for r in csv.DictReader(f)}
    assert set(rows) == {"sb3", "random"} and all(r["status"] == "ok" for r in rows.values())
    assert rows["sb3"]["steps"] == "100"


def test_resume_refuses_a_different_config(small_scenario: ScenarioConfig, tmp_path: Path) -> None:
    raw = _tiny(small_scenario, tmp_path)
    raw["checkpoint"] = {"every": 128}
    train(load_train_config(raw), tmp_path / "run")
    with pytest.raises(ValueError, match="already holds a run"):
        train(load_train_config(raw), tmp_path / "run")
    with pytest.raises(ValueError, match=r"differs .* in \['ppo'\]"):
        train(load_train_config(raw, {"ppo.n_epochs": 3}), tmp_path / "run", resume=True)
    done = train(load_train_config(raw), tmp_path / "run", resume=True)  # nothing left to do
    assert done.num_timesteps == 256


def test_mixed_team_with_allocation_channel(small_scenario: ScenarioConfig, tmp_path: Path) -> None:
    raw = _tiny(small_scenario, tmp_path, controlled=["robot_1"], allocation_channel=True)
    raw["eval"] = {"at_end": True, "episodes": 1, "reference": "random"}
    raw["normalize"] = {"obs": True}
    result = train(load_train_config(raw), tmp_path / "mixed")
    assert set(result.evaluation) >= {"team_return", "completed_frac"}
    info = json.loads((tmp_path / "mixed" / "policy.json").read_text())
    assert info["controlled"] == ["robot_1"] and info["allocation_channel"] is True
    assert info["normalizer"] == "vecnormalize.pkl"

    env = acp_env.ACPParallelEnv(
        small_scenario.model_copy(
            update={"episode": small_scenario.episode.model_copy(update={"max_time": 2.0})}
        )
    )
    policy = make_sb3_policy(env, model=result.model_path)
    assert policy.controlled == ["robot_1"] and policy.teammate is not None
    assert policy.normalizer_file is not None and policy.raster is not None
    assert policy.normalizer is None  # a pickle: unpickled when an episode starts (README)
    obs, infos = env.reset(seed=0)
    policy.reset(seed=0)
    assert policy.normalizer is not None and not policy.normalizer.training
    actions = policy.act(obs, infos)
    assert set(actions) == {"robot_0", "robot_1"}
    assert all(a.shape == (2,) and a.dtype.name == "float32" for a in actions.values())
    # options override policy.json: the model drives both robots
    everyone = make_sb3_policy(env, model=result.model_path, controlled=None)
    assert everyone.controlled == ["robot_0", "robot_1"] and everyone.teammate is None
    assert run_episode(env, everyone, seed=1).metrics["steps"] == 10


def test_sb3_policy_checks_the_observation(small_scenario: ScenarioConfig, tmp_path: Path) -> None:
    result = train(load_train_config(_tiny(small_scenario, tmp_path)), tmp_path / "t")
    model = load_model(result.model_path, "ppo")
    other = acp_env.parallel_env("two_rooms")
    with pytest.raises(ValueError, match="belief rasters of shape"):
        SB3Policy(other, model)
    with pytest.raises(ValueError, match="unknown option"):
        make_sb3_policy(other, model=result.model_path, horizon=3)
    with pytest.raises(FileNotFoundError, match="no SB3 model"):
        make_sb3_policy(other, model=tmp_path / "nowhere")
    with pytest.raises(ValueError, match="needs model=PATH"):
        make_sb3_policy(other)


def _registered(group: str, name: str) -> bool:
    return any(ep.name == name for ep in entry_points(group=group))


@pytest.mark.skipif(
    not _registered("acp_env.policies", "sb3"), reason="the sb3 entry point is not installed yet"
)
def test_sb3_entry_point(small_scenario: ScenarioConfig, tmp_path: Path) -> None:
    from acp_env.policies import make_policy

    result = train(load_train_config(_tiny(small_scenario, tmp_path)), tmp_path / "t")
    env = acp_env.ACPParallelEnv(small_scenario)
    assert isinstance(make_policy("sb3", env, model=str(result.model_path)), SB3Policy)


@pytest.mark.skipif(
    not _registered("acp_env.commands", "train"),
    reason="the acp train entry point is not installed yet",
)
def test_acp_train_command(capsys: pytest.CaptureFixture[str]) -> None:
    from acp_env.cli import main as acp_main

    assert acp_main(["train", "smoke", "--set", "total_steps=0"]) == 2
    assert "total_steps: Input should be greater than or equal to 1" in capsys.readouterr().err


def test_sb3_combined_extractor(small_scenario: ScenarioConfig, tmp_path: Path) -> None:
    raw = _tiny(small_scenario, tmp_path)
    raw["policy"] = {"extractor": "combined", "net_arch": [8]}
    result = train(load_train_config(raw), tmp_path / "combined")
    model = load_model(result.model_path, "ppo")
    assert type(model.policy.features_extractor).__name__ == "CombinedExtractor"
    info = json.loads((tmp_path / "combined" / "policy.json").read_text())
    assert info["train_seed"] == 5 and "seed" not in info


def test_sac_trains_and_loads(small_scenario: ScenarioConfig, tmp_path: Path) -> None:
    raw = _tiny(small_scenario, tmp_path)
    del raw["ppo"]
    raw.update(
        algorithm="sac",
        total_steps=96,
        sac={"buffer_size": 200, "learning_starts": 32, "batch_size": 16},
    )
    result = train(load_train_config(raw), tmp_path / "sac")
    assert result.num_timesteps == 96
    env = acp_env.ACPParallelEnv(small_scenario)
    policy = make_sb3_policy(env, model=result.model_path)  # algorithm from policy.json
    assert type(policy.model).__name__ == "SAC"
    obs, infos = env.reset(seed=0)
    assert set(policy.act(obs, infos)) == set(env.agents)


@pytest.mark.parametrize("algorithm", ["ppo", "sac"])
def test_stochastic_actions_are_seeded_by_the_policy(
    small_scenario: ScenarioConfig, tmp_path: Path, algorithm: str
) -> None:
    """deterministic=False samples with the policy's own generator, not torch's global one."""
    raw = _tiny(small_scenario, tmp_path)
    if algorithm == "sac":
        del raw["ppo"]
        raw.update(algorithm="sac", total_steps=64, sac={"buffer_size": 100, "learning_starts": 32})
    result = train(load_train_config(raw), tmp_path / algorithm)
    env = acp_env.ACPParallelEnv(small_scenario)
    obs, infos = env.reset(seed=0)
    policy = make_sb3_policy(env, model=result.model_path, deterministic=False)

    def draws(seed: int, n: int) -> np.ndarray:
        policy.reset(seed=seed)
        return np.stack([np.stack(list(policy.act(obs, infos).values())) for _ in range(n)])

    first = draws(3, 5)
    torch.manual_seed(123)  # the global generator must not matter
    assert np.array_equal(draws(3, 5), first)
    assert not np.array_equal(draws(4, 5), first)
    many = draws(0, 1500)  # (n, robots, 2)
    assert many.dtype == np.float32 and np.all(np.abs(many) <= 1.0)
    mean_action = np.stack(
        list(make_sb3_policy(env, model=result.model_path).act(obs, infos).values())
    )
    # the median survives the clip (PPO) and the monotone tanh squash (SAC): it is the mean action
    np.testing.assert_allclose(np.median(many, axis=0), mean_action, atol=0.1)
    assert many.std(axis=0).min() > 0.05


def test_best_model_callback_follows_the_mean_return_across_sessions(
    small_scenario: ScenarioConfig, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import train.evaluation as evaluation

    cfg = load_train_config(
        _tiny(small_scenario, tmp_path), {"eval.best_metric": "team_return", "eval.modes": ["mean"]}
    )
    returns = iter([[1.0, 1.0], [4.0, 2.0], [2.0, 2.0], [5.0, 6.0], [5.0, 5.0], [9.0, 0.0]])

    def fake_evaluate(factory: Any, config: Any, method: str) -> list[dict[str, Any]]:
        row = {"seed": 0, "completion_time_s": None, "final_accessible_mass": 0.5}
        row |= {"collisions": 0, "steps": 1, "wall_time_s": 0.0}
        return [{**row, "method": method, "team_return": r} for r in next(returns)]

    monkeypatch.setattr(evaluation, "evaluate", fake_evaluate)
    model = load_model(train(cfg, tmp_path / "run").model_path, "ppo")
    model.set_logger(configure(None, [""]))
    saved: list[int] = []
    first = evaluation.Evaluator(cfg, model, tmp_path / "run", on_best=saved.append)
    for step in (100, 200, 300, 400):  # means 1, 3, 2, 5.5
        first(step)
    assert saved == [100, 200, 400]
    second = evaluation.Evaluator(cfg, model, tmp_path / "run", on_best=saved.append)
    assert second.best == 5.5  # read back from eval.csv, as on --resume
    second(500)  # 5.0: not better
    second(600)  # 4.5
    assert saved == [100, 200, 400]


def test_learning_rate_decays_linearly_over_the_run(
    small_scenario: ScenarioConfig, tmp_path: Path
) -> None:
    raw = _tiny(small_scenario, tmp_path)  # 256 agent-steps = 2 rollouts of 128
    raw["ppo"] = {**raw["ppo"], "learning_rate": 3e-4, "learning_rate_end": 1e-5}
    model = load_model(train(load_train_config(raw), tmp_path / "lr").model_path, "ppo")
    assert model.lr_schedule(1.0) == pytest.approx(3e-4)
    assert model.lr_schedule(0.0) == pytest.approx(1e-5)
    # SB3 advances the progress after each rollout: the last update ran at progress 0
    assert model.policy.optimizer.param_groups[0]["lr"] == pytest.approx(1e-5)
