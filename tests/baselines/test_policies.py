"""Tests of baselines.policies: the paper's planners and the classic baselines as team policies.

Every policy is driven through ``env.step`` (no teleporting). Episodes are short and use few
particles and small trees where the behaviour under test allows; seeds are fixed.
Maps: two_rooms (40 x 8 m, the axis p_ini -> p_end along x), corridor (2 x 20 m, the axis along y)
and hospital (90 x 20 m), so a swapped axis shows.
"""

from __future__ import annotations

import copy
import itertools
import math
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

import acp_env
import baselines
from acp_env.policies import Policy, available_policies
from acp_env.rollout import run_episode
from baselines.allocation import consistent_owners, fixed_area_bounds, fixed_area_owners
from baselines.policies import EntropyPlannerPolicy, LawnmowerPolicy
from baselines.rrt_star import plan
from baselines.strategies import FixedAreaAllocator

FloatArray = npt.NDArray[np.float64]

METHODS = ["fixed_area", "greedy", "lawnmower", "nopf_nodwaa", "pf_dwaa", "pf_nodwaa", "random"]
RRT_METHODS = ["fixed_area", "nopf_nodwaa", "pf_dwaa", "pf_nodwaa"]
SHORT = {"episode.max_time": 10.0, "filter.n_particles": 300}
SMALL_TREE = {"horizon": 5, "n_iterations": 40}


def _env(
    scenario: str = "two_rooms", render_mode: str | None = None, **overrides: Any
) -> acp_env.ACPParallelEnv:
    return acp_env.parallel_env(scenario, render_mode=render_mode, **{**SHORT, **overrides})


def _options(name: str, **kw: Any) -> dict[str, Any]:
    return {**(SMALL_TREE if name in RRT_METHODS else {}), **kw}


def _trajectory(
    env: Any, policy: Any, n_steps: int, env_seed: int, policy_seed: int | None = None
) -> tuple[list[FloatArray], list[dict]]:
    """Robot positions after each of ``n_steps`` steps, and the actions."""
    observations, infos = env.reset(seed=env_seed)
    policy.reset(seed=env_seed if policy_seed is None else policy_seed)
    positions, actions = [], []
    for _ in range(n_steps):
        act = policy.act(observations, infos)
        actions.append({a: v.copy() for a, v in act.items()})
        observations, _, _, _, infos = env.step(act)
        positions.append(env.unwrapped.robot_positions.copy())
    return positions, actions


def _spread(positions: FloatArray) -> float:
    """Mean pairwise distance [m] between the robots."""
    return float(np.mean([math.dist(p, q) for p, q in itertools.combinations(positions, 2)]))


# ---------------------------------------------------------------------------- the registry


def test_every_method_is_registered() -> None:
    assert set(METHODS) <= set(available_policies())
    assert baselines.available_policies() == available_policies()


@pytest.mark.parametrize("scenario", ["two_rooms", "corridor"])
@pytest.mark.parametrize("name", METHODS)
def test_every_method_acts_in_the_action_box(scenario: str, name: str) -> None:
    env = _env(scenario)
    policy = baselines.make_policy(name, env, seed=0, **_options(name))
    assert isinstance(policy, Policy)
    observations, infos = env.reset(seed=0)
    policy.reset(seed=0)
    start = env.unwrapped.robot_positions.copy()
    for _ in range(30):
        actions = policy.act(observations, infos)
        assert set(actions) == set(env.agents)
        for action in actions.values():
            assert isinstance(action, np.ndarray)
            assert action.shape == (2,) and action.dtype == np.float32
            assert np.all(np.isfinite(action)) and np.all(np.abs(action) <= 1.0)
        observations, _, _, _, infos = env.step(actions)
    moved = np.hypot(*(env.unwrapped.robot_positions - start).T)
    assert moved.max() > 0.5  # 6 s at 0.5-2 m/s: a policy that parks everyone fails


