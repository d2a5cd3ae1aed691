"""The paper's planners and classic baselines as scripted team policies.

Every policy drives all robots of one env through ``env.step`` with the same action space as a
learned agent (no teleporting) and obeys :class:`acp_env.policies.Policy`
(``reset(seed)``, ``act(observations, infos) -> actions``).

=============  ===========================================================================
name           what each robot does
=============  ===========================================================================
pf_dwaa        shared PF → DWAA allocation (its own particle subset) → entropy RRT* → follow
pf_nodwaa      shared PF, no allocation: entropy RRT* on the whole particle set
nopf_nodwaa    its own PF fed only by its own readings, no allocation, entropy RRT*
fixed_area     shared PF, the particles in its fixed region (equal-area cut), entropy RRT*
lawnmower      boustrophedon sweep of its fixed region, again and again
greedy         grid route to the densest nearby cluster of its (allocated) particles
random         (acp_env) a random velocity held for a second
=============  ===========================================================================

The four planner methods are one class, :class:`EntropyPlannerPolicy`, with two strategies
(:mod:`baselines.strategies`): an allocator (``dwaa``, ``fixed_area``, ``none``) and a belief
source (``shared``, ``own``; ``shared`` on a decentralised env is each robot's networked filter).
Every scripted policy shares :class:`ScriptedPolicy`'s set-up: the path followers, the grid
routes, the robot radius and the coordination axis ``p_ini → p_end``.

Replanning (paper III-C): every ``replan_period_s`` seconds for the whole team, and at once for
a robot whose path is done or that is stuck. Allocation happens only at replanning.

Planner profiles (``profile=``, :data:`PLANNER_PROFILES`): what the paper leaves open about the
tree planner and its replanning, as a frozen :class:`PlannerProfile`.

* ``"acp"`` — this project's planner: a fixed-depth tree (``horizon`` caps the depth), 100
  iterations of 1 m steps, half the samples near particles, the path to the deepest node of
  least accumulated entropy (growth minimises the information gained along the path), the whole
  team replanning every 5 s. When the tree cannot reach any of a robot's particles (the best path
  gains no information) the robot takes a grid route towards the nearest of them instead of
  wandering (``reach_fallback``).
* ``"authors"`` — the authors' code (``motion_planner_coop.py`` at commit 610bc33 of
  jmisrbackup/monarch_active_perception, with the parameters of ``simulation_coop_4.launch``): 500
  iterations of 0.5 m steps, every sample drawn among the robot's allocated particles, the node
  cost 10·H + 0.2·(distance to the nearest allocated particle) + 0.05·(path length)
  (:class:`~baselines.rrt_star.NodeCost`), the path to the least-cost node, ``horizon`` (their
  "max path size") a minimum length that stops growth early rather than a depth cap, and
  event-driven replanning only: when a robot's path is finished or it is stuck (their
  move_base goal succeeded or failed). No reach fallback: the distance term pulls the tree to the
  particles.

Any of ``step``, ``n_iterations``, ``particle_bias``, ``reach_fallback``, ``replan_period_s``
given explicitly replaces the profile's value.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from acp_env.belief import ParticleFilter
from acp_env.env import ACPParallelEnv
from baselines.allocation import allocate, fixed_area_bounds, fixed_area_owners
from baselines.decentralised import overlap_against_oracle
from baselines.navigation import GridRoutes, PathFollower, segment_clear
from baselines.rrt_star import NodeCost, RRTStarConfig, plan
from baselines.strategies import Allocator, BeliefSource, make_allocator, make_belief_source

__all__ = [
    "PLANNER_PROFILES",
    "EntropyPlannerPolicy",
    "GreedyPolicy",
    "LawnmowerPolicy",
    "PlannerProfile",
    "ScriptedPolicy",
    "make_fixed_area",
    "make_greedy",
    "make_lawnmower",
    "make_nopf_nodwaa",
    "make_pf_dwaa",
    "make_pf_nodwaa",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
Actions = dict[str, NDArray[np.float32]]


@dataclass(frozen=True)
class PlannerProfile:
    """The tree planner's parameters and rules and the replanning rule of one planner profile.

    ``tree``: the :class:`~baselines.rrt_star.RRTStarConfig` (its ``horizon`` is replaced by the
    policy's); ``replan_period_s`` [s]: the whole team replans this often (``math.inf``: only a
    robot whose path is done or that is stuck replans); ``reach_fallback``: a robot whose best
    path gains nothing takes a grid route to its particles.
    """

    name: str
    tree: RRTStarConfig
    replan_period_s: float
    reach_fallback: bool


PLANNER_PROFILES: dict[str, PlannerProfile] = {
    "acp": PlannerProfile(
        name="acp",
        tree=RRTStarConfig(step=1.0, n_iterations=100, particle_bias=0.5),
        replan_period_s=5.0,
        reach_fallback=True,
    ),
    "authors": PlannerProfile(
        name="authors",
        tree=RRTStarConfig(
            step=0.5,  # rrt_eta
            n_iterations=500,  # max_rrt_iterations
            near_radius=0.5,  # min(gamma_rrg·sqrt(log n / n), rrt_eta) <= rrt_eta
            particle_bias=1.0,  # sample_from_particles: every sample is an allocated particle
            particle_jitter=0.0,
            node_cost=NodeCost(entropy=10.0, particle_distance=0.2, path_length=0.05),
            path_rule="least_cost",  # get_best_path: argmin of the node costs
            horizon_rule="min_length",  # stop once informative and len(path) > max_path_size
        ),
        replan_period_s=math.inf,  # active_perception_task_node: a new goal when one ends
        reach_fallback=False,
    ),
}
"""The planner profiles by name (see the module docstring)."""

DEFAULT_PROFILE = "authors"


def _profile(name: str) -> PlannerProfile:
    if name not in PLANNER_PROFILES:
        raise ValueError(f"profile must be one of {sorted(PLANNER_PROFILES)}, got {name!r}")
    return PLANNER_PROFILES[name]


def _check_follower_options(replan_period_s: float, tolerance: float, stuck_time_s: float) -> None:
    """Numbers > 0; ``replan_period_s`` may be inf (replan only when a path ends)."""
    for name, value in (
        ("replan_period_s", replan_period_s),
        ("tolerance", tolerance),
        ("stuck_time_s", stuck_time_s),
    ):  # NaN fails every comparison, so a plain `< 0` would let it in
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError(f"{name} must be a number, got {value!r}")
        if name == "replan_period_s":  # inf: replan only when a path ends (event-driven)
            if not value > 0:
                raise ValueError(f"{name} must be a number > 0 (inf allowed), got {value}")
        elif not 0 < value < math.inf:
            raise ValueError(f"{name} must be a finite number > 0, got {value}")


class ScriptedPolicy:
    """Base of the scripted policies: one path follower per robot and the replanning clock.

    Holds what every scripted policy uses: the robot radius [m], grid routes around walls
    (:class:`~baselines.navigation.GridRoutes`) and the coordination axis ``p_ini → p_end``
    (2,) [m]. Subclasses set up in :meth:`_setup` (called once, before the first reset) and
    implement :meth:`_plan_robot` (and, if the periodic round differs, :meth:`_plan_team`).
    """

    def __init__(
        self,
        env: Any,
        seed: int | None = None,
        replan_period_s: float = 2.0,
        tolerance: float = 0.35,
        stuck_time_s: float = 2.0,
    ) -> None:
        _check_follower_options(replan_period_s, tolerance, stuck_time_s)
        self.env: ACPParallelEnv = env.unwrapped
        self.replan_period_s = replan_period_s  # [s]
        self.tolerance = tolerance  # [m]
        self.stuck_time_s = stuck_time_s  # [s]
        self.n_robots = self.env.n_robots
        self.agents = list(self.env.possible_agents)
        self._index = {agent: i for i, agent in enumerate(self.agents)}
        self.radius = self.env.config.robots.radius  # [m]
        self.routes = GridRoutes(self.env.floorplan, self.radius)
        coord = self.env.config.coordination
        self.p_ini, self.p_end = np.array(coord.p_ini), np.array(coord.p_end)  # (2,) [m]
        self._seed = seed
        self._setup()
        self.reset(seed)

    # ------------------------------------------------------------------ Policy protocol

    def reset(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(seed if seed is not None else self._seed)
        self.followers = [
            PathFollower(self.tolerance, self.stuck_time_s) for _ in range(self.n_robots)
        ]
        self._next_round = 0.0
        self._last_plan = [-math.inf] * self.n_robots
        self.plan_ms: list[float] = []
        self.paths: dict[str, FloatArray] = {}
        self.trees: dict[str, tuple[FloatArray, NDArray[np.int64]]] = {}

    def act(self, observations: dict[str, Any], infos: dict[str, dict[str, Any]]) -> Actions:
        env = self.env
        self._observe(infos)
        positions = env.robot_positions
        if env.sim_time >= self._next_round - 1e-9:
            self._plan_team(positions)
            self._next_round = env.sim_time + self.replan_period_s
        else:
            for i, follower in enumerate(self.followers):
                # a robot that finished its path (or is stuck) replans early, but not more than
                # once a second: a robot parked at its goal would otherwise replan every step
                gap = min(1.0, 0.5 * self.replan_period_s)
                early = env.sim_time - self._last_plan[i] >= gap - 1e-9
                if (follower.done or follower.stuck()) and early:
                    self._timed_plan(i, positions)
        if env.render_mode is not None:
            self._annotate()
        actions = {}
        for agent in observations:
            i = self._index[agent]
            actions[agent] = self.followers[i].command(positions[i], env.dt).astype(np.float32)
        return actions

    def metrics(self) -> dict[str, Any]:
        """Policy-side episode metrics (merged into the evaluation row)."""
        times = np.asarray(self.plan_ms)
        return {
            "mean_plan_ms": float(times.mean()) if len(times) else math.nan,
            "p95_plan_ms": float(np.percentile(times, 95)) if len(times) else math.nan,
            "n_plans": len(times),
        }

    # ------------------------------------------------------------------ hooks

    def _setup(self) -> None:
        """Once, after the shared set-up and before the first :meth:`reset`."""

    def _observe(self, infos: dict[str, dict[str, Any]]) -> None:
        """Called first in every act (after each env step); e.g. to update private beliefs."""

    def _plan_team(self, positions: FloatArray) -> None:
        for i in range(self.n_robots):
            self._timed_plan(i, positions)

    def _timed_plan(self, i: int, positions: FloatArray) -> None:
        if not self.env.alive[i]:
            return  # a failed robot plans nothing
        t0 = time.perf_counter()
        path = self._plan_robot(i, positions)
        self.plan_ms.append(1e3 * (time.perf_counter() - t0))
        self._set_path(i, path)

    def _set_path(self, i: int, path: FloatArray) -> None:
        self.followers[i].set_path(path)
        self.paths[self.agents[i]] = path
        self._last_plan[i] = self.env.sim_time

    def _plan_robot(self, i: int, positions: FloatArray) -> FloatArray:
        raise NotImplementedError

    def _owners(self) -> NDArray[np.int64] | None:
        """Robot index per particle of the shared belief for drawing, or None."""
        return None

    def _annotate(self) -> None:
        owners = self._owners()
        kw: dict[str, Any] = {"paths": dict(self.paths), "trees": dict(self.trees)}
        if owners is not None:
            kw["particle_owners"] = owners
        self.env.annotate(**kw)


def _partition(
    pf: ParticleFilter, pool: NDArray[np.intp], mine: IntArray
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """A division as the decentralised overlap compares it: the pool's positions (k, 2) [m]
    and which of them the robot kept (k,) bool."""
    kept = np.zeros(len(pool), dtype=bool)
    kept[mine] = True
    return pf.positions[pool], kept


class EntropyPlannerPolicy(ScriptedPolicy):
    """The paper's planners: (allocated) particles → entropy fixed-depth RRT* → follow.

    Two strategies (:mod:`baselines.strategies`) make the method: ``allocation``, the
    allocator — ``"dwaa"`` (paper III-C; ``variant`` ``"paper"``, ``"consistent"`` or
    ``"authors"``, :func:`baselines.allocation.allocate`),
    ``"fixed_area"`` or ``"none"``; and ``belief``, the belief source — ``"shared"`` (the env's
    filter: the paper's shared PF, or with the env's ``belief.mode: decentralised`` each robot's
    networked filter, allocating on it or on the agreed snapshot, ``allocate_on``) or ``"own"``
    (each robot its own PF fed only by its own readings). ``profile``: the planner profile
    (:data:`PLANNER_PROFILES`), which sets the tree's parameters and rules and the replanning;
    ``horizon`` is the paper's maximum path size K (a depth cap or, ``"authors"``, a minimum
    length); ``step`` [m] the tree's steering step; ``n_iterations`` the tree's sampling budget;
    ``particle_bias`` the share of tree samples drawn near the robot's particles; these three,
    ``reach_fallback`` and ``replan_period_s`` [s] default to the profile's values.
    ``reachable_only`` allocates and plans on the particles in the region robots can reach only:
    the paper allocates every particle, so once most of the belief sits in a room the robots
    cannot enter, the robots it goes to have nothing they can clear.

    Per round the policy records ``overlaps`` / ``unassigned`` (particles claimed twice / by
    nobody; on differing beliefs counted on the oracle's particles, with ``overlap_shares`` the
    share of the map claimed twice); :meth:`metrics` reports their maxima.
    """

    def __init__(
        self,
        env: Any,
        seed: int | None = None,
        *,
        allocation: Literal["dwaa", "none", "fixed_area"] = "dwaa",
        belief: Literal["shared", "own"] = "shared",
        variant: Literal["paper", "consistent", "authors"] = "paper",
        profile: str = DEFAULT_PROFILE,
        horizon: int = 20,
        step: float | None = None,
        n_iterations: int | None = None,
        particle_bias: float | None = None,
        reach_fallback: bool | None = None,
        reachable_only: bool = False,
        replan_period_s: float | None = None,
        allocate_on: Literal["own", "agreed"] = "own",
        **follower: Any,
    ) -> None:
        _check_planner_options(allocation, belief, variant, horizon, allocate_on)
        self.allocation = allocation
        self.belief_mode = belief
        self.allocate_on = allocate_on
        self.variant = variant
        self.profile = _profile(profile)
        self.rrt = _tree_config(self.profile.tree, horizon, step, n_iterations, particle_bias)
        self.reach_fallback = (
            self.profile.reach_fallback if reach_fallback is None else reach_fallback
        )
        self.reachable_only = reachable_only
        if replan_period_s is None:
            replan_period_s = self.profile.replan_period_s
        super().__init__(env, seed, replan_period_s=replan_period_s, **follower)

    def _setup(self) -> None:
        self.allocator: Allocator = make_allocator(
            self.allocation, self.env, self.variant, self.p_ini, self.p_end
        )
        self.belief_source: BeliefSource = make_belief_source(
            self.belief_mode, self.env, self.allocate_on
        )

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self._subsets: list[IntArray] = [np.zeros(0, np.int64)] * self.n_robots
        self._allocated_on: list[ParticleFilter] = [self.env.belief] * self.n_robots
        self.overlaps: list[int] = []
        self.unassigned: list[int] = []
        self.overlap_shares: list[float] = []  # differing beliefs: share of cells claimed twice
        # each robot's last division as (pool positions (k, 2) [m], kept (k,) bool), for the
        # overlap of beliefs that differ (its filter has moved on since; issue 15)
        self._partitions: dict[int, tuple[FloatArray, NDArray[np.bool_]]] = {}
        self.belief_source.reset(self.rng)

    @property
    def own_beliefs(self) -> list[ParticleFilter]:
        """The robots' private filters (``belief="own"``; empty otherwise)."""
        return self.belief_source.own_filters

    def _observe(self, infos: dict[str, dict[str, Any]]) -> None:
        self.belief_source.observe(infos)

    # ------------------------------------------------------------------ particles

    def _pool(self, pf: ParticleFilter) -> NDArray[np.intp]:
        """Indices of the particles planned and allocated on: all, or with ``reachable_only``
        those in the region robots can reach (all again when none is left there)."""
        if self.reachable_only:
            reachable = np.flatnonzero(self.env.floorplan.is_accessible(pf.positions))
            if len(reachable):
                return reachable
        return np.arange(pf.n_particles)

    def _particles(self, i: int) -> tuple[ParticleFilter, FloatArray, FloatArray]:
        """The filter robot i plans on and the positions and weights of its particles there."""
        if self.allocator.allocates:
            pf, idx = self._allocated_on[i], self._subsets[i]
        else:
            pf = self.belief_source.planning_filter(i)
            idx = self._pool(pf)
        return pf, pf.positions[idx], pf.weights[idx]

    def _allocate(self, robots: list[int]) -> None:
        """Each robot's subset of the belief it allocates on, dividing among the team it
        believes alive (shared belief, no failures: the paper's one division for all)."""
        for i in robots:
            pf, pool, mine = self._division(i)
            self._allocated_on[i] = pf
            self._subsets[i] = pool[mine]
            self._partitions[i] = _partition(pf, pool, mine)

    def _division(self, i: int) -> tuple[ParticleFilter, NDArray[np.intp], IntArray]:
        """Robot i's division now: the belief it allocates on, the pool it divides (indices
        of that belief) and the places in the pool of those it keeps (in the allocator's
        order: the planner draws among them)."""
        pf = self.belief_source.allocation_filter(i)
        pool = self._pool(pf)
        mine = self.allocator.subset(self.env, i, pf.positions[pool], pf.weights[pool])
        return pf, pool, mine

    def _count_overlap(
        self,
        robots: list[int],
        divisions: dict[int, tuple[FloatArray, NDArray[np.bool_]]] | None = None,
    ) -> None:
        """Particles claimed twice and left out at this round. On one common belief: by the
        allocator, over its pool. On beliefs that differ (decentralised): the oracle's particles
        in map cells claimed by two robots or by none, and the share of claimed cells claimed
        twice, from each robot's last division (or the given ``divisions``)."""
        if not robots:
            return
        if self.belief_source.common:
            pf = self.env.belief
            pool = self._pool(pf)
            twice, nobody = self.allocator.overlap(robots, pf.positions[pool], pf.weights[pool])
        else:
            divisions = self._partitions if divisions is None else divisions
            partitions = [divisions[i] for i in robots if i in divisions]
            oracle = self.env.belief
            twice, nobody, share = overlap_against_oracle(
                partitions, oracle.positions[self._pool(oracle)], self.env.floorplan
            )
            self.overlap_shares.append(share)
        self.overlaps.append(twice)
        self.unassigned.append(nobody)

    # ------------------------------------------------------------------ planning

    def _plan_team(self, positions: FloatArray) -> None:
        alloc_ms = 0.0  # [ms] per robot, counted into each robot's planning time
        if self.allocator.allocates:
            t0 = time.perf_counter()
            robots = [i for i in range(self.n_robots) if self.env.alive[i]]
            self._allocate(robots)
            alloc_ms = 1e3 * (time.perf_counter() - t0) / max(1, len(robots))
            self._count_overlap(robots)
        for i in range(self.n_robots):
            if not self.env.alive[i]:
                continue
            t0 = time.perf_counter()
            path = self._plan_path(i, positions)
            self.plan_ms.append(alloc_ms + 1e3 * (time.perf_counter() - t0))
            self._set_path(i, path)

    def _plan_robot(self, i: int, positions: FloatArray) -> FloatArray:
        if self.allocator.allocates:
            self._allocate([i])
            if not self.belief_source.common:
                # beliefs differ: compare the divisions every robot would make now (issue 15)
                alive = [k for k in range(self.n_robots) if self.env.alive[k]]
                now: dict[int, tuple[FloatArray, NDArray[np.bool_]]] = {}
                for k in alive:
                    pf, pool, mine = self._division(k)
                    now[k] = _partition(pf, pool, mine)
                self._count_overlap(alive, now)
        return self._plan_path(i, positions)

    def _plan_path(self, i: int, positions: FloatArray) -> FloatArray:
        pf, pts, w = self._particles(i)
        result = plan(
            positions[i],
            pts,
            w,
            self.env.floorplan,
            self.env.sensor,
            pf.sigma,  # the entropy of the filter planned on (paper eq. 2)
            self.radius,
            self.rrt,
            self.rng,
        )
        if self.env.render_mode is not None:
            self.trees[self.agents[i]] = (result.nodes, result.parents)
        path = result.path
        gain = result.costs[0] - result.costs[result.path_indices[-1]]  # entropy decrease [nats]
        if self.reach_fallback and len(pts) and not gain > 1e-9:
            path = self._route_to_mass(positions[i], pts, w)
        return path[1:] if len(path) > 1 else path

    def _route_to_mass(self, start: FloatArray, pts: FloatArray, w: FloatArray) -> FloatArray:
        """Grid route to the particle of the subset with the best weight-to-distance ratio."""
        dist = self.routes.route_lengths(start, pts)
        reachable = np.isfinite(dist) & (w > 0)
        if not reachable.any():  # e.g. all mass behind a barrier: get as close as possible
            goal = pts[int(np.argmax(w))]
        else:
            score = np.where(reachable, w / (1.0 + dist), -1.0)
            goal = pts[int(np.argmax(score))]
        return np.vstack([start, self.routes.route(start, goal)])

    # ------------------------------------------------------------------ output

    def _owners(self) -> NDArray[np.int64] | None:
        if not self.belief_source.common:
            return None  # owners are drawn on the shared belief only
        owners = np.full(self.env.belief.n_particles, -1, dtype=np.int64)
        if not self.allocator.allocates:
            return owners
        self._allocate(list(range(self.n_robots)))  # indices change at every resampling
        for i in reversed(range(self.n_robots)):
            owners[self._subsets[i]] = i
        return owners

    def metrics(self) -> dict[str, Any]:
        out = super().metrics()
        allocates = self.allocator.allocates
        # None where nothing is allocated (pf_nodwaa, nopf_nodwaa): "0 overlap" would mislead
        out["max_overlap_particles"] = max(self.overlaps, default=0) if allocates else None
        out["unassigned_particles"] = max(self.unassigned, default=0) if allocates else None
        if allocates and not self.belief_source.common:
            out["max_overlap_map_share"] = max(self.overlap_shares, default=0.0)
            out["mean_overlap_map_share"] = (
                float(np.mean(self.overlap_shares)) if self.overlap_shares else 0.0
            )
        if self.own_beliefs:  # noPF-noDWAA: how sure each robot itself is at the end
            own_mass = [pf.accessible_mass() for pf in self.own_beliefs]
            out["own_belief_accessible_mass_min"] = float(min(own_mass))
            out["own_belief_accessible_mass_max"] = float(max(own_mass))
            out.update(_own_clear_times(self.belief_source.clear_times))
        return out


