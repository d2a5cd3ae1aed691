"""The planner profiles of baselines.policies and the authors' rules of baselines.rrt_star.

Each rule of the ``"authors"`` profile (``motion_planner_coop.py`` of the authors' repository) on a
hand-made case: the node cost and its distance term, the path to the least-cost node, "max path
size" as a minimum length rather than a depth cap, the inherited weights of a node that reads
nothing, and event-driven replanning. The map is two_rooms (the authors' prueba.bmp: the small
room above the middle of the large room's top wall).
"""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

import acp_env
import baselines
from acp_env.maps import FloorPlan
from acp_env.rollout import run_episode
from acp_env.sensors import RFIDSensor
from baselines.entropy_tree import GainKeys, NodeCost, Tree
from baselines.policies import PLANNER_PROFILES, EntropyPlannerPolicy
from baselines.rrt_star import PlanResult, RRTStarConfig, least_cost_node, plan, predicted_entropy

FloatArray = npt.NDArray[np.float64]
RADIUS = 0.3  # [m]
SIGMA = 0.15  # [m]
AUTHORS = PLANNER_PROFILES["authors"].tree


@pytest.fixture(scope="module")
def floorplan() -> FloorPlan:
    return FloorPlan(acp_env.load_scenario("two_rooms").map)


@pytest.fixture(scope="module")
def sensor(floorplan: FloorPlan) -> RFIDSensor:
    return RFIDSensor(acp_env.load_scenario("two_rooms").sensor, floorplan)


def cluster(
    centre: tuple[float, float], n: int = 60, half: float = 0.6, seed: int = 0
) -> FloatArray:
    rng = np.random.default_rng(seed)
    return np.asarray(centre) + rng.uniform(-half, half, (n, 2))


def root_path(result: PlanResult, k: int) -> list[int]:
    path = [k]
    while result.parents[path[-1]] >= 0:
        path.append(int(result.parents[path[-1]]))
    return path[::-1]


def authors_plan(
    floorplan: FloorPlan,
    sensor: RFIDSensor,
    start: tuple[float, float],
    particles: FloatArray,
    seed: int = 0,
    **change: Any,
) -> PlanResult:
    config = dataclasses.replace(AUTHORS, **{"horizon": 4, "n_iterations": 300, **change})
    weights = np.full(len(particles), 1.0 / len(particles))
    return plan(
        np.asarray(start),
        particles,
        weights,
        floorplan,
        sensor,
        SIGMA,
        RADIUS,
        config,
        np.random.default_rng(seed),
    )


# ---------------------------------------------------------------------------- the node cost


def test_node_cost_of_a_hand_made_node() -> None:
    """C = 10·H + 0.2·d + 0.05·L: H = s − b = 2 nats, d = 1.5 m, L = 1 m + the 5 m edge."""
    tree = SimpleNamespace(nodes=np.array([[0.0, 0.0]]), length=np.array([1.0]))
    key = NodeCost().child_keys(
        tree,  # type: ignore[arg-type]
        np.array([0]),
        np.array([[3.0, 4.0]]),
        np.array([1.5]),
        np.array([2.5]),
        np.array([0.5]),
    )
    assert key == pytest.approx([10.0 * 2.0 + 0.2 * 1.5 + 0.05 * 6.0])


def test_node_cost_rejects_negative_or_non_finite_weights() -> None:
    with pytest.raises(ValueError, match=r"NodeCost.particle_distance must be a finite float >= 0"):
        NodeCost(particle_distance=-0.1)
    with pytest.raises(ValueError, match=r"NodeCost.entropy"):
        NodeCost(entropy=math.inf)
    with pytest.raises(ValueError, match="node_cost must be None or a NodeCost"):
        RRTStarConfig(node_cost=GainKeys())  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="path_rule must be 'deepest' or 'least_cost'"):
        RRTStarConfig(path_rule="cheapest")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="horizon_rule must be 'depth_cap' or 'min_length'"):
        RRTStarConfig(horizon_rule="cap")  # type: ignore[arg-type]