@pytest.mark.parametrize("scenario", ["two_rooms", "corridor"])
@pytest.mark.parametrize("name", [m for m in METHODS if m != "random"])
def test_run_episode_reports_planner_metrics(scenario: str, name: str) -> None:
    env = _env(scenario, **{"episode.max_time": 4.0})
    policy = baselines.make_policy(name, env, **_options(name))
    metrics = run_episode(env, policy, seed=1).metrics
    assert metrics["steps"] == 20
    assert metrics["n_plans"] >= env.unwrapped.n_robots  # at least the first round
    for key in ("mean_plan_ms", "p95_plan_ms"):
        assert math.isfinite(metrics[key]) and metrics[key] > 0
    for key in ("max_overlap_particles", "unassigned_particles"):
        if name in ("pf_dwaa", "fixed_area"):  # the methods that allocate particles
            assert isinstance(metrics[key], int) and metrics[key] >= 0
        elif name in RRT_METHODS:  # nothing allocated: no count, rather than a misleading 0
            assert metrics[key] is None


@pytest.mark.parametrize("name", ["pf_dwaa", "lawnmower", "greedy"])
def test_hospital_short_run(name: str) -> None:
    env = _env("hospital", **{"episode.max_time": 6.0})
    policy = baselines.make_policy(name, env, **_options(name))
    env.reset(seed=0)
    start = env.unwrapped.robot_positions.copy()
    metrics = run_episode(env, policy, seed=0).metrics
    assert metrics["steps"] == 30 and metrics["n_plans"] >= 3
    assert math.isfinite(metrics["mean_plan_ms"])
    assert np.hypot(*(env.unwrapped.robot_positions - start).T).max() > 1.0


# ---------------------------------------------------------------------------- determinism


@pytest.mark.parametrize(
    ("name", "kw"),
    [
        ("pf_dwaa", {"variant": "paper"}),
        ("pf_dwaa", {"variant": "consistent"}),
        ("pf_nodwaa", {}),
        ("nopf_nodwaa", {}),
        ("fixed_area", {}),
        ("lawnmower", {}),
        ("greedy", {}),
    ],
)
def test_same_seed_same_trajectory(name: str, kw: dict[str, Any]) -> None:
    runs = []
    for _ in range(2):
        env = _env()
        policy = baselines.make_policy(name, env, **_options(name, **kw))
        runs.append(_trajectory(env, policy, 40, env_seed=3))
    (pos_a, act_a), (pos_b, act_b) = runs
    for p, q in zip(pos_a, pos_b, strict=True):
        np.testing.assert_array_equal(p, q)
    for a, b in zip(act_a, act_b, strict=True):
        assert a.keys() == b.keys()
        for agent in a:
            np.testing.assert_array_equal(a[agent], b[agent])
    assert np.hypot(*(pos_a[-1] - pos_a[0]).T).max() > 1.0  # not trivially equal


@pytest.mark.parametrize("name", ["pf_dwaa", "nopf_nodwaa", "lawnmower"])
def test_reset_reuses_a_policy_exactly(name: str) -> None:
    """A policy reused for a second episode with the same seed repeats the first."""
    env = _env()
    policy = baselines.make_policy(name, env, **_options(name))
    first, _ = _trajectory(env, policy, 40, env_seed=5)
    second, _ = _trajectory(env, policy, 40, env_seed=5)
    np.testing.assert_array_equal(np.array(first), np.array(second))


def test_pf_dwaa_another_seed_another_trajectory() -> None:
    env = _env()
    policy = baselines.make_policy("pf_dwaa", env, **SMALL_TREE)
    base, _ = _trajectory(env, policy, 30, env_seed=0, policy_seed=0)
    other_policy_seed, _ = _trajectory(env, policy, 30, env_seed=0, policy_seed=1)
    other_episode, _ = _trajectory(env, policy, 30, env_seed=1, policy_seed=0)
    assert not np.array_equal(base[-1], other_policy_seed[-1])
    assert not np.array_equal(base[-1], other_episode[-1])


# ---------------------------------------------------------------------------- options


def test_options_reach_the_planner() -> None:
    env = _env()
    policy = baselines.make_policy(
        "pf_dwaa",
        env,
        horizon=5,
        variant="consistent",
        n_iterations=30,
        step=0.8,
        replan_period_s=1.5,
    )
    assert isinstance(policy, EntropyPlannerPolicy)
    assert policy.rrt.horizon == 5 and policy.rrt.n_iterations == 30 and policy.rrt.step == 0.8
    assert policy.variant == "consistent" and policy.replan_period_s == 1.5
    assert policy.allocation == "dwaa" and policy.belief_mode == "shared"
    run_episode(env, policy, seed=0)


