"""Gymnasium: ``acp/SingleRobot-v0`` in ``SyncVectorEnv``/``AsyncVectorEnv`` and ``RecordVideo``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from integration_helpers import require

from acp_env.config import ScenarioConfig


def single_robot(small_scenario: ScenarioConfig, **kwargs: Any) -> gymnasium.Env:
    return gymnasium.make(
        "acp/SingleRobot-v0",
        scenario=small_scenario,
        teammates="random",
        overrides={"episode.max_time": 1.0},  # 5 steps
        **kwargs,
    )


def test_env_checker(small_scenario: ScenarioConfig) -> None:
    check_env(single_robot(small_scenario).unwrapped, skip_render_check=True)


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_vector_envs_autoreset_and_keep_the_final_info(
    small_scenario: ScenarioConfig, mode: str
) -> None:
    kwargs = {"scenario": small_scenario, "teammates": "random"}
    kwargs["overrides"] = {"episode.max_time": 1.0}
    envs = gymnasium.make_vec("acp/SingleRobot-v0", 2, vectorization_mode=mode, **kwargs)
    assert envs.metadata["autoreset_mode"] == gymnasium.vector.AutoresetMode.NEXT_STEP
    obs, infos = envs.reset(seed=[0, 1])
    assert obs["belief"].shape == (2, *envs.single_observation_space["belief"].shape)
    assert not np.array_equal(obs["belief"][0], obs["belief"][1])  # seeds 0 and 1
    assert infos["pf_collapse"].dtype.kind == "i" and infos["reading"].dtype == bool
    actions = np.zeros((2, 2), np.float32)
    for _ in range(5):
        obs, _, terminated, truncated, infos = envs.step(actions)
    assert truncated.all() and not terminated.any()
    # the final step's info keeps the episode's metrics (stacked key by key)
    assert infos["_episode_metrics"].all()
    assert infos["episode_metrics"]["steps"].tolist() == [5, 5]
    obs, _, terminated, truncated, _ = envs.step(actions)  # next-step autoreset
    assert not truncated.any() and obs["state"][:, 7].tolist() == [0.0, 0.0]
    envs.close()


def test_record_video(small_scenario: ScenarioConfig, tmp_path: Path) -> None:
    require("moviepy")
    env = gymnasium.wrappers.RecordVideo(
        single_robot(small_scenario, render_mode="rgb_array"),
        video_folder=str(tmp_path / "videos"),
        episode_trigger=lambda episode: True,
        disable_logger=True,
    )
    env.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        done = terminated or truncated
    env.close()
    (video,) = (tmp_path / "videos").glob("*.mp4")
    assert video.stat().st_size > 1000
