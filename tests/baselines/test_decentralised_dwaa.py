"""DWAA without a common belief: the believed team, map overlap, and the agreed-snapshot remedy."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import acp_env
from acp_env.maps import FloorPlan
from baselines.allocation import allocate
from baselines.decentralised import believed_team, claim_counts, overlap_against_oracle
from baselines.policies import EntropyPlannerPolicy

SMALL_TREE = {"horizon": 5, "n_iterations": 40, "replan_period_s": 2.0}
DEC = {"belief.mode": "decentralised", "filter.n_particles": 300}
P_INI, P_END = np.array([-25.0, 0.0]), np.array([25.0, 0.0])


def _two_rooms() -> FloorPlan:
    return acp_env.parallel_env("two_rooms").unwrapped.floorplan


FLOORPLAN = _two_rooms()


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(2, 5))
def test_one_belief_divided_by_everyone_claims_every_point_once(seed: int, m: int) -> None:
    rng = np.random.default_rng(seed)
    pts = FLOORPLAN.sample_free(200, rng)
    w = rng.random(200) + 0.01
    w /= w.sum()
    partitions = []
    for i in range(m):
        mine = np.zeros(200, dtype=bool)
        mine[allocate(pts, w, m, i, P_INI, P_END, "consistent")] = True
        partitions.append((pts, mine))
    counts = claim_counts(pts, partitions)
    np.testing.assert_array_equal(counts, 1)
    twice, nobody, share = overlap_against_oracle(partitions, pts, FLOORPLAN)
    assert (twice, nobody, share) == (0, 0, 0.0)


def test_two_different_beliefs_overlap_on_the_map() -> None:
    # robot 0 divided (-10, 0) | (10, 0) and kept the west one: it claims x < 0; robot 1
    # divided (-10, 0) | (0, 0) and kept the east one: it claims x > -5
    robot_0 = (np.array([[-10.0, 0.0], [10.0, 0.0]]), np.array([True, False]))
    robot_1 = (np.array([[-10.0, 0.0], [0.0, 0.0]]), np.array([False, True]))
    oracle = np.array([[-9.0, 0.0], [-2.0, 0.0], [9.0, 0.0]])
    assert claim_counts(oracle, [robot_0, robot_1]).tolist() == [1, 2, 1]
    twice, nobody, share = overlap_against_oracle([robot_0, robot_1], oracle, FLOORPLAN)
    assert twice == 1 and nobody == 0
    assert share == pytest.approx(5.0 / 40.0, abs=0.03)  # x in (-5, 0) of two_rooms' 40 m


def test_believed_team_drops_failed_teammates() -> None:
    env = acp_env.parallel_env("two_rooms", **{"robots.failures": [{"robot": 1, "at_s": 0.0}]})
    env.reset(seed=0)
    assert believed_team(env, 2) == (4, 2)
    env.step({a: np.zeros(2) for a in env.agents})
    assert believed_team(env, 0) == (3, 0) and believed_team(env, 2) == (3, 1)
    assert believed_team(env, 3) == (3, 2)


def _run(policy_kw: dict[str, Any], seconds: float = 12.0, **overrides: Any):
    env = acp_env.parallel_env("two_rooms", **{"episode.max_time": seconds, **overrides})
    policy = EntropyPlannerPolicy(env, 0, allocation="dwaa", **SMALL_TREE, **policy_kw)
    obs, infos = env.reset(seed=0)
    policy.reset(0)
    while env.agents:
        live = env.agents
        obs, _, _, _, infos = env.step(
            policy.act({a: obs[a] for a in live}, {a: infos[a] for a in live})
        )
    return env, policy


def test_perfect_network_allocates_like_the_shared_belief() -> None:
    _, shared = _run({}, **{"filter.n_particles": 300})
    _, dec = _run({}, **DEC)
    assert dec.metrics()["max_overlap_particles"] == 0
    assert dec.metrics()["max_overlap_map_share"] == 0.0
    assert "max_overlap_map_share" not in shared.metrics()


def test_the_agreed_snapshot_removes_the_overlap_of_late_readings() -> None:
    late = {**DEC, "comms.latency": 0.6}
    _, own = _run({"allocate_on": "own"}, **late)
    _, agreed = _run({"allocate_on": "agreed"}, **late)
    assert own.metrics()["max_overlap_particles"] > 0  # own filters differ by 3 steps of readings
    assert agreed.metrics()["max_overlap_particles"] == 0
    assert agreed.metrics()["max_overlap_map_share"] == 0.0


def test_event_driven_replanning_measures_the_overlap_at_every_division() -> None:
    """The authors' replanning (each robot when its path ends, no team round after the first):
    every division is compared with the teammates' last ones. Robots that hear nobody each
    believe themselves alone after the timeout and claim the whole map."""
    event = {**SMALL_TREE, "replan_period_s": float("inf")}
    env = acp_env.parallel_env(
        "two_rooms", **{**DEC, "comms.drop": 1.0, "comms.timeout": 1.0, "episode.max_time": 20.0}
    )
    policy = EntropyPlannerPolicy(env, 0, allocation="dwaa", **event)
    obs, infos = env.reset(seed=0)
    policy.reset(0)
    while env.agents:
        obs, _, _, _, infos = env.step(policy.act(obs, infos))
    assert len(policy.overlap_shares) > 1  # more than the first team round
    assert policy.overlap_shares[0] == 0.0  # the common prior, divided by all four
    assert policy.metrics()["max_overlap_map_share"] > 0.5


def test_dwaa_redivides_among_the_survivors() -> None:
    env, policy = _run(
        {"variant": "consistent"},
        seconds=6.0,
        **{"filter.n_particles": 300, "robots.failures": [{"robot": 2, "at_s": 1.0}]},
    )
    pool = np.arange(env.unwrapped.belief.n_particles)
    policy._allocate([0, 1, 3])
    claims = np.zeros(len(pool), dtype=np.int64)
    for i in (0, 1, 3):
        claims[policy._subsets[i]] += 1
    np.testing.assert_array_equal(claims, 1)  # three survivors cover the belief, disjoint


def test_bad_allocate_on_is_an_error() -> None:
    env = acp_env.parallel_env("two_rooms")
    with pytest.raises(ValueError, match="allocate_on must be 'own' or 'agreed'"):
        EntropyPlannerPolicy(env, 0, allocate_on="common")  # type: ignore[arg-type]


def test_run_episode_with_failures_and_decentralised_beliefs() -> None:
    from acp_env.rollout import run_episode

    env = acp_env.parallel_env(
        "two_rooms",
        **{
            **DEC,
            "episode.max_time": 6.0,
            "comms.drop": 0.3,
            "comms.timeout": 1.0,
            "robots.failures": [{"robot": 0, "at_s": 1.0}, {"robot": 3, "at_s": 2.0}],
        },
    )
    policy = EntropyPlannerPolicy(env, 0, allocation="dwaa", allocate_on="agreed", **SMALL_TREE)
    result = run_episode(env, policy, seed=1)
    assert result.metrics["robots_failed"] == 2
    assert result.metrics["steps"] == 30
    assert result.metrics["first_failure_s"] == pytest.approx(1.0)