@pytest.mark.parametrize("name", RRT_METHODS)
def test_the_planner_takes_sigma_from_the_filter_it_plans_on(
    name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Not from the scenario's ``filter.sigma``: here every filter's σ differs from it."""
    import baselines.policies as policies

    env = _env()
    policy = baselines.make_policy(name, env, **SMALL_TREE)
    assert isinstance(policy, EntropyPlannerPolicy)
    observations, infos = env.reset(seed=0)
    policy.reset(seed=0)
    filters = [*policy.own_beliefs, env.unwrapped.belief]
    for k, pf in enumerate(filters):
        pf.sigma = 0.2 + 0.01 * k
    used: list[float] = []

    def recording_plan(*args: Any, **kwargs: Any) -> Any:
        used.append(args[5])
        return plan(*args, **kwargs)

    monkeypatch.setattr(policies, "plan", recording_plan)
    policy.act(observations, infos)
    expected = [pf.sigma for pf in policy.own_beliefs] or [env.unwrapped.belief.sigma] * 4
    assert used == expected and env.unwrapped.config.filter.sigma not in used


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"horizon": 0}, "horizon"),
        ({"horizon": 2.5}, "horizon"),
        ({"variant": "x"}, "variant must be 'paper', 'consistent' or 'authors', got 'x'"),
        ({"n_iterations": 0}, "n_iterations"),
        ({"step": -1.0}, "step"),
        ({"replan_period_s": 0.0}, "replan_period_s"),
    ],
)
def test_bad_planner_options_raise(kw: dict[str, Any], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        baselines.make_policy("pf_dwaa", _env(), **kw)


def test_bad_allocation_and_belief_raise() -> None:
    env = _env()
    with pytest.raises(
        ValueError, match="allocation must be 'dwaa', 'none' or 'fixed_area', got 'dwa'"
    ):
        EntropyPlannerPolicy(env, allocation="dwa")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="belief must be 'shared' or 'own'"):
        EntropyPlannerPolicy(env, belief="private")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="lane_spacing"):
        baselines.make_policy("lawnmower", env, lane_spacing=0.0)


@pytest.mark.parametrize("name", ["pf_dwaa", "lawnmower", "greedy", "random"])
def test_unknown_keyword_names_the_policy(name: str) -> None:
    with pytest.raises(
        ValueError,
        match=rf"policy '{name}' does not accept options "
        r"\['horizn'\]",
    ):
        baselines.make_policy(name, _env(), horizn=5)


def test_unknown_policy_lists_the_registered_ones() -> None:
    with pytest.raises(ValueError, match=r"unknown policy 'pf_dwa'.*pf_dwaa"):
        baselines.make_policy("pf_dwa", _env())


# ---------------------------------------------------------------------------- horizon


@pytest.mark.parametrize("horizon", [2, 4])
def test_planned_paths_respect_the_horizon(horizon: int) -> None:
    """With the "acp" profile (K caps the depth) RRT* paths have at most K waypoints; only the
    documented reach fallback route is longer."""
    env = _env(**{"episode.max_time": 20.0})
    policy = baselines.make_policy("pf_dwaa", env, profile="acp", horizon=horizon, n_iterations=40)
    assert isinstance(policy, EntropyPlannerPolicy)
    used_fallback = []
    route_to_mass = policy._route_to_mass
    plan_path = policy._plan_path

    def recording_route(*args: Any) -> FloatArray:
        used_fallback.append(True)
        return route_to_mass(*args)

    def checked_plan(i: int, positions: FloatArray) -> FloatArray:
        used_fallback.clear()
        path = plan_path(i, positions)
        assert path.ndim == 2 and path.shape[1] == 2 and len(path) >= 1
        if not used_fallback:
            assert len(path) <= horizon
        checked.append(bool(used_fallback))
        return path

    checked: list[bool] = []
    policy._route_to_mass = recording_route  # type: ignore[method-assign]
    policy._plan_path = checked_plan  # type: ignore[method-assign]
    run_episode(env, policy, seed=2)
    assert checked.count(False) >= 8  # most plans come from the tree


def _far_cluster_env(**kw: Any) -> tuple[Any, EntropyPlannerPolicy]:
    """two_rooms_end (robots at the left end) with all particles in a 1 m disc at x = 10, far
    beyond a K = 3 tree's reach ("acp" profile: the depth cap and the reach fallback are its
    rules)."""
    env = _env("two_rooms_end")
    observations, infos = env.reset(seed=0)
    rng = np.random.default_rng(0)
    cluster = np.array([10.0, 0.0]) + rng.uniform(-0.5, 0.5, (300, 2))
    env.unwrapped.belief.set_particles(cluster)
    policy = baselines.make_policy(
        "pf_nodwaa", env, seed=0, profile="acp", horizon=3, n_iterations=60, **kw
    )
    assert isinstance(policy, EntropyPlannerPolicy)
    policy.reset(seed=0)
    policy.act(observations, infos)
    return env, policy


def test_reach_fallback_routes_towards_unreachable_particles() -> None:
    env, policy = _far_cluster_env()
    for i, agent in enumerate(policy.agents):
        path = policy.paths[agent]
        start = env.unwrapped.robot_positions[i]
        assert len(path) > 3  # a grid route, longer than K
        assert np.abs(path[-1] - [10.0, 0.0]).max() < 0.5 + policy.routes.cell
        steps = np.abs(np.diff(path, axis=0))
        assert np.all(np.isclose(steps, 0.0) | np.isclose(steps, policy.routes.cell))
        assert math.dist(path[0], start) < policy.routes.cell


def test_without_reach_fallback_the_path_stays_within_the_horizon() -> None:
    env, policy = _far_cluster_env(reach_fallback=False)
    for i, agent in enumerate(policy.agents):
        path = policy.paths[agent]
        assert 1 <= len(path) <= 3
        start = env.unwrapped.robot_positions[i]
        assert np.all(np.hypot(*(path - start).T) <= 3 * policy.rrt.radius_near + 1e-9)


# ---------------------------------------------------------------------------- DWAA


def _rounds(
    policy: EntropyPlannerPolicy, env: Any, seed: int, n_steps: int
) -> list[tuple[FloatArray, FloatArray, list[npt.NDArray[np.int64]]]]:
    """(particles, weights, subsets) right after every replanning round."""
    observations, infos = env.reset(seed=seed)
    policy.reset(seed=seed)
    out = []
    for _ in range(n_steps):
        n_rounds = len(policy.overlaps)
        actions = policy.act(observations, infos)
        if len(policy.overlaps) > n_rounds:
            pf = env.unwrapped.belief
            out.append(
                (pf.positions.copy(), pf.weights.copy(), [s.copy() for s in policy._subsets])
            )
        observations, _, _, _, infos = env.step(actions)
    return out


@pytest.mark.parametrize("resample", ["always", "ess"])
def test_consistent_dwaa_partitions_the_particles_at_every_round(resample: str) -> None:
    """With "ess" resampling the weights stay unequal, where the paper's variant overlaps."""
    env = _env(**{"filter.resample": resample, "episode.max_time": 20.0})
    policy = baselines.make_policy(
        "pf_dwaa", env, variant="consistent", replan_period_s=2.0, **SMALL_TREE
    )
    assert isinstance(policy, EntropyPlannerPolicy)
    rounds = _rounds(policy, env, seed=0, n_steps=100)
    assert len(rounds) == 10  # every 2 s of 20 s
    m = env.unwrapped.n_robots
    cfg = env.unwrapped.config.coordination
    for positions, weights, subsets in rounds:
        assert len(subsets) == m
        everything = np.sort(np.concatenate(subsets))
        np.testing.assert_array_equal(everything, np.arange(len(positions)))  # disjoint, cover
        owners = consistent_owners(positions, weights, m, cfg.p_ini, cfg.p_end)
        for i, subset in enumerate(subsets):
            np.testing.assert_array_equal(subset, np.flatnonzero(owners == i))
        # robot 0 towards p_ini (x = -25): the slabs are ordered along x
        means = [positions[s, 0].mean() for s in subsets if len(s)]
        assert means == sorted(means)
    metrics = policy.metrics()
    assert metrics["max_overlap_particles"] == 0 and metrics["unassigned_particles"] == 0
    assert policy.overlaps == [0] * len(rounds) and policy.unassigned == [0] * len(rounds)


