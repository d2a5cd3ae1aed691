"""Macro actions: a robot's action is a goal on a coarse grid, driven there by the grid router.

The base env learns 5 Hz velocity commands over 3,000-step episodes. Here a decision picks a
**goal cell** of a coarse grid over the robots' accessible region; the project's grid-route
follower (:class:`baselines.navigation.GridRoutes` + :class:`~baselines.navigation.PathFollower`)
drives the robot there for one **macro period** of ``period_s`` seconds (the robot waits at the
goal if it arrives early). Every robot decides at the same instants (every ``k = period_s / dt``
env steps), so a team step is one semi-MDP step of fixed length: ~30-300 decisions per episode
instead of 3,000, and no robot is ever half-way through a decision when the others choose.

=====================  ====================================================================
``MacroGrid``          the coarse goal cells of a floor plan and the particle mass in each
``MacroController``    goal features, candidate goals, routes and velocity commands: the logic
                       shared by the wrapper (training) and :class:`MacroPolicy` (evaluation)
``MacroActionEnv``     PettingZoo parallel wrapper: ``Discrete(K)`` goal actions, the goal
                       observation below, rewards summed over the macro period
``MacroPolicy``        an :class:`acp_env.policies.Policy` acting with a model trained on
                       :class:`MacroActionEnv` in the plain env, step for step as in training
``macro_greedy``       the evaluation method of the untrained rule "always the top-ranked
                       candidate" (:func:`make_macro_greedy`): what a learner starts to beat
=====================  ====================================================================

**Action** (per robot): ``Discrete(K)``, the index of one of the robot's K candidate goals.
With ``candidates=None`` the candidates are all G goal cells in a fixed order (row-major over
the coarse grid: a "go to cell k" action space); with ``candidates=K`` they are the K cells of
highest ``score = mass / (1 + route length / distance_scale)`` for this robot, best first (ties:
nearest first), where mass is the robot's DWAA share of the belief in the cell
(``allocation=True``: the partition of :func:`baselines.allocation.consistent_owners` of the
particles in the accessible region, the paper's III-C on the reachable particles) or all the
accessible belief in the cell.

**Observation** (per robot, at decision time): ``Dict(goals=Box(0, 1, (K, F)), state=Box(-1, 1,
(8,)))``; ``state`` is the env's own state vector and row j of ``goals`` describes candidate j
(F = :data:`N_FEATURES`)::

    0 accessible belief mass in the cell / the largest cell mass     (0 where none is left)
    1 the robot's allocated mass in the cell / its largest cell mass (= 0 when allocation off)
    2 route length from the robot / the grid's longest route                (clipped to 1)
    3 shortest route length from a teammate / the grid's longest route       (clipped to 1)
    4 teammates whose current goal is this cell / (m - 1)
    5 teammates inside this cell now / (m - 1)
    6 (cell x - robot x) / map width  · 0.5 + 0.5                          (in [0, 1])
    7 (cell y - robot y) / map height · 0.5 + 0.5
    8 1 if this cell is the robot's current goal
    9 the accessible belief mass in the cell, as a fraction of all of it

**Extra candidate features** (``extra_features=True``): the observation gets a key
``goals_extra = Box(0, 1, (K, E))`` (E = :data:`N_EXTRA_FEATURES`), row j again about candidate
j, for a policy that scores candidates from their own rows (:mod:`train.scorer`)::

    0 the ranking score of the cell / the best cell's (1 for the top-ranked; 0 if none scores)
    1 the robot's allocated mass in the cell / all the accessible mass in it (its share there)
    2 the robot's allocated mass in the cell / all its allocated mass
    3 the robot's allocated mass in the cell and its 8 neighbours / all its allocated mass
    4 straight distance from the cell to the nearest teammate's current goal / (5 cells), <= 1
    5 straight distance from the cell to the nearest teammate / (5 cells), clipped to 1

(1 in features 4 and 5 also where there is no teammate or no teammate goal.)

**Critic input** (``critic_state=True``): the observation gets a third key, ``team``, the
team's situation for a centralised (MAPPO-style) value function (:mod:`train.central`; the actor
does not read it): the accessible belief mass in each of the G goal cells (absolute, so it says
how much is left), every robot's position (x, y normalised by the map's extent, in robot
order), its current goal cell's point (the same; 0 without a goal) and a one-hot of this
robot's index: ``Box(0, 1, (G + 5 m,))``.

**Reward** (per robot, the team's): the env's reward summed over the macro period, discounted
inside it: ``R = sum_{j<k} gamma_step^j r_{t+j}``; a learner then discounts decisions by
``gamma_step^k`` (:attr:`MacroActionEnv.decision_gamma`), so returns equal the env's discounted
returns exactly. An episode that ends inside a period ends the macro step there (terminated or
truncated as the env says; the step's ``info["macro_env_steps"]`` says how many env steps ran).

**Per-robot credit** (``credit`` = a in [0, 1], default 0: the team reward above). With a > 0
the accessible-mass term of the env's reward, ``W · ΔM`` (W = ``reward.accessible_mass``, ΔM the
decrease of the accessible belief mass this env step, the same for every robot), becomes
``(1 - a) · W · ΔM + a · W · ΔM · s_i``: robot i's share ``s_i`` of the decrease is the mass its
own reading removed that no teammate's reading removed too (a difference reward, measured on the
belief before the step's update), over the mass all readings removed::

    q_k(x) = (P(z=1 | x, robot k) - fp) / (1 - fp)      (0 for a failed or a detecting robot)
    s_i = sum_x w(x) q_i(x) prod_{k != i} (1 - q_k(x)) / sum_x w(x) (1 - prod_k (1 - q_k(x)))

over the accessible particles x (weights w); sum_i s_i <= 1, the overlap of two robots' readings
is credited to neither. The other reward terms (time, contacts) stay the team's. It is
shaping for learning only: the evaluation metrics and :class:`MacroPolicy` do not depend on it.

**Infos**: the last env step's, with the event counts (``collisions_robot_robot``,
``collisions_robot_wall``) summed over the period and ``detected`` true if any step detected.

Seeding: the controller draws no random numbers; ``reset(seed=s)`` seeds the env only, so an
episode is reproduced bit for bit by its seed and its actions.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from pettingzoo import ParallelEnv

from acp_env.maps import FloorPlan
from baselines.allocation import consistent_owners
from baselines.navigation import GridRoutes, PathFollower
from train.wrappers import MixedTeamEnv, SpacesWrapper

__all__ = [
    "EVENT_KEYS",
    "N_EXTRA_FEATURES",
    "N_FEATURES",
    "MacroActionEnv",
    "MacroController",
    "MacroGrid",
    "MacroPolicy",
    "make_macro_greedy",
]

AgentID = str
FloatArray = NDArray[np.float64]
N_FEATURES = 10
N_EXTRA_FEATURES = 6
EVENT_KEYS = ("collisions_robot_robot", "collisions_robot_wall")


class MacroGrid:
    """The goal cells: a ``cell`` m grid over the free cells of the robots' route grid.

    A goal cell is a ``cell`` × ``cell`` square (aligned with the route grid's corner) holding
    at least one route-grid cell a robot fits in; its **goal point** is the free route-grid cell
    nearest the mean of those. Goal cells are numbered row-major (y then x).

    Attributes: ``routes`` (the :class:`GridRoutes`, ``route_cell`` m), ``points`` (G, 2) goal
    points [m], ``rc`` (G, 2) coarse (row, col), ``origin`` (2,) [m] the coarse grid's corner.
    """

    def __init__(
        self, floorplan: FloorPlan, radius: float, cell: float = 2.0, route_cell: float = 0.5
    ) -> None:
        if not cell > 0 or not route_cell > 0:
            raise ValueError(f"macro cell sizes must be > 0 [m], got {cell} and {route_cell}")
        self.floorplan = floorplan
        self.cell = cell
        self.routes = GridRoutes(floorplan, radius, route_cell)
        free = np.flatnonzero(self.routes.free)
        if len(free) == 0:
            raise ValueError("macro goals: no route-grid cell is free for this robot radius")
        centres = self.routes.centers[free]
        self.origin = centres.min(axis=0) - 0.5 * route_cell
        rc = np.floor((centres - self.origin) / cell).astype(np.int64)[:, ::-1]  # (row, col)
        self.shape = (int(rc[:, 0].max()) + 1, int(rc[:, 1].max()) + 1)
        keys = rc[:, 0] * self.shape[1] + rc[:, 1]
        uniq, inverse = np.unique(keys, return_inverse=True)
        self.rc = np.stack([uniq // self.shape[1], uniq % self.shape[1]], axis=1)
        points = []
        for g in range(len(uniq)):
            members = centres[inverse == g]
            nearest = np.argmin(np.sum((members - members.mean(axis=0)) ** 2, axis=1))
            points.append(members[nearest])
        self.points: FloatArray = np.asarray(points)
        self._lookup = np.full(self.shape[0] * self.shape[1], -1, dtype=np.int64)
        self._lookup[uniq] = np.arange(len(uniq))
        # the route-grid cell of each goal point (they are free cells: their own index)
        self._point_cells = np.array([self.routes.nearest_free(p) for p in self.points])
        self.longest_route = self._longest_route()
        # (G, G) 1 where two goal cells are the same or adjacent (8-neighbourhood)
        d = np.abs(self.rc[:, None, :] - self.rc[None, :, :]).max(axis=2)
        self.neighbours: FloatArray = (d <= 1).astype(np.float64)

    @property
    def n_goals(self) -> int:
        return len(self.points)

    def _longest_route(self) -> float:
        d = self.routes.distances_from(self.points[0])
        finite = d[np.isfinite(d)]
        return float(max(2.0 * finite.max(), self.cell)) if len(finite) else self.cell

    def cell_of(self, points: FloatArray) -> NDArray[np.int64]:
        """(N,) goal cell of each point (N, 2) [m]; -1 outside every goal cell."""
        rc = np.floor((np.asarray(points, float) - self.origin) / self.cell).astype(np.int64)
        rows, cols = rc[:, 1], rc[:, 0]
        inside = (rows >= 0) & (rows < self.shape[0]) & (cols >= 0) & (cols < self.shape[1])
        out = np.full(len(rc), -1, dtype=np.int64)
        out[inside] = self._lookup[rows[inside] * self.shape[1] + cols[inside]]
        return out

    def mass(self, cells: NDArray[np.int64], weights: FloatArray) -> FloatArray:
        """(G,) summed ``weights`` per goal cell (``cells`` from :meth:`cell_of`; -1 ignored)."""
        ok = cells >= 0
        summed = np.bincount(cells[ok], weights=weights[ok], minlength=self.n_goals)
        return summed.astype(np.float64)

    def route_lengths(self, start: FloatArray) -> FloatArray:
        """(G,) route length [m] from ``start`` (2,) to every goal point (inf: unreachable)."""
        d: FloatArray = self.routes.distances_from(start)[self._point_cells]
        return d


class MacroController:
    """Goal features, candidates, routes and velocity commands for every robot of one env.

    ``env``: the ``acp_env`` env (or a wrapper). ``period_s`` [s]: the macro period (a multiple
    of the env's ``dt``). ``cell`` [m]: goal cell size. ``candidates``: K (None: every goal
    cell, fixed order). ``allocation``: score and feature 1 use the robot's DWAA share.
    ``distance_scale`` [m]: the route length that halves a cell's score. ``stuck_time_s``: a
    robot that makes no progress this long is re-routed to its goal. ``critic_state``: add the
    critic-only ``team`` key; ``extra_features``: add the ``goals_extra`` key (module docstring).
    """

    def __init__(
        self,
        env: Any,
        period_s: float = 2.0,
        cell: float = 2.0,
        candidates: int | None = 8,
        allocation: bool = True,
        distance_scale: float = 10.0,
        tolerance: float = 0.35,
        stuck_time_s: float = 1.0,
        critic_state: bool = False,
        extra_features: bool = False,
    ) -> None:
        self.env = env.unwrapped
        dt = self.env.dt
        k = round(period_s / dt)
        if k < 1 or not math.isclose(k * dt, period_s, rel_tol=1e-6, abs_tol=1e-9):
            raise ValueError(
                f"macro period_s must be a positive multiple of the env's dt = {dt} s, "
                f"got {period_s}"
            )
        if not distance_scale > 0:
            raise ValueError(f"macro distance_scale must be > 0 [m], got {distance_scale}")
        self.steps_per_decision = k
        self.period_s = period_s
        cfg = self.env.config
        self.grid = MacroGrid(self.env.floorplan, cfg.robots.radius, cell)
        g = self.grid.n_goals
        if candidates is not None and not 1 <= candidates <= g:
            raise ValueError(
                f"macro candidates must be in [1, {g}] (the goal cells of this map at "
                f"cell = {cell} m) or null for all of them, got {candidates}"
            )
        self.n_candidates = g if candidates is None else candidates
        self.ranked = candidates is not None
        self.allocation = allocation
        self.distance_scale = distance_scale
        self.tolerance = tolerance
        self.stuck_time_s = stuck_time_s
        self.agents = list(self.env.possible_agents)
        self.m = len(self.agents)
        self.p_ini = np.array(cfg.coordination.p_ini, dtype=float)
        self.p_end = np.array(cfg.coordination.p_end, dtype=float)
        b = self.env.floorplan.bounds
        self._extent = np.array([b.x1 - b.x0, b.y1 - b.y0], dtype=float)
        self.critic_state = critic_state
        self._origin = np.array([b.x0, b.y0], dtype=float)
        obs_spaces: dict[str, spaces.Space[Any]] = {
            "goals": spaces.Box(0.0, 1.0, (self.n_candidates, N_FEATURES), np.float32),
            "state": self.env.observation_space(self.agents[0])["state"],
        }
        self.extra_features = extra_features
        if extra_features:
            shape = (self.n_candidates, N_EXTRA_FEATURES)
            obs_spaces["goals_extra"] = spaces.Box(0.0, 1.0, shape, np.float32)
        if critic_state:
            obs_spaces["team"] = spaces.Box(0.0, 1.0, (g + 5 * self.m,), np.float32)
        self.observation_space = spaces.Dict(obs_spaces)
        self.action_space = spaces.Discrete(self.n_candidates)
        self.reset()

    def reset(self) -> None:
        """Forget the previous episode (call after ``env.reset``): no goals, no candidates."""
        self.followers = [PathFollower(self.tolerance, self.stuck_time_s) for _ in self.agents]
        self.goal_cells = np.full(self.m, -1, dtype=np.int64)
        self.candidates = np.tile(np.arange(self.n_candidates), (self.m, 1))

    # ------------------------------------------------------------------ observation

    def _belief_masses(self) -> tuple[FloatArray, FloatArray]:
        """(G,) accessible mass per cell and (m, G) each robot's allocated mass per cell."""
        pf = self.env.belief
        cells = self.grid.cell_of(pf.positions)
        reach = cells >= 0
        reach &= self.env.floorplan.is_accessible(pf.positions)
        w = np.where(reach, pf.weights, 0.0)
        total = self.grid.mass(cells, w)
        own = np.zeros((self.m, self.grid.n_goals))
        if self.allocation and reach.any():
            idx = np.flatnonzero(reach)
            owners = consistent_owners(pf.positions[idx], w[idx], self.m, self.p_ini, self.p_end)
            for i in range(self.m):
                mine = idx[owners == i]
                own[i] = self.grid.mass(cells[mine], w[mine])
        elif not self.allocation:
            own[:] = total
        return total, own

    def note_goals(self, agents: Sequence[AgentID], paths: Mapping[AgentID, Any]) -> None:
        """Set the current goal of scripted robots ``agents`` to the end of their ``paths``
        (agent -> (n, 2) [m]; a robot without a path keeps its goal): feature 4 of the
        learners' observation counts teammates' goals whoever drives them."""
        for a in agents:
            path = paths.get(a)
            if path is not None and len(path):
                i = self.agents.index(a)
                self.goal_cells[i] = self.grid.cell_of(np.asarray(path)[-1:])[0]

    def observe(
        self, agents: Sequence[AgentID] | None = None
    ) -> dict[AgentID, dict[str, NDArray[np.float32]]]:
        """The observation of every live robot (or of ``agents``) now (module docstring); sets
        their :attr:`candidates`."""
        env = self.env
        positions = env.robot_positions
        total, own = self._belief_masses()
        lengths = np.stack([self.grid.route_lengths(p) for p in positions])  # (m, G)
        here = self.grid.cell_of(positions)
        longest = self.grid.longest_route
        g = self.grid.n_goals
        rel = (self.grid.points[None] - positions[:, None]) / self._extent  # (m, G, 2)
        state = env._state_vectors  # (m, 8) as in the env's own observation
        all_mass = total.sum()
        wanted = list(env.agents or self.agents) if agents is None else list(agents)
        obs = {}
        for i, agent in enumerate(self.agents):
            if agent not in wanted:
                continue
            others = [j for j in range(self.m) if j != i]
            feats = np.zeros((g, N_FEATURES))
            feats[:, 0] = total / total.max() if total.max() > 0 else 0.0
            feats[:, 1] = own[i] / own[i].max() if own[i].max() > 0 else 0.0
            feats[:, 2] = np.minimum(lengths[i] / longest, 1.0)
            if others:
                feats[:, 3] = np.minimum(lengths[others].min(axis=0) / longest, 1.0)
                goals = self.goal_cells[others]
                feats[:, 4] = np.bincount(goals[goals >= 0], minlength=g) / len(others)
                inside = here[others]
                feats[:, 5] = np.bincount(inside[inside >= 0], minlength=g) / len(others)
            else:
                feats[:, 3] = 1.0
            feats[:, 6:8] = np.clip(0.5 * rel[i] + 0.5, 0.0, 1.0)
            if self.goal_cells[i] >= 0:
                feats[self.goal_cells[i], 8] = 1.0
            feats[:, 9] = total / all_mass if all_mass > 0 else 0.0
            order = self._rank(own[i], lengths[i]) if self.ranked else np.arange(g)
            self.candidates[i] = order[: self.n_candidates]
            obs[agent] = {
                "goals": feats[self.candidates[i]].astype(np.float32),
                "state": np.asarray(state[i], dtype=np.float32),
            }
            if self.extra_features:
                extra = self._extra(i, total, own[i], lengths[i], positions)
                obs[agent]["goals_extra"] = extra[self.candidates[i]].astype(np.float32)
            if self.critic_state:
                obs[agent]["team"] = self._team(total, positions, i)
        return {a: obs[a] for a in wanted}

    def _extra(
        self, i: int, total: FloatArray, own: FloatArray, lengths: FloatArray, positions: FloatArray
    ) -> FloatArray:
        """(G, E) the extra features of robot ``i`` for every goal cell (module docstring)."""
        g = self.grid.n_goals
        out = np.ones((g, N_EXTRA_FEATURES))
        score = self._score(own, lengths)
        top = score.max()
        out[:, 0] = score / top if top > 0 else 0.0
        out[:, 1] = np.divide(own, total, out=np.zeros(g), where=total > 0)
        mine = own.sum()
        out[:, 2] = own / mine if mine > 0 else 0.0
        out[:, 3] = np.minimum(self.grid.neighbours @ own / mine, 1.0) if mine > 0 else 0.0
        scale = 5.0 * self.grid.cell
        points = self.grid.points
        others = [j for j in range(self.m) if j != i]
        goals = [self.goal_cells[j] for j in others if self.goal_cells[j] >= 0]
        if goals:
            d = np.linalg.norm(points[:, None] - points[goals][None], axis=2).min(axis=1)
            out[:, 4] = np.minimum(d / scale, 1.0)
        if others:
            d = np.linalg.norm(points[:, None] - positions[others][None], axis=2).min(axis=1)
            out[:, 5] = np.minimum(d / scale, 1.0)
        return np.clip(out, 0.0, 1.0)

    def _team(self, total: FloatArray, positions: FloatArray, i: int) -> NDArray[np.float32]:
        """The ``team`` key of robot ``i``'s observation (module docstring, "Critic input")."""
        scale = np.maximum(self._extent, 1e-9)
        where = np.clip((positions - self._origin) / scale, 0.0, 1.0)
        goals = np.zeros((self.m, 2))
        has = self.goal_cells >= 0
        goals[has] = np.clip((self.grid.points[self.goal_cells[has]] - self._origin) / scale, 0, 1)
        me = np.zeros(self.m)
        me[i] = 1.0
        parts = [np.clip(total, 0.0, 1.0), where.ravel(), goals.ravel(), me]
        return np.concatenate(parts).astype(np.float32)

    def _score(self, mass: FloatArray, lengths: FloatArray) -> FloatArray:
        """(G,) the ranking score ``mass / (1 + length / distance_scale)`` (0: unreachable)."""
        finite = np.where(np.isfinite(lengths), lengths, 1e9)
        score: FloatArray = np.where(
            np.isfinite(lengths), mass / (1.0 + finite / self.distance_scale), 0.0
        )
        return score

    def _rank(self, mass: FloatArray, lengths: FloatArray) -> NDArray[np.int64]:
        """Goal cells by decreasing ``mass / (1 + length / distance_scale)``, then nearest."""
        finite = np.where(np.isfinite(lengths), lengths, 1e9)
        return np.lexsort((np.arange(len(mass)), finite, -self._score(mass, lengths)))

    # ------------------------------------------------------------------ acting

    def decide(self, actions: Mapping[AgentID, Any]) -> None:
        """Route each robot in ``actions`` to the goal of its chosen candidate index."""
        positions = self.env.robot_positions
        for agent, action in actions.items():
            i = self.agents.index(agent)
            a = int(np.asarray(action).reshape(-1)[0]) if np.ndim(action) else int(action)
            if not 0 <= a < self.n_candidates:
                raise ValueError(
                    f"macro action of {agent}: {action!r} is not a candidate index in "
                    f"[0, {self.n_candidates})"
                )
            goal = int(self.candidates[i, a])
            if goal != self.goal_cells[i] or self.followers[i].done:
                self.goal_cells[i] = goal
                self._route(i, positions[i])

    def _route(self, i: int, start: FloatArray) -> None:
        goal = self.grid.points[self.goal_cells[i]]
        path = self.grid.routes.route(start, goal)
        self.followers[i].set_path(np.vstack([path[1:], goal]) if len(path) > 1 else path)

    def commands(
        self, agents: Sequence[AgentID] | None = None
    ) -> dict[AgentID, NDArray[np.float32]]:
        """(2,) velocity action per live robot (or of ``agents``) to its goal (0 once there)."""
        env = self.env
        positions = env.robot_positions
        out = {}
        for agent in env.agents if agents is None else agents:
            i = self.agents.index(agent)
            follower = self.followers[i]
            if follower.stuck() and self.goal_cells[i] >= 0:
                self._route(i, positions[i])
            out[agent] = follower.command(positions[i], env.dt).astype(np.float32)
        return out


class MacroActionEnv(SpacesWrapper):
    """PettingZoo parallel wrapper: each robot's action is a goal (see the module docstring).

    ``MacroActionEnv(acp_env.parallel_env("two_rooms"), period_s=2.0, candidates=8)``;
    ``gamma_step`` discounts the env rewards inside a macro period (use
    :attr:`decision_gamma` = ``gamma_step ** k`` between decisions). Other keywords go to
    :class:`MacroController`.

    **Beside scripted teammates**: wrap a :class:`train.wrappers.MixedTeamEnv`
    (``MacroActionEnv(MixedTeamEnv(env, scripted=[...]), ...)``); the agents are then its
    learning robots, the scripted ones act every env step inside the macro period, and their
    current goals (the ends of their planned paths) fill feature 4 of the learners' goals.
    """

    def __init__(
        self, env: ParallelEnv, gamma_step: float = 1.0, credit: float = 0.0, **controller: Any
    ) -> None:
        super().__init__(env)
        if not 0.0 < gamma_step <= 1.0:
            raise ValueError(f"macro gamma_step must be in (0, 1], got {gamma_step}")
        if not 0.0 <= credit <= 1.0:
            raise ValueError(f"macro credit must be in [0, 1], got {credit}")
        self.credit = float(credit)
        self.controller = MacroController(env, **controller)
        self.gamma_step = gamma_step
        self.decision_gamma = gamma_step**self.controller.steps_per_decision
        self.mixed = env if isinstance(env, MixedTeamEnv) else None
        self.possible_agents = list(env.possible_agents)
        self.observation_spaces = dict.fromkeys(
            self.possible_agents, self.controller.observation_space
        )
        self.action_spaces = dict.fromkeys(self.possible_agents, self.controller.action_space)

    def _observe(self, agents: Sequence[AgentID]) -> dict[AgentID, Any]:
        mixed = self.mixed
        if mixed is not None and mixed.teammate is not None:
            self.controller.note_goals(mixed.scripted, getattr(mixed.teammate, "paths", {}))
        return self.controller.observe(agents)

    def reset(
        self,
        seed: int | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[dict[AgentID, Any], dict[AgentID, dict[str, Any]]]:
        _, infos = self.env.reset(seed=seed, options=options)
        self.controller.reset()
        self.agents = list(self.env.agents)
        return self._observe(self.agents), infos

    def step(
        self, actions: Mapping[AgentID, Any]
    ) -> tuple[
        dict[AgentID, Any],
        dict[AgentID, float],
        dict[AgentID, bool],
        dict[AgentID, bool],
        dict[AgentID, dict[str, Any]],
    ]:
        live = list(self.env.agents)
        missing = [a for a in live if a not in actions]
        if missing or any(a not in live for a in actions):
            raise ValueError(
                f"macro step: need one goal index for every live robot {live}, got "
                f"{sorted(actions)}"
            )
        self.controller.decide(actions)
        totals = dict.fromkeys(live, 0.0)
        events = {a: dict.fromkeys(EVENT_KEYS, 0) for a in live}
        detected = dict.fromkeys(live, False)
        discount, n_steps = 1.0, 0
        while n_steps < self.controller.steps_per_decision:
            n_steps += 1
            before = self._belief_before() if self.credit > 0 else None
            _, rewards, terms, truncs, infos = self.env.step(self.controller.commands(live))
            if before is not None:
                rewards = self._credited(rewards, *before)
            for a in live:
                totals[a] += discount * float(rewards[a])
                for key in EVENT_KEYS:
                    events[a][key] += int(infos[a].get(key, 0))
                detected[a] |= bool(infos[a].get("detected", False))
            discount *= self.gamma_step
            if any(terms[a] or truncs[a] for a in live):
                break
        out_infos = {
            a: {**infos[a], **events[a], "detected": detected[a], "macro_env_steps": n_steps}
            for a in live
        }
        self.agents = list(self.env.agents)
        # the episode ended: the final observation of every robot that was live
        obs = self._observe(self.agents or live)
        return obs, totals, terms, truncs, out_infos

    def _belief_before(self) -> tuple[FloatArray, FloatArray, float]:
        """The accessible particles (positions, weights) and the accessible mass before a step."""
        env = self.controller.env
        pf = env.belief
        positions = np.array(pf.positions, dtype=np.float64)
        reach = env.floorplan.is_accessible(positions)
        weights = np.array(pf.weights, dtype=np.float64)[reach]
        return positions[reach], weights, float(env._summary.accessible_mass)

    def shares(self, positions: FloatArray, weights: FloatArray) -> FloatArray:
        """(m,) each robot's share ``s_i`` of the mass this step's readings removed (module
        docstring, "Per-robot credit"), from the robots' positions and readings now."""
        env = self.controller.env
        sensor = env.sensor
        m = self.controller.m
        q = np.zeros((m, len(weights)))
        informative = 1.0 - sensor.fp
        robots = env.robot_positions
        for k in range(m):
            if env.alive[k] and not env._readings[k] and informative > 0:
                p = sensor.detection_probability(robots[k], positions)
                q[k] = np.clip((p - sensor.fp) / informative, 0.0, 1.0)
        miss = 1.0 - q
        removed = float(np.sum(weights * (1.0 - np.prod(miss, axis=0))))
        if not removed > 0:
            return np.zeros(m)
        out = np.empty(m)
        for i in range(m):
            others = np.prod(np.delete(miss, i, axis=0), axis=0) if m > 1 else 1.0
            out[i] = float(np.sum(weights * q[i] * others)) / removed
        return out

    def _credited(
        self,
        rewards: Mapping[AgentID, float],
        positions: FloatArray,
        weights: FloatArray,
        mass_before: float,
    ) -> dict[AgentID, float]:
        """The step's rewards with the mass term split by :meth:`shares` (weight ``credit``)."""
        env = self.controller.env
        w = float(env.config.reward.accessible_mass)
        decrease = mass_before - float(env._summary.accessible_mass)
        s = self.shares(positions, weights)
        out = {}
        for a, r in rewards.items():
            i = self.controller.agents.index(a)
            out[a] = float(r) + self.credit * w * decrease * (s[i] - 1.0)
        return out


class MacroPolicy:
    """Acts in the plain env with a model trained on :class:`MacroActionEnv`, as in training.

    Every ``k`` env steps (from the episode's first step) it builds the macro observation,
    asks ``choose(batch)`` for one candidate index per live controlled robot (``batch``: the
    stacked observations, ``{"goals": (n, K, F), "state": (n, 8)}``) and routes the robots; in
    between it returns the route follower's commands. ``controller`` holds the macro settings.

    **Mixed teams.** With ``controlled`` (default: every robot), the other robots are driven by
    the scripted policy ``teammates`` (``teammate_options``; seeded by ``reset``); a scripted
    robot's current goal, for feature 4 of the learners' observation, is the end of its path.
    """

    def __init__(
        self,
        env: Any,
        choose: Callable[[dict[str, NDArray[np.float32]]], Sequence[int] | NDArray[np.int64]],
        *,
        controlled: Sequence[AgentID] | None = None,
        teammates: str = "pf_dwaa",
        teammate_options: Mapping[str, Any] | None = None,
        seed: int | None = None,
        **controller: Any,
    ) -> None:
        self.env = env.unwrapped
        self.choose = choose
        self.controller = MacroController(env, **controller)
        robots = list(self.env.possible_agents)
        self.controlled = list(robots if controlled is None else controlled)
        unknown = [a for a in self.controlled if a not in robots]
        if unknown or not self.controlled:
            raise ValueError(f"controlled: give robots of {robots}, got {controlled}")
        self.scripted = [a for a in robots if a not in self.controlled]
        self.teammate: Any = None
        if self.scripted:
            from acp_env.policies import make_policy

            self.teammate = make_policy(teammates, env, seed=seed, **dict(teammate_options or {}))
        self.forward_ms: list[float] = []
        self._choices = self._top_choices = 0

    def reset(self, seed: int | None = None) -> None:
        """New episode; ``seed`` goes to ``choose.reset`` (sampling) and the teammates."""
        self.controller.reset()
        self.forward_ms = []
        self._choices = self._top_choices = 0
        reset = getattr(self.choose, "reset", None)
        if callable(reset):
            reset(seed)
        if self.teammate is not None:
            self.teammate.reset(seed=seed)

    def act(
        self, observations: dict[str, Any], infos: dict[str, dict[str, Any]]
    ) -> dict[str, NDArray[np.float32]]:
        actions: dict[str, NDArray[np.float32]] = {}
        live = [a for a in self.env.agents if a in observations and a in self.controlled]
        if live and self.env.steps % self.controller.steps_per_decision == 0:
            t0 = time.perf_counter()
            # the teammates' goals as of their last action, as MacroActionEnv sees them
            if self.teammate is not None:
                paths = getattr(self.teammate, "paths", {})
                self.controller.note_goals(self.scripted, paths)
            obs = self.controller.observe(live)
            batch = {key: np.stack([obs[a][key] for a in live]) for key in obs[live[0]]}
            chosen = np.asarray(self.choose(batch)).reshape(-1)
            self.controller.decide({a: int(chosen[j]) for j, a in enumerate(live)})
            self.forward_ms.append(1e3 * (time.perf_counter() - t0))
            self._choices += len(chosen)
            self._top_choices += int(np.sum(chosen == 0))
        actions.update(self.controller.commands(live))
        others = [a for a in observations if a in self.scripted]
        if others:
            actions.update(self.teammate.act({a: observations[a] for a in others}, infos))
        if self.env.render_mode is not None:  # draw the learners' routes to their goals
            positions = self.env.robot_positions
            paths = {}
            for a in live:
                i = self.controller.agents.index(a)
                left = self.controller.followers[i].remaining
                if left:
                    paths[a] = np.vstack([positions[i], self.controller.followers[i].path[-left:]])
            if self.teammate is None:
                self.env.annotate(paths=paths)
            else:  # the scripted teammates annotate their own paths; add the learners'
                self.env.annotate(paths={**self.env.annotations.get("paths", {}), **paths})
        return actions

    def metrics(self) -> dict[str, Any]:
        """``mean_policy_ms``/``p95_policy_ms`` per decision (observation + choice),
        ``n_decisions``, ``top_candidate_frac``, with a model's chooser
        ``top_candidate_prob_mean``/``_min`` (its probability of the top-ranked candidate over
        the episode's robot decisions), then the teammates' metrics."""
        times = np.asarray(self.forward_ms)
        out: dict[str, Any] = {
            "mean_policy_ms": float(times.mean()) if len(times) else float("nan"),
            "p95_policy_ms": float(np.percentile(times, 95)) if len(times) else float("nan"),
            "n_decisions": len(times),
            # robot decisions that took candidate 0 (with ranked candidates: the top-ranked goal)
            "top_candidate_frac": self._top_choices / self._choices if self._choices else None,
        }
        top = getattr(self.choose, "top_probabilities", None)
        if top:  # a model's chooser: how sure it was of the top-ranked candidate
            out["top_candidate_prob_mean"] = float(np.mean(top))
            out["top_candidate_prob_min"] = float(np.min(top))
        teammate_metrics = getattr(self.teammate, "metrics", None)
        if callable(teammate_metrics):
            out.update(teammate_metrics())
        return out


def _top_candidate(batch: dict[str, NDArray[np.float32]]) -> NDArray[np.int64]:
    """Candidate 0 for every robot: the best-scored cell of its own ranking."""
    return np.zeros(len(batch["state"]), dtype=np.int64)


def make_macro_greedy(env: Any, seed: int | None = None, **controller: Any) -> MacroPolicy:
    """Method ``macro_greedy``: every robot always takes its top-ranked candidate goal.

    With the default ranking (the robot's DWAA share of the belief in a cell over
    ``1 + route length / distance_scale``) this is a greedy allocated search on the macro grid:
    the baseline a policy learned on :class:`MacroActionEnv` with ranked candidates must beat.
    ``controller``: the :class:`MacroController` keywords (``candidates`` must not be None).
    """
    if controller.get("candidates", 8) is None:
        raise ValueError("macro_greedy needs ranked candidates (candidates: an integer)")
    return MacroPolicy(env, _top_candidate, **controller)
