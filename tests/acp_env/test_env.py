"""Tests of acp_env.env: spaces, observations, actions, termination per mode, infos, rewards."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import acp_env
from acp_env.env import PF_COLLAPSE, ACPParallelEnv

# The first two_rooms layout (40 x 8 m room centred on the origin, robots at x = -18): the
# positions, raster sizes and cells below are its; two_rooms itself is the authors' map since
# issue 10 (tests/acp_env/test_scenario_config.py checks its geometry).
SCENARIO = "two_rooms_end"
DT = 0.2  # [s], two_rooms_end's env step
# a reader that detects a tag within ~0.8 m with probability 1.0 (in float64) and never past 1.5 m
CERTAIN_SENSOR = {"sensor.r50": 1.0, "sensor.spread": 0.05, "sensor.max_range": 1.5}
INFO_KEYS = {
    "reading",
    "detected",
    "collisions_robot_robot",
    "collisions_robot_wall",
    "entropy",
    "accessible_mass",
    "pf_collapse",
}
METRIC_KEYS = {
    "completion_time_s",
    "first_detection_time_s",
    "collisions_robot_robot",
    "collisions_robot_wall",
    "steps",
    "final_entropy",
    "tracking_error_m",
}


def zeros(env: ACPParallelEnv) -> dict[str, np.ndarray]:
    return {a: np.zeros(2, dtype=np.float32) for a in env.agents}


def place_target_at_robot(env: ACPParallelEnv, robot: int = 0, offset: float = 0.2) -> None:
    """Move the (privileged) child next to a robot, in the large room."""
    env.target.position = env.robot_positions[robot] + np.array([offset, 0.0])
    env.target.room = env.floorplan.room_names.index("large")
    env.target.waypoints = []


def clear_the_accessible_region(env: ACPParallelEnv) -> None:
    """All belief mass in the far corner of the small room (robots cannot go there)."""
    env.belief.set_particles(np.tile([22.0, 0.8], (env.belief.n_particles, 1)))


# --------------------------------------------------------------------------- spaces, observations


def test_spaces_observations_and_state() -> None:
    env = acp_env.parallel_env(SCENARIO)
    assert env.metadata["name"] == "acp_search_v0"
    assert env.possible_agents == ["robot_0", "robot_1", "robot_2", "robot_3"]
    obs, infos = env.reset(seed=0)
    assert set(obs) == set(infos) == set(env.agents) == set(env.possible_agents)
    h, w = 18, 86  # bounds 8.6 m x 42.9 m at 0.5 m per cell: ceil(17.2), ceil(85.8)
    for a in env.agents:
        assert env.observation_space(a) is env.observation_space(a)
        assert env.action_space(a) is env.action_space(a)
        space = env.observation_space(a)
        assert space["belief"].shape == (4, h, w) and space["belief"].dtype == np.float32
        assert space["state"].shape == (8,) and space["state"].dtype == np.float32
        assert env.action_space(a).shape == (2,) and env.action_space(a).dtype == np.float32
        assert (env.action_space(a).low == -1).all() and (env.action_space(a).high == 1).all()
        assert obs[a]["belief"].shape == (4, h, w) and obs[a]["belief"].dtype == np.float32
        assert obs[a]["state"].shape == (8,) and obs[a]["state"].dtype == np.float32
        assert space.contains(obs[a])
    state = env.state()
    assert state.shape == env.state_space.shape == (3 * h * w + 5 * 4 + 1,)
    assert state.dtype == np.float32 and env.state_space.contains(state)
    for _ in range(5):
        obs, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})
        for a in env.agents:
            assert env.observation_space(a).contains(obs[a])
        assert env.state_space.contains(env.state())


def test_observation_channels_and_state_vector() -> None:
    env = acp_env.parallel_env(SCENARIO)
    obs, _ = env.reset(seed=0)
    starts = np.array([[-18.0, -3.0], [-18.0, -1.0], [-18.0, 1.0], [-18.0, 3.0]])
    np.testing.assert_array_equal(env.robot_positions, starts)

    def cell(x: float, y: float) -> tuple[int, int]:  # rows are y, columns x, from (-20.3, -4.3)
        return int((y + 4.3) / 0.5), int((x + 20.3) / 0.5)

    for i, a in enumerate(env.agents):
        raster = obs[a]["belief"]
        own = cell(*starts[i])
        assert raster[3].sum() == 1 and raster[3][own] == 1
        assert raster[2].sum() == 3 and raster[2][own] == 0
        for j, other in enumerate(starts):
            if j != i:
                assert raster[2][cell(*other)] == 1
        # state: x, y over the bounds (centre (1.15, 0), half extents (21.45, 4.3)), heading 0
        np.testing.assert_allclose(
            obs[a]["state"],
            [(starts[i, 0] - 1.15) / 21.45, starts[i, 1] / 4.3, 1, 0, 0, 0, 0, 0],
            rtol=1e-6,
            atol=1e-7,
        )
    raster = obs["robot_0"]["belief"]
    assert raster[1][cell(21.3, 0.0)] == 1.0  # the small room: robots cannot be there
    assert raster[1][cell(0.1, 0.1)] == 0.0  # the middle of the large room
    # the lower left cell: 0.5 x 0.5 m, of which 0.2 x 0.2 m is room
    assert raster[1][cell(-20.25, -4.25)] == pytest.approx(1 - 0.04 / 0.25)
    # the first column spans x -20.3..-19.8: 0.3 m of wall, 0.2 m of room
    assert raster[1][cell(-20.2, 0.0)] == pytest.approx(0.6)
    # belief: particle mass per cell over the largest cell mass
    density = np.zeros((18, 86))
    for (x, y), wgt in zip(env.belief.positions, env.belief.weights, strict=True):
        density[cell(x, y)] += wgt
    np.testing.assert_allclose(raster[0], density / density.max(), rtol=1e-5, atol=1e-6)
    assert raster[0].max() == 1.0


def test_state_vector_tracks_motion_reading_and_time() -> None:
    env = acp_env.parallel_env(SCENARIO, **{"episode.max_time": 10.0})
    env.reset(seed=0)
    for k in range(1, 6):
        obs, _, _, _, infos = env.step({a: np.array([0.5, 0.0]) for a in env.agents})
        for a in env.agents:
            s = obs[a]["state"]
            assert s[7] == pytest.approx(k * DT / 10.0)
            assert s[6] == float(infos[a]["reading"])
            assert s[4] == pytest.approx(0.5, abs=0.01) and s[5] == pytest.approx(0.0, abs=0.01)


# --------------------------------------------------------------------------- actions


def _bad(env: ACPParallelEnv, **changes: Any) -> dict[str, Any]:
    actions: dict[str, Any] = dict(zeros(env))
    for agent, action in changes.items():
        if action is None:
            del actions[agent]
        else:
            actions[agent] = action
    return actions


@pytest.mark.parametrize(
    ("changes", "pattern"),
    [
        ({"robot_1": np.array([np.nan, 0.0])}, r"action of robot_1 is not finite.*\[-1, 1\]"),
        ({"robot_2": [0.0, np.inf]}, r"action of robot_2 is not finite"),
        ({"robot_0": np.zeros(3)}, r"action of robot_0 must have shape \(2,\).*got shape \(3,\)"),
        ({"robot_0": 0.5}, r"action of robot_0 must have shape \(2,\)"),
        ({"robot_3": np.zeros((1, 2))}, r"robot_3 must have shape \(2,\)"),
        ({"robot_2": ["fast", "left"]}, r"action of robot_2 must be two numbers.*'fast'"),
        ({"robot_0": {"vx": 1.0}}, r"action of robot_0 must be two numbers"),
        ({"robot_9": np.zeros(2)}, r"unknown agent\(s\) \['robot_9'\]; agents are \['robot_0'"),
        ({"robot_1": None}, r"no action for live agent\(s\) \['robot_1'\]"),
    ],
)
def test_bad_actions_raise_a_value_error_naming_the_agent(
    changes: dict[str, Any], pattern: str
) -> None:
    env = acp_env.parallel_env(SCENARIO)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=pattern):
        env.step(_bad(env, **changes))
    assert env.steps == 0 and env.sim_time == 0.0  # nothing moved
    env.step(zeros(env))  # the env is still usable
    assert env.steps == 1


def test_actions_must_be_a_mapping() -> None:
    env = acp_env.parallel_env(SCENARIO)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="dict agent -> action"):
        env.step([np.zeros(2)] * 4)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("big", "unit"),
    [((5.0, 0.0), (1.0, 0.0)), ((-3.0, 7.0), (-1.0, 1.0)), ((2.0, 2.0), (1.0, 1.0))],
)
def test_out_of_range_actions_are_clipped(
    big: tuple[float, float], unit: tuple[float, float]
) -> None:
    envs = [acp_env.parallel_env(SCENARIO, **{"robots.starts.0": [0.0, 0.0]}) for _ in range(2)]
    for env in envs:
        env.reset(seed=3)
    for _ in range(5):
        a = envs[0].step({**zeros(envs[0]), "robot_0": np.array(big)})[0]
        b = envs[1].step({**zeros(envs[1]), "robot_0": np.array(unit)})[0]
        for agent in a:
            assert np.array_equal(a[agent]["belief"], b[agent]["belief"])
            assert np.array_equal(a[agent]["state"], b[agent]["state"])
    np.testing.assert_array_equal(envs[0].robot_positions, envs[1].robot_positions)
    # the commanded speed is at most max_speed (2 m/s), also along a diagonal
    assert np.linalg.norm(envs[0].world.velocities[0]) == pytest.approx(2.0, abs=0.03)


# --------------------------------------------------------------------------- episodes


def test_clear_mode_terminates_when_the_accessible_region_is_clear() -> None:
    env = acp_env.parallel_env(SCENARIO)
    env.reset(seed=0)
    _, _, terminations, truncations, infos = env.step(zeros(env))
    assert not any(terminations.values()) and env.last_episode_metrics is None
    clear_the_accessible_region(env)
    obs, rewards, terminations, truncations, infos = env.step(zeros(env))
    assert all(terminations.values()) and not any(truncations.values())
    assert set(obs) == set(rewards) == set(infos) == set(env.possible_agents)
    assert all(set(info) == INFO_KEYS for info in infos.values())
    metrics = env.episode_metrics()
    assert metrics["completion_time_s"] == pytest.approx(2 * DT)
    assert metrics["steps"] == 2
    assert metrics["first_detection_time_s"] is None
    assert env.last_episode_metrics == metrics
    assert env.agents == []
    with pytest.raises(RuntimeError, match=r"finished episode.*reset\(\)"):
        env.step({})
    env.reset(seed=1)
    assert env.agents == env.possible_agents and env.steps == 0 and env.sim_time == 0.0
    assert env.episode_metrics()["steps"] == 0
    assert env.last_episode_metrics == metrics  # kept through reset, for auto-resetting wrappers


def test_find_mode_terminates_at_the_first_true_detection() -> None:
    env = acp_env.parallel_env(SCENARIO, **{"episode.mode": "find", **CERTAIN_SENSOR})
    env.reset(seed=0)
    place_target_at_robot(env, 0)
    _, _, terminations, truncations, infos = env.step(zeros(env))
    assert all(terminations.values()) and not any(truncations.values())
    assert infos["robot_0"]["detected"] and infos["robot_0"]["reading"]
    assert not infos["robot_1"]["detected"]
    metrics = env.episode_metrics()
    assert metrics["first_detection_time_s"] == pytest.approx(DT)
    assert metrics["completion_time_s"] == pytest.approx(DT)
    assert env.agents == []


def test_track_mode_never_terminates_and_measures_tracking() -> None:
    env = acp_env.parallel_env(
        SCENARIO, **{"episode.mode": "track", "episode.max_time": 2.0, **CERTAIN_SENSOR}
    )
    env.reset(seed=0)
    place_target_at_robot(env, 0)
    for k in range(1, 11):
        _, _, terminations, truncations, _ = env.step(zeros(env))
        assert not any(terminations.values())
        assert all(truncations.values()) == (k == 10)
        assert not any(truncations.values()) or k == 10
    metrics = env.episode_metrics()
    assert metrics["first_detection_time_s"] == pytest.approx(DT)
    assert metrics["completion_time_s"] is None
    assert 0.0 <= metrics["tracking_error_m"] < 1.5  # the belief gathered around robot_0
    assert env.agents == []


def test_truncation_at_max_time_with_all_metrics() -> None:
    env = acp_env.parallel_env(SCENARIO, **{"episode.max_time": 1.0})
    env.reset(seed=0)
    for k in range(1, 6):
        _, rewards, terminations, truncations, infos = env.step(zeros(env))
        assert set(infos["robot_2"]) == INFO_KEYS
        assert not any(terminations.values())
        assert list(truncations.values()) == [k == 5] * 4
        assert set(rewards) == set(env.possible_agents)
    metrics = env.episode_metrics()
    assert set(metrics) >= METRIC_KEYS
    assert metrics["steps"] == 5
    assert metrics["sim_time_s"] == pytest.approx(1.0)
    assert metrics["completion_time_s"] is None
    assert metrics["final_entropy"] == infos["robot_0"]["entropy"]
    assert metrics["final_accessible_mass"] == infos["robot_0"]["accessible_mass"]
    assert metrics["collisions_robot_robot"] == metrics["collisions_robot_wall"] == 0
    assert env.agents == []


def test_infos_after_reset() -> None:
    env = acp_env.parallel_env(SCENARIO)
    _, infos = env.reset(seed=0)
    for info in infos.values():
        assert set(info) == INFO_KEYS
        assert info["reading"] is False and info["detected"] is False
        assert info["pf_collapse"] == PF_COLLAPSE[None] == 0
        assert info["accessible_mass"] == pytest.approx(env.belief.accessible_mass())


def test_infos_hold_numbers_with_the_same_keys_at_every_step() -> None:
    """What TorchRL, Tianshou and vector envs batch: no None, no dict, no string, no new key."""
    env = acp_env.parallel_env("two_rooms", **{"episode.max_time": 1.0})
    _, infos = env.reset(seed=0)
    seen = [infos]
    while env.agents:
        *_, infos = env.step({a: env.action_space(a).sample() for a in env.agents})
        seen.append(infos)
    assert len(seen) == 6
    for infos in seen:
        for info in infos.values():
            assert set(info) == INFO_KEYS
            assert {k: type(v) for k, v in info.items()} == {
                "reading": bool,
                "detected": bool,
                "collisions_robot_robot": int,
                "collisions_robot_wall": int,
                "entropy": float,
                "accessible_mass": float,
                "pf_collapse": int,
            }


def test_state_is_a_fresh_array() -> None:
    env = acp_env.parallel_env("two_rooms")
    env.reset(seed=0)
    state = env.state()
    state[:] = 0.5
    assert not np.array_equal(env.state(), state)
    assert env.state() is not env.state()
    np.testing.assert_array_equal(env.state(), env.state())


@pytest.mark.parametrize(
    ("max_cycles", "message"),
    [
        (0, "max_cycles must be a positive integer"),
        (2.5, "max_cycles must be a positive integer"),
        (True, "max_cycles must be a positive integer"),
        ("10", "max_cycles must be a positive integer"),
    ],
)
def test_bad_max_cycles(max_cycles: Any, message: str) -> None:
    with pytest.raises(acp_env.ScenarioError, match=message):
        acp_env.parallel_env("two_rooms", max_cycles=max_cycles)


def test_max_cycles_and_max_time_together_are_refused() -> None:
    with pytest.raises(acp_env.ScenarioError, match=r"max_cycles .* or episode\.max_time"):
        acp_env.parallel_env("two_rooms", max_cycles=5, **{"episode.max_time": 3.0})
    with pytest.raises(acp_env.ScenarioError, match="not both"):
        acp_env.parallel_env("two_rooms", max_cycles=5, episode__max_time=3.0)


def test_max_cycles_counts_steps_of_the_scenario_dt() -> None:
    env = acp_env.parallel_env("two_rooms", max_cycles=7, **{"episode.dt": 0.1})
    assert env.config.episode.max_time == pytest.approx(0.7) and env.max_steps == 7
    # a long episode: truncation counts steps, so summed dt's cannot drift past max_time
    long = acp_env.parallel_env("two_rooms", max_cycles=100_000)
    assert long.max_steps == 100_000


def test_belief_collapse_is_recovered_and_reported() -> None:
    env = acp_env.parallel_env(SCENARIO, **{"episode.mode": "track", **CERTAIN_SENSOR})
    env.reset(seed=0)
    clear_the_accessible_region(env)
    place_target_at_robot(env, 0)  # a positive reading (fp = 0) where no particle is
    _, _, terminations, _, infos = env.step(zeros(env))
    assert infos["robot_0"]["reading"] and not any(terminations.values())
    assert {infos[a]["pf_collapse"] for a in env.agents} == {PF_COLLAPSE["reinit"]} == {1}
    w = env.belief.weights
    assert np.isfinite(w).all() and w.sum() == pytest.approx(1.0)
    assert env.floorplan.is_valid(env.belief.positions).all()
    assert np.linalg.norm(env.belief.mean() - env.robot_positions[0]) < 1.5
    _, _, _, _, infos = env.step(zeros(env))
    assert infos["robot_0"]["pf_collapse"] == 0
    assert env.episode_metrics()["pf_collapses"] == 1


# --------------------------------------------------------------------------- rewards


def test_rewards_are_shared_and_the_time_term_is_time_times_dt() -> None:
    env = acp_env.parallel_env(
        SCENARIO,
        **{
            "reward.entropy": 0.0,
            "reward.accessible_mass": 0.0,
            "reward.detection": 0.0,
            "reward.collision": 0.0,
            "reward.time": 0.5,
        },
    )
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(20):
        _, rewards, *_ = env.step({a: rng.uniform(-1, 1, 2) for a in env.agents})
        assert set(rewards) == set(env.agents)
        assert all(r == -0.5 * DT for r in rewards.values())
        assert all(type(r) is float for r in rewards.values())


def test_reward_is_the_documented_sum_of_terms() -> None:
    """Hand-checked from the infos: entropy and mass decreases, detections, contacts, time."""
    weights = {
        "entropy": 1.5,
        "accessible_mass": 10.0,
        "detection": 3.0,
        "collision": 2.0,
        "time": 0.25,
    }
    env = acp_env.parallel_env(
        SCENARIO,
        **{
            "episode.mode": "track",
            **CERTAIN_SENSOR,
            **{f"reward.{k}": v for k, v in weights.items()},
            "robots.starts.1": [-17.0, -3.0],
        },
    )
    _, infos = env.reset(seed=0)
    place_target_at_robot(env, 0, offset=-0.5)
    rng = np.random.default_rng(1)
    seen = {"detection": 0, "collision": 0}
    for k in range(60):
        if k % 10 == 0:
            actions = {a: rng.uniform(-1, 1, 2) for a in env.agents}
        if k < 3:  # robot_0 and robot_1 drive into each other first
            actions = {
                **zeros(env),
                "robot_0": np.array([1.0, 0.0]),
                "robot_1": np.array([-1.0, 0.0]),
            }
        before = infos["robot_0"]
        _, rewards, _, _, infos = env.step(actions)
        now = infos["robot_0"]
        detections = sum(infos[a]["detected"] for a in env.agents)
        contacts = sum(infos[a]["collisions_robot_robot"] for a in env.agents) // 2 + sum(
            infos[a]["collisions_robot_wall"] for a in env.agents
        )
        expected = (
            weights["entropy"] * (before["entropy"] - now["entropy"])
            + weights["accessible_mass"] * (before["accessible_mass"] - now["accessible_mass"])
            + weights["detection"] * detections
            - weights["collision"] * contacts
            - weights["time"] * DT
        )
        assert len(set(rewards.values())) == 1
        assert rewards["robot_0"] == pytest.approx(expected, rel=1e-12, abs=1e-12)
        seen["detection"] += detections
        seen["collision"] += contacts
    assert seen["detection"] > 0 and seen["collision"] > 0  # every term was exercised


def test_bad_render_mode() -> None:
    with pytest.raises(ValueError, match="render_mode"):
        acp_env.parallel_env(SCENARIO, render_mode="video")


def test_unwrapped_and_public_attributes() -> None:
    env = acp_env.parallel_env(SCENARIO)
    aec = acp_env.env(SCENARIO)
    assert env.unwrapped is env
    assert isinstance(aec.unwrapped, ACPParallelEnv)
    env.reset(seed=0)
    assert env.robot_positions.shape == (4, 2)
    t = env.target_position
    t += 100.0  # a copy: the truth cannot be changed through it
    assert env.floorplan.is_valid(env.target_position[None]).all()
    assert env.sim_time == 0.0
    env.step(zeros(env))
    assert env.sim_time == pytest.approx(DT)
    assert env.wall_time_s > 0.0