def _own_clear_times(times: list[float | None]) -> dict[str, float | None]:
    """When the first and the last robot's own filter cleared (paper V-A's completion, "the
    team ... confident", for robots without a common belief); ``None``: not in this episode."""
    cleared = [t for t in times if t is not None]
    return {
        "own_belief_clear_time_s_first": min(cleared) if cleared else None,
        "own_belief_clear_time_s_last": max(cleared) if len(cleared) == len(times) else None,
    }


def _check_planner_options(
    allocation: str, belief: str, variant: str, horizon: int, allocate_on: str
) -> None:
    """Each option one of its values, before anything is built."""
    if allocation not in ("dwaa", "none", "fixed_area"):
        raise ValueError(f"allocation must be 'dwaa', 'none' or 'fixed_area', got {allocation!r}")
    if belief not in ("shared", "own"):
        raise ValueError(f"belief must be 'shared' or 'own', got {belief!r}")
    if variant not in ("paper", "consistent", "authors"):
        raise ValueError(f"variant must be 'paper', 'consistent' or 'authors', got {variant!r}")
    if not isinstance(horizon, int) or horizon < 1:
        raise ValueError(
            f"horizon (the maximum path size K) must be an integer >= 1, got {horizon!r}"
        )
    if allocate_on not in ("own", "agreed"):
        raise ValueError(f"allocate_on must be 'own' or 'agreed', got {allocate_on!r}")