@pytest.mark.parametrize("resample", ["always", "ess"])
def test_paper_dwaa_metrics_measure_the_subsets(resample: str) -> None:
    """The paper's variant is not a partition in general: the metrics are what they measure.

    Measured (two_rooms, 300 particles, rounds every 2 s for 20 s, seeds 0 / 1 / 2): with
    "always" resampling (equal weights at every round) 0 overlapping and 0 unassigned particles
    at every round (so too with the shipped defaults on two_rooms, hospital and corridor, 30 s);
    with "ess" (unequal weights) max_overlap_particles 46 / 16 / 19 and unassigned_particles
    2 / 1 / 6, growing as the weights spread.
    """
    env = _env(**{"filter.resample": resample, "episode.max_time": 20.0})
    policy = baselines.make_policy(
        "pf_dwaa", env, variant="paper", replan_period_s=2.0, **SMALL_TREE
    )
    assert isinstance(policy, EntropyPlannerPolicy)
    rounds = _rounds(policy, env, seed=0, n_steps=100)
    for (positions, _, subsets), overlap, unassigned in zip(
        rounds, policy.overlaps, policy.unassigned, strict=True
    ):
        claims = np.bincount(np.concatenate(subsets), minlength=len(positions))
        assert overlap == int((claims > 1).sum())
        assert unassigned == int((claims == 0).sum())
    metrics = policy.metrics()
    assert metrics["max_overlap_particles"] == max(policy.overlaps)
    assert metrics["unassigned_particles"] == max(policy.unassigned)
    if resample == "always":  # 300 equal weights, 4 robots: Algorithm 1 splits them exactly
        assert metrics["max_overlap_particles"] == 0 and metrics["unassigned_particles"] == 0