def test_every_key_is_the_node_cost_of_its_own_path(
    floorplan: FloorPlan, sensor: RFIDSensor
) -> None:
    """Recomputed from scratch per node: the entropy after negative readings along its root path
    (the dense reference, without the eq. 2 constant), its distance to the nearest particle and
    its path length, weighted 10 / 0.2 / 0.05."""
    particles = cluster((8.0, -1.0))
    result = authors_plan(floorplan, sensor, (5.0, -1.0), particles, horizon=30, n_iterations=150)
    weights = np.full(len(particles), 1.0 / len(particles))
    const = math.log(2.0 * math.pi * math.e * SIGMA**2)
    assert len(result.nodes) > 20
    for k in range(1, len(result.nodes)):
        path = root_path(result, k)
        entropy = predicted_entropy(result.nodes[path[1:]], particles, weights, sensor, SIGMA)
        pull = np.hypot(*(particles - result.nodes[k]).T).min()
        length = np.hypot(*np.diff(result.nodes[path], axis=0).T).sum()
        expected = 10.0 * (entropy - const) + 0.2 * pull + 0.05 * length
        assert result.keys[k] == pytest.approx(expected, rel=1e-9, abs=1e-9)
        assert result.costs[k] == pytest.approx(entropy, rel=1e-9, abs=1e-9)


def test_the_path_runs_to_the_least_cost_node(floorplan: FloorPlan, sensor: RFIDSensor) -> None:
    for seed in range(3):
        result = authors_plan(
            floorplan, sensor, (5.0, -1.0), cluster((8.0, -1.0)), seed=seed, horizon=30
        )
        leaf = int(result.path_indices[-1])
        assert leaf == 1 + int(np.argmin(result.keys[1:]))
        assert np.all(result.keys[leaf] <= result.keys[1:])
        assert result.path_indices.tolist() == root_path(result, leaf)


def test_least_cost_node_excludes_the_root_and_breaks_ties_low() -> None:
    assert least_cost_node(np.array([-5.0, 2.0, 1.0, 1.0])) == 2  # the root's -5 never wins
    assert least_cost_node(np.array([0.0])) == 0  # a lone root


def test_the_distance_term_pulls_an_uninformative_tree_to_the_particles(
    floorplan: FloorPlan, sensor: RFIDSensor
) -> None:
    """Particles in the small room, behind the wall (occlusion: no reading can gain anything):
    with the distance term the path ends at the wall under them; without it, at the cheapest
    (shortest) node next to the robot."""
    particles = cluster((-1.4, 4.3), half=0.5)
    start = (-1.4, -2.0)
    pulled = authors_plan(floorplan, sensor, start, particles, horizon=20, n_iterations=400)
    assert np.all(pulled.costs == pulled.costs[0])  # nothing was informative
    end = pulled.path[-1]
    assert end[1] > 2.0 and -2.5 < end[0] < -0.3  # at the top wall, under the small room
    free = authors_plan(
        floorplan,
        sensor,
        start,
        particles,
        horizon=20,
        n_iterations=400,
        node_cost=NodeCost(particle_distance=0.0),
    )
    assert len(free.path) == 2  # one edge: every other node only adds path length


# ---------------------------------------------------------------------------- horizon rules


def test_max_path_size_is_a_minimum_length_not_a_depth_cap(
    floorplan: FloorPlan, sensor: RFIDSensor
) -> None:
    """K = 2 with particles 3 m away: no reading gains anything before depth 4 (0.5 m steps,
    1.2 m range), so the minimum-length rule grows past K and stops early, once informative,
    with a path of at least K edges; the depth cap never goes past K."""
    particles = cluster((8.0, -1.0), half=0.3)
    for seed in range(3):
        result = authors_plan(floorplan, sensor, (5.0, -1.0), particles, seed=seed, horizon=2)
        assert len(result.nodes) < 301  # stopped before the budget
        assert len(result.path) - 1 >= 4 > 2
        assert result.costs[result.path_indices[-1]] < result.costs[0]  # informative
        capped = authors_plan(
            floorplan,
            sensor,
            (5.0, -1.0),
            particles,
            seed=seed,
            horizon=2,
            horizon_rule="depth_cap",
        )
        assert capped.depths.max() <= 2 and len(capped.nodes) == 301


def test_without_information_the_whole_budget_is_spent(
    floorplan: FloorPlan, sensor: RFIDSensor
) -> None:
    particles = cluster((-1.4, 4.3), half=0.5)  # behind the wall: never informative
    result = authors_plan(floorplan, sensor, (-1.4, -2.0), particles, horizon=2, n_iterations=150)
    assert result.depths.max() > 2
    assert np.all(result.costs == result.costs[0])


def test_a_node_reading_nothing_keeps_its_parents_weights(
    floorplan: FloorPlan, sensor: RFIDSensor
) -> None:
    """Nodes farther than the reader's range from every particle have exactly their parent's
    entropy (their weights are the parent's); the first node in range of some has less."""
    particles = cluster((9.0, -1.0), half=0.3)
    result = authors_plan(floorplan, sensor, (3.0, -1.0), particles, horizon=20)
    dist = np.hypot(*(result.nodes[:, None, :] - particles[None, :, :]).transpose(2, 0, 1)).min(
        axis=1
    )
    blind = [k for k in range(1, len(result.nodes)) if dist[k] >= sensor.max_range]
    assert len(blind) >= 5
    for k in blind:
        assert result.costs[k] == result.costs[result.parents[k]]
    first_seeing = [
        k
        for k in range(1, len(result.nodes))
        if dist[k] < sensor.max_range and dist[result.parents[k]] >= sensor.max_range
    ]
    assert first_seeing
    assert all(result.costs[k] < result.costs[result.parents[k]] for k in first_seeing)


