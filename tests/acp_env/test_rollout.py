"""Tests of acp_env.rollout.run_episode: the loop shared by the CLI and the evaluation runner."""

from __future__ import annotations

import io
import math
from typing import Any

import pytest

import acp_env
from acp_env.policies import RandomPolicy
from acp_env.rollout import StepProgress, run_episode


def short_env(**overrides: Any) -> acp_env.ACPParallelEnv:
    return acp_env.parallel_env(
        "two_rooms", **{"episode.max_time": 2.0, "filter.n_particles": 100, **overrides}
    )


def test_run_episode_returns_the_episode_metrics() -> None:
    env = short_env()
    seen: list[dict[str, Any]] = []
    result = run_episode(
        env, RandomPolicy(env), seed=4, on_step=lambda e, infos: seen.append(infos)
    )
    m = result.metrics
    assert {
        "completion_time_s",
        "first_detection_time_s",
        "collisions_robot_robot",
        "collisions_robot_wall",
        "steps",
        "final_entropy",
        "tracking_error_m",
        "wall_time_s",
        "team_return",
    } <= set(m)
    assert m["steps"] == 10 and m["sim_time_s"] == pytest.approx(2.0)
    assert m["wall_time_s"] > 0 and result.frames == []
    assert len(seen) == 11  # the reset and every step
    assert set(seen[-1]["robot_0"]) == set(seen[0]["robot_0"])  # the same keys at every step
    assert env.agents == []

    # the same loop by hand gives the same return and metrics
    obs, infos = env.reset(seed=4)
    policy = RandomPolicy(env)
    policy.reset(seed=4)
    total = 0.0
    while env.agents:
        obs, rewards, _, _, infos = env.step(policy.act(obs, infos))
        total += sum(rewards.values()) / len(rewards)
    assert result.rewards == m["team_return"] == pytest.approx(total, rel=1e-12)
    by_hand = env.last_episode_metrics
    assert by_hand is not None and by_hand == env.episode_metrics()
    for key, value in by_hand.items():
        assert repr(m[key]) == repr(value), key


def test_run_episode_is_reproducible() -> None:
    env = short_env()
    a = run_episode(env, RandomPolicy(env), seed=2).metrics
    b = run_episode(env, RandomPolicy(env), seed=2).metrics
    for m in (a, b):
        del m["wall_time_s"]
    assert repr(a) == repr(b)


def test_run_episode_stops_at_termination(small_scenario_data: dict[str, Any]) -> None:
    cfg = acp_env.load_scenario(
        small_scenario_data,
        overrides={
            "episode.mode": "find",
            "target.start_rooms": ["west", "east"],
            "sensor.r50": 20.0,
            "sensor.max_range": 50.0,
            "sensor.spread": 0.05,
        },
    )
    env = acp_env.ACPParallelEnv(cfg)
    m = run_episode(env, RandomPolicy(env), seed=0).metrics
    assert m["steps"] == 1  # the readers see the whole (10 m) map: found at once
    assert m["completion_time_s"] == pytest.approx(0.2) == m["first_detection_time_s"]
    assert m["tracking_error_m"] is not None and not math.isnan(m["tracking_error_m"])


def test_frames_need_rgb_array() -> None:
    env = short_env()
    with pytest.raises(ValueError, match="rgb_array"), pytest.warns(UserWarning, match="render"):
        run_episode(env, RandomPolicy(env), seed=0, frame_every=1)


class FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.mark.parametrize("stream_type", [io.StringIO, FakeTerminal])
def test_step_progress_reports_the_episode(stream_type: type[io.StringIO]) -> None:
    env = short_env()
    stream = stream_type()
    run_episode(env, RandomPolicy(env), seed=0, on_step=StepProgress(stream, interval_s=0.0))
    text = stream.getvalue()
    last = f"  step 10/10, 2.0 s simulated, accessible mass {env.belief.accessible_mass():.3f}"
    if stream_type is FakeTerminal:  # one line redrawn in place, ended at the episode's end
        assert text.count("\n") == 1 and text.endswith(last + "\n")
        assert text.startswith("\r  step 0/10, 0.0 s simulated")
        assert text.count("\r") == 11
    else:
        lines = text.splitlines()
        assert len(lines) == 11 and lines[0].startswith("  step 0/10,") and lines[-1] == last
    quiet = io.StringIO()
    run_episode(env, RandomPolicy(env), seed=0, on_step=StepProgress(quiet, interval_s=1e9))
    lines = quiet.getvalue().splitlines()  # the reset's line and the end's: nothing between
    assert len(lines) == 2 and lines[0].startswith("  step 0/10,") and lines[1] == last