# ---------------------------------------------------------------------------- own beliefs


def test_nopf_nodwaa_robots_have_their_own_beliefs() -> None:
    env = _env()
    policy = baselines.make_policy("nopf_nodwaa", env, **SMALL_TREE)
    assert isinstance(policy, EntropyPlannerPolicy)
    _trajectory(env, policy, 20, env_seed=0)
    beliefs = policy.own_beliefs
    assert len(beliefs) == env.unwrapped.n_robots
    assert len({id(b) for b in beliefs} | {id(env.unwrapped.belief)}) == len(beliefs) + 1
    shared = env.unwrapped.belief
    for a, b in itertools.combinations([*beliefs, shared], 2):
        assert not np.array_equal(a.positions, b.positions)
    # every own belief has learnt where its robot has been: little mass left under it
    for i, pf in enumerate(beliefs):
        near = np.hypot(*(pf.positions - env.unwrapped.robot_positions[i]).T) < 0.3
        assert pf.weights[near].sum() < 0.01
    # the episode row says how sure the least and the most sure robot is (REPRODUCTION.md V-A)
    own_mass = [pf.accessible_mass() for pf in beliefs]
    metrics = policy.metrics()
    assert metrics["own_belief_accessible_mass_min"] == min(own_mass)
    assert metrics["own_belief_accessible_mass_max"] == max(own_mass)
    assert "own_belief_accessible_mass_min" not in baselines.make_policy("pf_dwaa", env).metrics()


def _after_step(reading_of_robot_1: bool, collapse: bool = False) -> list[tuple[FloatArray, ...]]:
    """nopf_nodwaa own beliefs after one step in which robot 1's reading is forced."""
    env = _env()
    policy = baselines.make_policy("nopf_nodwaa", env, seed=3, **SMALL_TREE)
    assert isinstance(policy, EntropyPlannerPolicy)
    observations, infos = env.reset(seed=3)
    policy.reset(seed=3)
    observations, _, _, _, infos = env.step(policy.act(observations, infos))
    infos = copy.deepcopy(infos)
    if collapse:  # robot 1's own belief has no particle within its reader's range
        pf = policy.own_beliefs[1]
        far = np.hypot(*(pf.positions - env.unwrapped.robot_positions[1]).T) > 2.0
        pf.set_particles(pf.positions[far])
    infos["robot_1"]["reading"] = reading_of_robot_1
    policy.act(observations, infos)
    return [(pf.positions.copy(), pf.weights.copy()) for pf in policy.own_beliefs]