def test_the_acp_rules_are_unchanged_by_the_key_rule(
    floorplan: FloorPlan, sensor: RFIDSensor
) -> None:
    """GainKeys: the keys are the growth costs, accumulated − depth·H_0 (the module's rule)."""
    particles = cluster((8.0, -1.0))
    weights = np.full(len(particles), 1.0 / len(particles))
    config = RRTStarConfig(horizon=6, n_iterations=120)
    result = plan(
        np.array([5.0, -1.0]),
        particles,
        weights,
        floorplan,
        sensor,
        SIGMA,
        RADIUS,
        config,
        np.random.default_rng(0),
    )
    assert np.allclose(result.keys, result.accumulated - result.depths * result.costs[0])
    assert result.depths.max() <= 6
    assert isinstance(Tree(2, np.zeros(2), 1.0, _empty_belief(sensor), 0.0).rule, GainKeys)


def _empty_belief(sensor: RFIDSensor) -> Any:
    from baselines.entropy_tree import Belief

    return Belief(np.zeros((0, 2)), np.zeros(0), sensor)


# ---------------------------------------------------------------------------- the policies


def _env(**overrides: Any) -> acp_env.ACPParallelEnv:
    return acp_env.parallel_env(
        "two_rooms", **{"episode.max_time": 20.0, "filter.n_particles": 300, **overrides}
    )


@pytest.mark.parametrize("name", ["pf_dwaa", "pf_nodwaa", "nopf_nodwaa", "fixed_area"])
def test_the_profile_sets_the_planner(name: str) -> None:
    policy = baselines.make_policy(name, _env(), profile="authors", horizon=7)
    assert isinstance(policy, EntropyPlannerPolicy)
    assert policy.rrt == dataclasses.replace(AUTHORS, horizon=7)
    assert policy.replan_period_s == math.inf and policy.reach_fallback is False
    acp = baselines.make_policy(name, _env(), profile="acp")
    assert isinstance(acp, EntropyPlannerPolicy)
    assert acp.rrt == RRTStarConfig(horizon=20, step=1.0, n_iterations=100, particle_bias=0.5)
    assert acp.replan_period_s == 5.0 and acp.reach_fallback is True


def test_explicit_options_replace_the_profiles_values() -> None:
    policy = baselines.make_policy(
        "pf_dwaa", _env(), profile="authors", step=1.0, n_iterations=50, replan_period_s=3.0
    )
    assert isinstance(policy, EntropyPlannerPolicy)
    assert policy.rrt.step == 1.0 and policy.rrt.radius_near == 1.0  # scaled with the step
    assert policy.rrt.n_iterations == 50 and policy.replan_period_s == 3.0
    assert policy.rrt.node_cost == NodeCost() and policy.rrt.horizon_rule == "min_length"


def test_an_unknown_profile_lists_the_profiles() -> None:
    with pytest.raises(
        ValueError, match=r"profile must be one of \['acp', 'authors'\], got 'paper'"
    ):
        baselines.make_policy("pf_dwaa", _env(), profile="paper")


def test_the_authors_profile_replans_on_events_only() -> None:
    """After the first round (t = 0) no team round; a robot replans only when its path is done
    or it is stuck (the authors' move_base goal succeeded or failed)."""
    env = _env(**{"episode.max_time": 30.0})
    policy = baselines.make_policy("pf_dwaa", env, profile="authors", n_iterations=100)
    assert isinstance(policy, EntropyPlannerPolicy)
    rounds: list[float] = []
    events: list[bool] = []
    team, single = policy._plan_team, policy._timed_plan

    def counted_team(positions: FloatArray) -> None:
        rounds.append(env.unwrapped.sim_time)
        team(positions)

    def checked_single(i: int, positions: FloatArray) -> None:
        events.append(policy.followers[i].done or policy.followers[i].stuck())
        single(i, positions)

    policy._plan_team = counted_team  # type: ignore[method-assign]
    policy._timed_plan = checked_single  # type: ignore[method-assign]
    run_episode(env, policy, seed=0)
    assert rounds == [0.0]
    assert len(events) >= 4 and all(events)