def _tree_config(
    tree: RRTStarConfig,
    horizon: int,
    step: float | None,
    n_iterations: int | None,
    particle_bias: float | None,
) -> RRTStarConfig:
    """A profile's tree with the policy's horizon and any of its explicit options."""
    step = tree.step if step is None else step
    return dataclasses.replace(
        tree,
        horizon=horizon,
        step=step,
        # a profile's near radius is a multiple of its step: it scales with a step given
        near_radius=None if tree.near_radius is None else tree.near_radius * step / tree.step,
        n_iterations=tree.n_iterations if n_iterations is None else n_iterations,
        particle_bias=tree.particle_bias if particle_bias is None else particle_bias,
    )


class LawnmowerPolicy(ScriptedPolicy):
    """Boustrophedon sweep: each robot sweeps its fixed equal-area region lane by lane.

    Lanes run across the ``p_ini → p_end`` axis, ``lane_spacing`` [m] apart (default about the
    reader's 50 % detection diameter); waypoints lie on the robot grid and are joined by grid
    routes where a straight line would hit a wall. The sweep repeats, reversed, forever.
    """

    def __init__(
        self, env: Any, seed: int | None = None, lane_spacing: float = 1.2, **kw: Any
    ) -> None:
        if not lane_spacing > 0:
            raise ValueError(f"lane_spacing must be > 0 [m], got {lane_spacing}")
        self.lane_spacing = lane_spacing
        super().__init__(env, seed, replan_period_s=1e9, **kw)

    def _setup(self) -> None:
        axis = (self.p_end - self.p_ini) / np.linalg.norm(self.p_end - self.p_ini)
        free = self.routes.centers[self.routes.free]
        bounds = fixed_area_bounds(free, self.n_robots, self.p_ini, self.p_end)
        owners = fixed_area_owners(free, bounds, self.p_ini, self.p_end)
        self.sweeps = [
            self._sweep(free[owners == i], self.p_ini, axis) for i in range(self.n_robots)
        ]

    def _sweep(self, cells: FloatArray, origin: FloatArray, axis: FloatArray) -> FloatArray:
        if len(cells) == 0:
            return np.zeros((0, 2))
        along = (cells - origin) @ axis
        across = (cells - origin) @ np.array([-axis[1], axis[0]])
        lane = np.floor((along - along.min()) / self.lane_spacing).astype(int)
        centre = along.min() + (lane + 0.5) * self.lane_spacing
        keep = np.abs(along - centre) <= 0.5 * self.routes.cell + 1e-9
        lane, across, pts = lane[keep], across[keep], cells[keep]
        order = np.lexsort((np.where(lane % 2 == 0, across, -across), lane))
        pts, lane = pts[order], lane[order]
        # thin each lane's run to waypoints about a lane spacing apart, keeping both lane ends
        keep_idx: list[int] = []
        for k in range(len(pts)):
            first = k == 0 or lane[k] != lane[k - 1]
            last = k == len(pts) - 1 or lane[k] != lane[k + 1]
            far = bool(keep_idx) and math.dist(pts[k], pts[keep_idx[-1]]) >= self.lane_spacing
            if first or last or far:
                keep_idx.append(k)
        kept: FloatArray = pts[keep_idx]
        return kept

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self._legs = [0] * self.n_robots
        self._reverse = [False] * self.n_robots

    def _plan_robot(self, i: int, positions: FloatArray) -> FloatArray:
        if len(self.sweeps[i]) == 0:
            return positions[i : i + 1].copy()
        first = self._legs[i] == 0
        if not first and self.followers[i].done:  # sweep finished: sweep back the other way
            self._reverse[i] = not self._reverse[i]
        self._legs[i] += 1
        sweep = self.sweeps[i][::-1] if self._reverse[i] else self.sweeps[i]
        if not first and not self.followers[i].done:
            # stuck (e.g. behind a teammate): resume the sweep from its waypoint nearest the robot
            nearest = int(np.argmin(np.sum((sweep - positions[i]) ** 2, axis=1)))
            sweep = sweep[nearest:]
        # join the sweep from the robot, routing around walls where a straight leg is blocked
        points = [positions[i]]
        for p in sweep:
            if segment_clear(self.env.floorplan, points[-1], p, self.radius):
                points.append(p)
            else:
                points.extend(self.routes.route(points[-1], p)[1:])
                points.append(p)
        return np.asarray(points[1:])