def test_nopf_nodwaa_own_belief_ignores_the_other_robots_readings() -> None:
    negative, positive = _after_step(False), _after_step(True)
    for i in (0, 2, 3):
        np.testing.assert_array_equal(negative[i][0], positive[i][0])
        np.testing.assert_array_equal(negative[i][1], positive[i][1])
    assert not np.array_equal(negative[1][0], positive[1][0])


def test_nopf_nodwaa_own_belief_ignores_another_robots_collapse() -> None:
    negative, positive = _after_step(False, collapse=True), _after_step(True, collapse=True)
    for i in (0, 2, 3):
        np.testing.assert_array_equal(negative[i][0], positive[i][0])


# ---------------------------------------------------------------------------- fixed areas


@pytest.mark.parametrize("scenario", ["two_rooms", "corridor"])
def test_fixed_area_subsets_are_the_particles_in_each_region(scenario: str) -> None:
    env = _env(scenario)
    policy = baselines.make_policy("fixed_area", env, replan_period_s=2.0, **SMALL_TREE)
    assert isinstance(policy, EntropyPlannerPolicy)
    base = env.unwrapped
    coord = base.config.coordination
    cells = base.floorplan.cell_centers()[base.floorplan.accessible]
    bounds = fixed_area_bounds(cells, base.n_robots, coord.p_ini, coord.p_end)
    # equal areas: as many accessible raster cells in every region
    counts = np.bincount(fixed_area_owners(cells, bounds, coord.p_ini, coord.p_end))
    assert counts.max() - counts.min() <= 0.02 * counts.mean()
    observations, infos = env.reset(seed=0)
    policy.reset(seed=0)
    n_checked = 0
    for _ in range(40):
        n_rounds = len(policy.overlaps)
        actions = policy.act(observations, infos)
        if len(policy.overlaps) > n_rounds:
            owners = fixed_area_owners(base.belief.positions, bounds, coord.p_ini, coord.p_end)
            for i, subset in enumerate(policy._subsets):
                np.testing.assert_array_equal(subset, np.flatnonzero(owners == i))
            n_checked += 1
        observations, _, _, _, infos = env.step(actions)
    assert n_checked >= 2
    assert isinstance(policy.allocator, FixedAreaAllocator)
    np.testing.assert_array_equal(policy.allocator.bounds, bounds)  # fixed: never recut


# ---------------------------------------------------------------------------- rendering


@pytest.mark.parametrize("name", METHODS[:-1])
def test_render_annotations(name: str) -> None:
    env = _env(render_mode="rgb_array")
    policy = baselines.make_policy(name, env, seed=0, **_options(name))
    observations, infos = env.reset(seed=0)
    policy.reset(seed=0)
    for _ in range(3):
        observations, _, _, _, infos = env.step(policy.act(observations, infos))
    policy.act(observations, infos)
    ann = env.unwrapped.annotations
    m, n = env.unwrapped.n_robots, env.unwrapped.belief.n_particles
    assert set(ann["paths"]) == set(env.possible_agents)
    for path in ann["paths"].values():
        assert path.ndim == 2 and path.shape[1] == 2 and np.all(np.isfinite(path))
    if name in ("pf_dwaa", "pf_nodwaa", "fixed_area"):
        owners = ann["particle_owners"]
        assert owners.shape == (n,) and np.issubdtype(owners.dtype, np.integer)
        assert owners.min() >= -1 and owners.max() <= m - 1
        if name == "pf_nodwaa":
            assert np.all(owners == -1)
        else:
            assert owners.min() >= 0 and len(np.unique(owners)) == m
    else:
        assert "particle_owners" not in ann  # own beliefs or no allocation to show
    if name in RRT_METHODS:
        assert set(ann["trees"]) == set(env.possible_agents)
        for nodes, parents in ann["trees"].values():
            assert nodes.ndim == 2 and nodes.shape[1] == 2 and parents.shape == (len(nodes),)
            assert parents[0] == -1 and np.all((parents[1:] >= 0) & (parents[1:] < len(nodes)))
    else:
        assert ann["trees"] == {}
    frame = env.render()
    assert frame is not None and frame.dtype == np.uint8 and frame.ndim == 3
    assert frame.shape[2] == 3 and frame.shape[0] > 50 and frame.shape[1] > 50
    env.close()


