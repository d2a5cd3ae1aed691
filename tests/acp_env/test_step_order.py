"""The order inside ``step``: the belief summaries of a step are computed once, after the
filter ran, and the reward, the termination and the infos of that step all read those values.

Swapping the reward and termination computations, or reading last step's summaries, ends an
episode one step late or pays a reward for the wrong step; these tests fail if that happens.
"""

from __future__ import annotations

import numpy as np
import pytest

import acp_env

MASS_ONLY = {
    "reward.entropy": 0.0,
    "reward.accessible_mass": 1.0,
    "reward.detection": 0.0,
    "reward.collision": 0.0,
    "reward.time": 0.0,
}


def _closed_room_points(env: acp_env.ACPParallelEnv, n: int) -> np.ndarray:
    """``n`` valid points where robots cannot go (the closed room), from the initial belief."""
    fp = env.unwrapped.floorplan
    rng = np.random.default_rng(0)
    pts = np.empty((0, 2))
    while len(pts) < n:
        b = fp.bounds
        cand = rng.uniform((b.x0, b.y0), (b.x1, b.y1), size=(4096, 2))
        keep = fp.is_valid(cand) & ~fp.is_accessible(cand)
        pts = np.vstack([pts, cand[keep]])
    return pts[:n]


def test_reward_is_the_decrease_of_this_steps_mass() -> None:
    env = acp_env.parallel_env(
        "two_rooms", **{"robots.count": 2, "filter.n_particles": 300}, **MASS_ONLY
    )
    _, infos = env.reset(seed=3)
    previous = infos["robot_0"]["accessible_mass"]
    assert previous == pytest.approx(env.unwrapped.belief.accessible_mass())
    rng = np.random.default_rng(1)
    for _ in range(25):
        actions = {a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents}
        _, rewards, _, _, infos = env.step(actions)
        now = infos["robot_0"]["accessible_mass"]
        assert now == env.unwrapped.belief.accessible_mass()  # this step's, not last step's
        assert rewards["robot_0"] == pytest.approx(previous - now, abs=1e-12)
        previous = now


def test_clear_terminates_on_the_step_the_mass_drops() -> None:
    env = acp_env.parallel_env(
        "two_rooms", **{"robots.count": 2, "filter.n_particles": 300}, **MASS_ONLY
    )
    env.reset(seed=0)
    belief = env.unwrapped.belief
    start_mass = belief.accessible_mass()
    # every particle in the closed room: the first step's update finds no mass in reach
    belief.set_particles(_closed_room_points(env, len(belief.weights)))
    actions = {a: np.zeros(2, np.float32) for a in env.agents}
    _, rewards, terminations, truncations, _ = env.step(actions)
    assert all(terminations.values()) and not any(truncations.values())
    assert env.agents == []
    metrics = env.unwrapped.episode_metrics()
    assert metrics["completion_time_s"] == pytest.approx(env.unwrapped.dt)
    assert metrics["steps"] == 1
    # the reward of that step is the drop from the reset belief's mass to zero
    assert rewards["robot_0"] == pytest.approx(start_mass, abs=1e-12)
