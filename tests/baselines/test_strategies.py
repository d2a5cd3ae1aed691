"""Tests of baselines.strategies: the allocators and belief sources of the planner policy."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import acp_env
from acp_env.rollout import run_episode
from baselines.policies import EntropyPlannerPolicy
from baselines.strategies import (
    DecentralisedBeliefSource,
    DWAAAllocator,
    FixedAreaAllocator,
    NoAllocator,
    OwnBeliefSource,
    SharedBeliefSource,
    make_allocator,
    make_belief_source,
)

SHORT = {"episode.max_time": 6.0, "filter.n_particles": 200}
SMALL_TREE = {"horizon": 4, "n_iterations": 30}


def _env(**overrides: Any) -> acp_env.ACPParallelEnv:
    env = acp_env.parallel_env("two_rooms", **{**SHORT, **overrides})
    env.reset(seed=0)
    return env


def _claims(subsets: list[np.ndarray], n: int) -> np.ndarray:
    return np.bincount(np.concatenate(subsets), minlength=n) if subsets else np.zeros(n, int)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**16),
    n_robots=st.integers(1, 4),
    variant=st.sampled_from(["paper", "consistent"]),
)
def test_dwaa_overlap_counts_the_subsets_the_robots_take(
    seed: int, n_robots: int, variant: str
) -> None:
    env = _env(**{"robots.count": n_robots})
    rng = np.random.default_rng(seed)
    positions = env.belief.positions
    weights = rng.random(len(positions)) ** 4  # unequal: the paper's variant may overlap
    allocator = make_allocator(
        "dwaa",
        env,
        variant,
        env.unwrapped.config.coordination.p_ini,
        env.unwrapped.config.coordination.p_end,
    )  # type: ignore[arg-type]
    assert isinstance(allocator, DWAAAllocator)
    robots = list(range(n_robots))
    subsets = [allocator.subset(env, i, positions, weights) for i in robots]
    claims = _claims(subsets, len(positions))
    expected = (int((claims > 1).sum()), int((claims == 0).sum()))
    assert allocator.overlap(robots, positions, weights) == expected
    if variant == "consistent":
        assert expected == (0, 0)


def test_a_failed_robots_fixed_area_is_nobodys() -> None:
    env = _env()
    coord = env.config.coordination
    allocator = make_allocator(
        "fixed_area", env, "paper", np.array(coord.p_ini), np.array(coord.p_end)
    )
    assert isinstance(allocator, FixedAreaAllocator)
    pf = env.belief
    subsets = [allocator.subset(env, i, pf.positions, pf.weights) for i in range(4)]
    assert allocator.overlap([0, 1, 2, 3], pf.positions, pf.weights) == (0, 0)
    assert _claims(subsets, pf.n_particles).tolist() == [1] * pf.n_particles
    assert allocator.overlap([0, 2, 3], pf.positions, pf.weights) == (0, len(subsets[1]))


def test_no_allocator_keeps_the_whole_pool_and_has_no_overlap() -> None:
    env = _env()
    allocator = make_allocator("none", env, "paper", np.zeros(2), np.ones(2))
    assert isinstance(allocator, NoAllocator) and not allocator.allocates
    assert allocator.subset(env, 0, env.belief.positions, env.belief.weights).tolist() == list(
        range(env.belief.n_particles)
    )
    with pytest.raises(ValueError, match="nothing is allocated"):
        allocator.overlap([0], env.belief.positions, env.belief.weights)


def test_bad_strategy_names_are_errors() -> None:
    env = _env()
    with pytest.raises(ValueError, match="allocation must be 'dwaa', 'none' or 'fixed_area'"):
        make_allocator("kmeans", env, "paper", np.zeros(2), np.ones(2))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="belief must be 'shared' or 'own'"):
        make_belief_source("oracle", env, "own")  # type: ignore[arg-type]


def test_the_shared_source_follows_the_envs_belief_mode() -> None:
    shared = make_belief_source("shared", _env(), "agreed")
    assert isinstance(shared, SharedBeliefSource) and shared.common
    assert shared.allocation_filter(2) is shared.env.belief is shared.planning_filter(1)
    env = _env(**{"belief.mode": "decentralised"})
    dec = make_belief_source("shared", env, "own")
    assert isinstance(dec, DecentralisedBeliefSource) and not dec.common
    assert [dec.planning_filter(i) for i in range(4)] == env.beliefs
    assert dec.allocation_filter(1) is env.beliefs[1]


def test_own_sources_filters_are_the_scenarios_with_one_stream_per_robot() -> None:
    env = _env()
    source = make_belief_source("own", env, "own")
    assert isinstance(source, OwnBeliefSource) and not source.common
    source.reset(np.random.default_rng(4))
    again = OwnBeliefSource(env)
    again.reset(np.random.default_rng(4))
    assert len(source.own_filters) == 4
    for a, b in zip(source.own_filters, again.own_filters, strict=True):
        assert a.n_particles == env.config.filter.n_particles and a.sigma == env.config.filter.sigma
        np.testing.assert_array_equal(a.positions, b.positions)  # the same seed, the same filters
    assert not np.array_equal(source.own_filters[0].positions, source.own_filters[1].positions)


def test_allocation_on_own_beliefs_divides_each_robots_filter() -> None:
    """The pair not registered as a method: DWAA on each robot's private filter, measured on
    the map against the shared (oracle) filter, as for decentralised beliefs."""
    env = acp_env.parallel_env("two_rooms", **SHORT)
    policy = EntropyPlannerPolicy(env, 0, allocation="dwaa", belief="own", **SMALL_TREE)
    run_episode(env, policy, seed=0)
    assert policy.overlaps and len(policy.overlap_shares) == len(policy.overlaps)
    assert all(a is b for a, b in zip(policy._allocated_on, policy.own_beliefs, strict=True))
    metrics = policy.metrics()
    assert metrics["max_overlap_particles"] == max(policy.overlaps)
    assert 0.0 <= metrics["max_overlap_map_share"] <= 1.0