@pytest.mark.parametrize("name", ["pf_dwaa", "lawnmower"])
def test_rendering_does_not_change_the_episode(name: str) -> None:
    runs = []
    for render_mode in (None, "rgb_array"):
        env = _env(render_mode=render_mode)
        policy = baselines.make_policy(name, env, **_options(name))
        runs.append(_trajectory(env, policy, 25, env_seed=4)[0])
        assert (env.unwrapped.annotations != {}) == (render_mode is not None)
    np.testing.assert_array_equal(np.array(runs[0]), np.array(runs[1]))


# ---------------------------------------------------------------------------- lawnmower


def test_lawnmower_sweeps_its_own_region() -> None:
    env = _env()
    policy = baselines.make_policy("lawnmower", env)
    assert isinstance(policy, LawnmowerPolicy)
    base = env.unwrapped
    coord = base.config.coordination
    free = policy.routes.centers[policy.routes.free]
    bounds = fixed_area_bounds(free, base.n_robots, coord.p_ini, coord.p_end)
    for i, sweep in enumerate(policy.sweeps):
        assert len(sweep) > 10
        np.testing.assert_array_equal(
            fixed_area_owners(sweep, bounds, coord.p_ini, coord.p_end), np.full(len(sweep), i)
        )
        # lanes across the axis (x), a lane spacing or so apart
        lanes = np.unique(sweep[:, 0])
        assert len(lanes) >= 5 and np.diff(lanes).max() <= 1.5 + 1e-9


def test_lawnmower_first_sweep_runs_forward_for_every_robot() -> None:
    env = _env()
    policy = baselines.make_policy("lawnmower", env, seed=0)
    assert isinstance(policy, LawnmowerPolicy)
    observations, infos = env.reset(seed=0)
    policy.reset(seed=0)
    policy.act(observations, infos)
    for i, agent in enumerate(policy.agents):
        np.testing.assert_array_equal(policy.paths[agent][-1], policy.sweeps[i][-1])
    assert policy._reverse == [False] * policy.n_robots


def test_lawnmower_lanes_reach_both_walls() -> None:
    env = _env()
    policy = baselines.make_policy("lawnmower", env)
    assert isinstance(policy, LawnmowerPolicy)
    free = policy.routes.centers[policy.routes.free]
    top, bottom = free[:, 1].max(), free[:, 1].min()  # y = 3.45 and -3.55 on two_rooms
    for sweep in policy.sweeps:
        for x in np.unique(sweep[:, 0]):
            lane = sweep[sweep[:, 0] == x, 1]
            assert lane.max() == top and lane.min() == bottom, (x, lane)


# ---------------------------------------------------------------------------- behaviour


def test_dwaa_spreads_the_team_more_than_no_allocation() -> None:
    """PF-DWAA keeps the robots apart (paper V-A); PF-noDWAA sends them after the same particles.

    two_rooms_end (the first layout), 4 robots, 1000 particles, the "acp" profile (K = 20, 100
    iterations, replanning every 5 s), 30 s. Measured (mean pairwise robot distance over the
    episode [m]; robot-robot collision events): seeds 0 / 1: DWAA 10.70 / 11.50 m, 2 / 7
    collisions; noDWAA 5.20 / 3.29 m, 16 / 37 collisions. Seeds 0-7: DWAA 9.4-11.5 m, 0-7
    collisions; noDWAA 3.3-5.2 m, 8-37 collisions.
    """
    spread: dict[str, list[float]] = {"pf_dwaa": [], "pf_nodwaa": []}
    collisions: dict[str, int] = {"pf_dwaa": 0, "pf_nodwaa": 0}
    for seed in (0, 1):
        for name, kw in (("pf_dwaa", {"variant": "consistent"}), ("pf_nodwaa", {})):
            env = acp_env.parallel_env("two_rooms_end", **{"episode.max_time": 30.0})
            policy = baselines.make_policy(name, env, profile="acp", **kw)
            trace: list[float] = []

            def record(e: Any, _: Any, trace: list[float] = trace) -> None:
                trace.append(_spread(e.robot_positions))

            metrics = run_episode(env, policy, seed=seed, on_step=record).metrics
            assert metrics["sim_time_s"] == pytest.approx(30.0)
            spread[name].append(float(np.mean(trace)))
            collisions[name] += metrics["collisions_robot_robot"]
    assert np.mean(spread["pf_dwaa"]) > 1.5 * np.mean(spread["pf_nodwaa"]), spread
    assert collisions["pf_dwaa"] < collisions["pf_nodwaa"], collisions