class GreedyPolicy(ScriptedPolicy):
    """Go to the densest nearby cluster of one's particles, by grid route.

    Every replanning each robot bins its (consistently allocated) particles on a ``cluster`` m
    grid and heads for the cell maximising ``mass / (1 + route length / distance_scale)``.
    """

    def __init__(
        self,
        env: Any,
        seed: int | None = None,
        cluster: float = 2.0,
        distance_scale: float = 5.0,
        allocate_particles: bool = True,
        replan_period_s: float = 2.0,
        **kw: Any,
    ) -> None:
        self.cluster = cluster  # [m]
        self.distance_scale = distance_scale  # [m]
        self.allocate_particles = allocate_particles
        super().__init__(env, seed, replan_period_s=replan_period_s, **kw)

    def _plan_robot(self, i: int, positions: FloatArray) -> FloatArray:
        pf = self.env.belief
        if self.allocate_particles:
            idx = allocate(
                pf.positions, pf.weights, self.n_robots, i, self.p_ini, self.p_end, "consistent"
            )
            pts, w = pf.positions[idx], pf.weights[idx]
        else:
            pts, w = pf.positions, pf.weights
        if len(pts) == 0:
            return positions[i : i + 1].copy()
        keys = np.floor(pts / self.cluster).astype(np.int64)
        uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
        mass = np.bincount(inverse.ravel(), weights=w)
        centres = np.array([pts[inverse.ravel() == k].mean(axis=0) for k in range(len(uniq))])
        dist = self.routes.route_lengths(positions[i], centres)
        dist = np.where(np.isfinite(dist), dist, np.hypot(*(centres - positions[i]).T) * 10)
        best = centres[int(np.argmax(mass / (1.0 + dist / self.distance_scale)))]
        return np.vstack([self.routes.route(positions[i], best)[1:], best])