@pytest.mark.parametrize("variant", ["paper", "consistent"])
def test_reachable_only_allocates_the_particles_robots_can_reach(variant: str) -> None:
    env = _env("two_rooms_end")  # the small room at x = 20.3..22.3
    policy = baselines.make_policy(
        "pf_dwaa", env, seed=0, **_options("pf_dwaa", variant=variant, reachable_only=True)
    )
    observations, infos = env.reset(seed=0)
    policy.reset(seed=0)
    belief = env.unwrapped.belief
    # half of the belief in the small room the robots cannot enter
    inside = np.column_stack([np.linspace(20.5, 22.1, 200), np.zeros(200)])
    outside = np.column_stack([np.linspace(-19.0, 19.0, 200), np.zeros(200)])
    belief.set_particles(np.vstack([inside, outside]))
    policy.act(observations, infos)
    owned = np.concatenate(policy._subsets)
    assert len(owned) > 0 and np.all(owned >= 200)  # only the large room's particles
    if variant == "consistent":
        assert sorted(owned.tolist()) == list(range(200, 400))  # all of them, once each
        assert policy.metrics()["unassigned_particles"] == 0  # counted among reachable ones
    # the paper's allocation spends part of the team on the small room
    paper = baselines.make_policy("pf_dwaa", env, seed=0, **_options("pf_dwaa", variant=variant))
    paper.reset(seed=0)
    paper.act(observations, infos)
    assert np.any(np.concatenate(paper._subsets) < 200)


def test_reachable_only_falls_back_to_every_particle_when_none_is_reachable() -> None:
    env = _env("two_rooms_end")  # the small room at x = 20.3..22.3
    policy = baselines.make_policy("pf_nodwaa", env, seed=0, reachable_only=True)
    env.reset(seed=0)
    policy.reset(seed=0)
    belief = env.unwrapped.belief
    belief.set_particles(np.column_stack([np.linspace(20.5, 22.1, 50), np.zeros(50)]))
    _, positions, weights = policy._particles(0)
    assert len(positions) == 50 and weights.sum() == pytest.approx(1.0)


@pytest.mark.parametrize("threshold", [0.979, 0.995])
def test_nopf_nodwaa_reports_when_each_robot_itself_is_confident(threshold: float) -> None:
    """Paper V-A's completion for robots without a common belief: when the first and the last
    robot's own filter holds less than ``clear_threshold`` in reach, measured on the filters."""
    env = _env(
        **{"episode.mode": "track", "episode.max_time": 20.0},
        **{"episode.clear_threshold": threshold},
    )
    policy = baselines.make_policy("nopf_nodwaa", env, **SMALL_TREE)
    observations, infos = env.reset(seed=3)
    policy.reset(seed=3)
    expected: list[float | None] = [None] * env.unwrapped.n_robots
    while env.agents:
        actions = policy.act(observations, infos)  # the own filters take the last readings
        for i, pf in enumerate(policy.own_beliefs):  # checked after each reading, not at reset
            if expected[i] is None and env.unwrapped.steps and pf.accessible_mass() < threshold:
                expected[i] = env.unwrapped.sim_time
        observations, _, _, _, infos = env.step(actions)
    metrics = policy.metrics()
    cleared = [t for t in expected if t is not None]
    assert cleared, "the test needs at least one robot confident within the episode"
    assert metrics["own_belief_clear_time_s_first"] == min(cleared)
    if len(cleared) == len(expected):
        assert metrics["own_belief_clear_time_s_last"] == max(cleared)
    else:
        assert metrics["own_belief_clear_time_s_last"] is None
    assert "own_belief_clear_time_s_first" not in baselines.make_policy("pf_dwaa", env).metrics()