# ---------------------------------------------------------------------- entry points


def make_pf_dwaa(env: Any, **kw: Any) -> EntropyPlannerPolicy:
    """PF-DWAA (paper): shared PF, DWAA allocation, entropy fixed-depth RRT*."""
    return EntropyPlannerPolicy(env, allocation="dwaa", belief="shared", **kw)


def make_pf_nodwaa(env: Any, **kw: Any) -> EntropyPlannerPolicy:
    """PF-noDWAA (paper V-A): shared PF, no allocation."""
    return EntropyPlannerPolicy(env, allocation="none", belief="shared", **kw)


def make_nopf_nodwaa(env: Any, **kw: Any) -> EntropyPlannerPolicy:
    """noPF-noDWAA (paper V-A): each robot its own PF fed by its own readings only."""
    return EntropyPlannerPolicy(env, allocation="none", belief="own", **kw)


def make_fixed_area(env: Any, **kw: Any) -> EntropyPlannerPolicy:
    """Fixed-area allocation (paper V-B): each robot plans on the particles in its fixed region."""
    return EntropyPlannerPolicy(env, allocation="fixed_area", belief="shared", **kw)


def make_lawnmower(env: Any, **kw: Any) -> LawnmowerPolicy:
    return LawnmowerPolicy(env, **kw)


def make_greedy(env: Any, **kw: Any) -> GreedyPolicy:
    return GreedyPolicy(env, **kw)
