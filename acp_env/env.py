"""``acp_search_v0``: a team of robots searches a building for a moving child with RFID readers.

This module docstring and :class:`ACPParallelEnv`'s are the environment's spec card.

=====================  =====================================================================
Import                 ``acp_env.parallel_env(scenario="two_rooms")``
Actions                continuous, ``Box(-1, 1, (2,), float32)`` per robot
Parallel API           yes (AEC through ``acp_env.env``)
Agents                 ``robot_0 … robot_{m-1}``  (``robots.count``)
Observation            ``Dict(belief=Box(0, 1, (4, H, W)), state=Box(-1, 1, (8,)))``
State                  ``Box(-1, 1, (3·H·W + 5·m + 1,))`` (``state()``, for centralised critics)
=====================  =====================================================================

Version history: v0 — first release.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from pettingzoo import ParallelEnv

from acp_env.backend import env_kernels
from acp_env.belief import ParticleFilter
from acp_env.belief_sources import make_belief_source
from acp_env.config import MapConfig, ScenarioConfig
from acp_env.failures import FailureSchedule
from acp_env.maps import FloorPlan
from acp_env.observations import ObservationBuilder
from acp_env.sensors import RFIDSensor
from acp_env.target import Target
from acp_env.world import World

__all__ = ["PF_COLLAPSE", "ACPParallelEnv"]

AgentID = str
ObsType = dict[str, NDArray[np.float32]]

PF_COLLAPSE: dict[str | None, int] = {None: 0, "reinit": 1, "skip": 2}
"""``info["pf_collapse"]`` codes: what the particle filter did at this step's update.

0: nothing special; 1 (``"reinit"``): no particle explained the readings, so the particles were
redrawn over the free space and weighed; 2 (``"skip"``): no redrawn particle did either, so the
update was skipped and the prior kept. ``episode_metrics()["pf_collapses"]`` counts 1 and 2.
"""


@dataclass(frozen=True)
class BeliefSummary:
    """What a step's reward, termination and infos read of the beliefs, computed once per step
    after the filters ran (:meth:`ACPParallelEnv._summarise`).

    ``accessible_mass`` and ``entropy`` [nats] are the shared (oracle) filter's; ``robot_mass``
    and ``robot_entropy`` (m floats) each robot's own belief's (the shared values in shared mode).
    """

    accessible_mass: float
    entropy: float
    robot_mass: tuple[float, ...]
    robot_entropy: tuple[float, ...]


class ACPParallelEnv(ParallelEnv[AgentID, ObsType, NDArray[np.float32]]):
    """Active cooperative perception: find a child with a team of robots and a shared belief.

    **Agents.** ``robot_0 … robot_{m-1}``. All robots act at once (parallel API).

    **Action** (per robot): ``Box(-1, 1, (2,), float32)``, a holonomic velocity command as a
    fraction of ``robots.max_speed`` [m/s] along x and y. Out-of-range values are clipped to
    [-1, 1] and the commanded speed to ``max_speed``; NaN/inf, a wrong shape, an unknown agent or
    a missing live agent raise ``ValueError``. The pymunk drive follows the command with limited
    force, walls and other robots push back.

    **Observation** (per robot): a dict; see :mod:`acp_env.observations` for the channels.

    ============  ====================================================================
    ``belief``    ``(4, H, W)`` float32 in [0, 1]: belief density, obstacles, other
                  robots, self; ``H × W`` covers the map at ``observation.cell`` m
    ``state``     ``(8,)`` float32 in [-1, 1]: x, y (scaled to the map), cos and sin
                  heading, vx, vy (over max_speed), last reading, time fraction
    ============  ====================================================================

    **Each step** (``episode.dt`` seconds, default 0.2 s, the paper's PF period): robots move
    (``physics_substeps`` pymunk steps), the child moves, every robot takes an RFID reading, the
    shared particle filter runs one iteration (predict → update with all readings → resample).

    **Belief** (``belief.mode``): ``shared`` — the paper's one filter fed by every reading
    (``belief``, and ``beliefs[i] is belief``); ``decentralised`` — every robot owns a filter
    ``beliefs[i]`` fed over a simulated lossy, range-limited network (``comms`` block, see
    :mod:`acp_env.belief_sources`, :mod:`acp_env.comms`, :mod:`acp_env.fusion`); its
    observation's belief channel, its reward's belief terms and its infos come from its own
    filter, while ``belief`` stays the oracle (every reading) on which completion is measured
    and ``state()`` is built.

    **Failures** (``robots.failures``, ``robots.failure_rate``): a failed robot brakes (its body
    stays, an obstacle), reads and sends nothing; its agent is terminated that step and leaves
    ``agents``. ``believed_alive(i)`` is the team robot i believes working: the truth in shared
    mode, the teammates heard within ``comms.timeout`` in decentralised mode.

    **Reward** (one team reward, the same for every robot in shared mode), per step:
    ``reward.entropy · ΔH_decrease + reward.accessible_mass · Δmass_decrease
    + reward.detection · true_detections − reward.collision · contact_events − reward.time · dt``,
    with H the spatial belief entropy [nats] on a ``reward.entropy_cell`` grid and mass the belief
    mass in the region robots can reach.

    **Termination** by ``episode.mode``: ``clear`` when the accessible belief mass falls below
    ``episode.clear_threshold`` (the paper's completion time); ``find`` at the first true
    detection; ``track`` never (run to the time limit, tracking error measured after the first
    detection). **Truncation** after ``max_steps = ceil(episode.max_time / dt)`` steps.

    **Infos** per robot, the same seven keys after ``reset`` and at every step (numbers and
    booleans only, so TorchRL, Tianshou, SuperSuit and Gymnasium's vector envs can batch them):
    ``reading`` (bool), ``detected`` (bool, a true detection by this robot),
    ``collisions_robot_robot``, ``collisions_robot_wall`` (int, events this step), ``entropy``
    (float, [nats]), ``accessible_mass`` (float), ``pf_collapse`` (int, :data:`PF_COLLAPSE`:
    0 none, 1 the particles were redrawn, 2 the update was skipped). Decentralised mode adds
    ``msgs_delivered``, ``msgs_dropped``, ``msgs_late``, ``msgs_relayed`` (int, network totals
    this step) and
    ``teammates_believed_alive`` (int); there ``entropy``, ``accessible_mass`` and
    ``pf_collapse`` are those of the robot's own filter.

    **Episode metrics** (see DESIGN.md, "Metrics"; ``None`` for a time that did not happen) are
    not in the infos: :meth:`episode_metrics` gives the episode so far (after the last step: the
    finished one), and :attr:`last_episode_metrics` keeps the last finished episode's through
    ``reset`` (for wrappers that reset on their own, e.g. vector envs). ``info["episode"]`` is left
    to Gymnasium's ``RecordEpisodeStatistics`` and SB3's ``Monitor``. Decentralised mode's
    episode metrics add the network totals, replay counters and per-robot
    ``robot{i}_completion_time_s`` and ``robot{i}_pf_collapses``; scenarios with failures add
    ``robots_failed``, ``first_failure_s`` and ``completion_after_failure_s``.

    **Episode length.** ``episode.max_time`` [s], or ``max_cycles`` env steps (PettingZoo's
    argument, an alias: ``max_time = max_cycles · dt``).

    **Seeding.** ``reset(seed=s)`` reproduces the episode bit for bit, also in another process.
    ``reset()`` without a seed continues the env's own generator.

    **Arguments.** ``ACPParallelEnv(config, render_mode=None)``; or
    ``acp_env.parallel_env(scenario="two_rooms", render_mode=None, max_cycles=None, **overrides)``
    with dotted override paths (``**{"robots.count": 3}`` or ``robots__count=3``).
    """

    metadata = {  # noqa: RUF012 - PettingZoo's convention is a class-level dict
        "name": "acp_search_v0",
        "render_modes": ["human", "rgb_array"],
        "render_fps": 10,
        "is_parallelizable": True,
    }

    _summary: BeliefSummary  # this step's belief summaries (set by reset and step)
    _collisions: list[int]  # the episode's robot-robot and robot-wall contact events
    _wall_time: float  # [s] spent in step() this episode

    def __init__(self, config: ScenarioConfig, render_mode: str | None = None) -> None:
        modes = list(self.metadata["render_modes"])  # type: ignore[call-overload]
        if render_mode is not None and render_mode not in modes:
            raise ValueError(f"render_mode must be one of {modes} or None, got {render_mode!r}")
        self.config = config
        self.render_mode = render_mode
        self.floorplan = _floorplan(config)
        self.sensor = RFIDSensor(config.sensor, self.floorplan)
        self.n_robots = config.robots.count
        self.possible_agents = [f"robot_{i}" for i in range(self.n_robots)]
        self.agents: list[AgentID] = []
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self._obs_builder = ObservationBuilder(
            self.floorplan, config.observation.cell, self.n_robots, config.robots.max_speed
        )
        self.observation_spaces = {a: self._obs_builder.space for a in self.possible_agents}
        self.action_spaces = {
            a: spaces.Box(-1.0, 1.0, (2,), np.float32) for a in self.possible_agents
        }
        self.state_space = self._obs_builder.state_space
        self.dt = config.episode.dt  # [s]
        self.max_time = config.episode.max_time  # [s]
        # truncation counts steps: a sum of dt's drifts from max_time over long episodes
        self.max_steps = math.ceil(self.max_time / self.dt - 1e-9)
        self._rng = np.random.default_rng()
        self.annotations: dict[str, Any] = {}
        self._renderer: Any = None
        self._global_state: NDArray[np.float32] | None = None
        self.last_episode_metrics: dict[str, Any] | None = None
        """Metrics of the last finished episode (kept through ``reset``); None before the first."""
        self._reset_state(self._rng)
        self._observe()  # state() is defined before the first reset

    # ------------------------------------------------------------------ PettingZoo API

    def observation_space(self, agent: AgentID) -> spaces.Space[Any]:
        return self.observation_spaces[agent]

    def action_space(self, agent: AgentID) -> spaces.Space[Any]:
        return self.action_spaces[agent]

    def reset(
        self,
        seed: int | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[dict[AgentID, ObsType], dict[AgentID, dict[str, Any]]]:
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self._reset_state(self._rng)
        self.agents = list(self.possible_agents)
        obs = self._observe()
        no_contacts = [0] * self.n_robots
        infos = self._infos(no_contacts, no_contacts)
        if self.render_mode == "human":
            self.render()
        return obs, infos

    def step(
        self, actions: Mapping[AgentID, Any]
    ) -> tuple[
        dict[AgentID, ObsType],
        dict[AgentID, float],
        dict[AgentID, bool],
        dict[AgentID, bool],
        dict[AgentID, dict[str, Any]],
    ]:
        if not self.agents:
            raise RuntimeError("step() called on a finished episode: call reset() first")
        velocities = self._velocities(actions)
        t0 = time.perf_counter()
        failed = self._fail_robots(velocities)
        rr, rw = self.world.step(velocities)
        self.target.step(self.dt, self._rng)
        self._sense()
        self._beliefs.step(self.steps, self.robot_positions, self._readings, self.alive, self._rng)
        self.sim_time += self.dt
        self.steps += 1
        # the template: the belief summaries once, then pure functions of them
        before = self._summary
        self._summary = self._summarise()
        contacts = sum(rr) // 2, sum(rw)  # events: a pair's counts once
        reward = self._reward(before, self._summary, contacts)
        terminated = self._is_terminated(self._summary)
        self._record_completions(self._summary, terminated)
        truncated = not terminated and self.steps >= self.max_steps
        # the team can only be lost at a step where robots fail
        ended = terminated or truncated or (failed is not None and not self.alive.any())
        self._track()
        self._collisions = [self._collisions[0] + contacts[0], self._collisions[1] + contacts[1]]
        self._wall_time += time.perf_counter() - t0
        obs = self._observe()
        infos = self._infos(rr, rw)
        if ended:
            self.last_episode_metrics = self.episode_metrics()
        agents = self.agents
        index = self._index
        rewards = {a: reward[index[a]] for a in agents}
        if failed is None:
            terminations = dict.fromkeys(agents, terminated)
        else:
            terminations = {a: terminated or bool(failed[index[a]]) for a in agents}
        truncations = dict.fromkeys(agents, truncated)
        if ended:
            self.agents = []
        elif failed is not None:
            self.agents = [a for a in agents if self.alive[index[a]]]
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terminations, truncations, infos

    def state(self) -> NDArray[np.float32]:
        """Global state for centralised critics: (3·H·W + 5·m + 1,) float32, a fresh array."""
        if self._global_state is None:
            self._global_state = self._obs_builder.global_state(
                self._shared_raster, self._state_vectors
            )
        return self._global_state.copy()

    def render(self) -> NDArray[np.uint8] | None:
        if self.render_mode is None:
            import gymnasium

            gymnasium.logger.warn(
                "render() called without a render_mode; pass render_mode="
                "'rgb_array' or 'human' when making the env"
            )
            return None
        if self._renderer is None:
            from acp_env.render import Renderer  # pygame only when drawing

            self._renderer = Renderer(self, self.render_mode)
        frame: NDArray[np.uint8] | None = self._renderer.draw()
        return frame

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------------------ properties

    @property
    def unwrapped(self) -> ACPParallelEnv:
        return self

    @property
    def robot_positions(self) -> NDArray[np.float64]:
        """(m, 2) robot positions [m]."""
        return self.world.positions

    @property
    def wall_time_s(self) -> float:
        """Wall-clock seconds spent in ``step()`` this episode.

        Not part of ``infos`` or :meth:`episode_metrics`: those are reproducible bit for bit.
        """
        return self._wall_time

    @property
    def target_position(self) -> NDArray[np.float64]:
        """(2,) true target position [m]. Privileged: for evaluation and rendering only."""
        return self.target.position.copy()

    @property
    def beliefs(self) -> list[ParticleFilter]:
        """The filter each robot plans and is rewarded on, ``beliefs[i]`` for ``robot_i``.

        ``belief.mode: shared``: the shared filter ``belief`` for every robot;
        ``decentralised``: each robot's own filter (``belief`` is then the oracle).
        """
        return self._beliefs.filters

    def believed_alive(self, i: int) -> NDArray[np.bool_]:
        """(m,) bool: the robots that robot i believes are working (itself included).

        Shared belief: the truth. Decentralised: the teammates it heard from within
        ``comms.timeout`` seconds.
        """
        return self._beliefs.believed_alive(i)

    def agreed_belief(
        self, i: int, every_s: float = 1.0, lag_s: float | None = None
    ) -> ParticleFilter:
        """A belief robot i can expect its teammates to hold too, to allocate on.

        Shared: ``belief``. Decentralised with the ``readings`` fusion: a copy of its filter
        after the last step of an ``every_s`` grid at least ``lag_s`` old, if it holds every
        reading of the teammates it believes alive through it (see
        :meth:`acp_env.belief_sources.DecentralisedBeliefs.agreed_belief`); else its own.
        """
        return self._beliefs.agreed_belief(i, every_s, lag_s)

    def annotate(self, **annotations: Any) -> None:
        """Drawing hook for policies; known keys (all optional, replaced when given):

        ``particle_owners`` (N,) int robot index per particle of ``belief.positions`` (-1: none);
        ``paths`` ``{agent: (k, 2) [m]}`` planned paths; ``trees`` ``{agent: (nodes (n, 2) [m],
        parents (n,) int, -1 at the root)}`` planning trees.
        """
        unknown = set(annotations) - {"particle_owners", "paths", "trees"}
        if unknown:
            raise ValueError(
                f"annotate: unknown keys {sorted(unknown)}; expected particle_owners, paths, trees"
            )
        self.annotations.update(annotations)

    # ------------------------------------------------------------------ internals

    def _reset_state(self, rng: np.random.Generator) -> None:
        cfg = self.config
        self.world = World(self.floorplan, cfg.robots, cfg.episode.dt, cfg.episode.physics_substeps)
        self.target = Target(self.floorplan, cfg.target, rng)
        self.belief = ParticleFilter.from_config(
            config=cfg.filter, floorplan=self.floorplan, rng=rng
        )
        self._beliefs = make_belief_source(cfg, self.floorplan, self.sensor, self.belief, rng)
        self._failures = FailureSchedule(cfg.robots, cfg.episode.dt)
        self.alive = np.ones(self.n_robots, dtype=bool)  # robots that have not failed
        self._first_failure: float | None = None
        self.sim_time = 0.0  # [s]
        self.steps = 0
        self._readings = np.zeros(self.n_robots, dtype=bool)
        self._detections = np.zeros(self.n_robots, dtype=bool)
        self._n_detections = 0  # true detections of the step (the count of _detections)
        self._collisions = [0, 0]
        self._first_detection: float | None = None
        self._completion: float | None = None
        self._tracking_errors: list[float] = []
        self._wall_time = 0.0
        self._summary = self._summarise()
        self._robot_completion: list[float | None] = [None] * self.n_robots
        self.annotations = {}

    def _velocities(self, actions: Mapping[AgentID, Any]) -> NDArray[np.float64]:
        v = self._all_actions(actions)
        if v is None:
            v = self._checked_actions(actions)
        kernels = env_kernels()
        if kernels is not None:
            finite, scaled = kernels.velocities(v, float(self.config.robots.max_speed))
            if finite:
                return np.asarray(scaled, dtype=np.float64)
        if not np.isfinite(v).all():
            bad = [a for a in actions if not np.isfinite(v[self._index[a]]).all()]
            raise ValueError(
                f"action of {bad[0]} is not finite: "
                f"{v[self._index[bad[0]]].tolist()}; expected two numbers in [-1, 1]"
            )
        np.clip(v, -1.0, 1.0, out=v)
        speed = np.hypot(v[:, 0], v[:, 1])
        v[speed > 1.0] /= speed[speed > 1.0, None]
        return v * self.config.robots.max_speed

    def _all_actions(self, actions: Mapping[AgentID, Any]) -> NDArray[np.float64] | None:
        """The common case in one array call: every robot live and acting with a (2,) action.

        None if anything is unusual; :meth:`_checked_actions` then finds and names the problem.
        """
        agents = self.agents
        if (
            len(agents) != self.n_robots
            or not isinstance(actions, Mapping)
            or len(actions) != self.n_robots
        ):
            return None
        try:
            raw = np.array([actions[a] for a in agents])
        except (KeyError, TypeError, ValueError):
            return None
        if raw.dtype.kind not in "iuf" or raw.shape != (self.n_robots, 2):
            return None  # text, booleans, complex numbers: the checked path names them
        return raw.astype(np.float64)

    def _checked_actions(self, actions: Mapping[AgentID, Any]) -> NDArray[np.float64]:
        """(m, 2) actions, one by one, with a clear error for anything malformed."""
        if not isinstance(actions, Mapping):
            raise ValueError(
                f"actions must be a dict agent -> action, got {type(actions).__name__}"
            )
        unknown = [a for a in actions if a not in self._index]
        if unknown:
            raise ValueError(f"unknown agent(s) {unknown}; agents are {self.possible_agents}")
        finished = [a for a in actions if a not in self.agents]
        if finished:
            raise ValueError(
                f"action for agent(s) {finished} that are not live; live agents are {self.agents}"
            )
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(
                f"no action for live agent(s) {missing}: every live agent acts each step"
            )
        v = np.zeros((self.n_robots, 2))
        for agent, action in actions.items():
            raw = np.asarray(action)
            if raw.dtype.kind not in "iuf":  # no numeric strings, booleans, complex numbers
                raise ValueError(
                    f"action of {agent} must be two numbers (vx, vy as fractions of "
                    f"max_speed; real, not text, booleans or complex), got {action!r}"
                )
            a = raw.astype(np.float64)
            if a.shape != (2,):
                raise ValueError(
                    f"action of {agent} must have shape (2,) (vx, vy as fractions "
                    f"of max_speed), got shape {a.shape}"
                )
            v[self._index[agent]] = a
        return v

    def _fail_robots(self, velocities: NDArray[np.float64]) -> NDArray[np.bool_] | None:
        """Robots failing at this step (m,) bool, None if none does; every failed robot (this
        step's and earlier ones) brakes: its entry of ``velocities`` is set to zero."""
        if not self._failures.active:
            return None
        failed = self._failures.due(self.sim_time, self.alive, self._rng)
        any_failed = bool(failed.any())
        if any_failed and self._first_failure is None:
            self._first_failure = self.sim_time
        self.alive &= ~failed
        velocities[~self.alive] = 0.0
        return failed if any_failed else None

    def _sense(self) -> None:
        # one draw per robot, in robot order: the same stream as a sensor.sample call per robot
        self._readings, self._detections = self.sensor.sample_many(
            self.world.positions, self.target.position, self._rng.random(self.n_robots)
        )
        if self._failures.active:  # a failed robot reads nothing (its draw keeps the stream)
            self._readings &= self.alive
            self._detections &= self.alive
        self._n_detections = int(np.count_nonzero(self._detections))
        if self._first_detection is None and self._n_detections:
            self._first_detection = self.sim_time + self.dt

    def _summarise(self) -> BeliefSummary:
        """The beliefs' summaries of this step (see :class:`BeliefSummary`)."""
        cell = self.config.reward.entropy_cell
        mass, entropy = self.belief.summaries(cell)
        if self._beliefs.shared:
            return BeliefSummary(mass, entropy, (mass,) * self.n_robots, (entropy,) * self.n_robots)
        same = zip(self._beliefs.same_as_oracle(), self.beliefs, strict=True)
        robot_mass, robot_entropy = zip(  # a filter known to be the oracle's: its values
            *[(mass, entropy) if s else pf.summaries(cell) for s, pf in same],
            strict=True,
        )
        return BeliefSummary(mass, entropy, robot_mass, robot_entropy)

    def _reward(
        self, before: BeliefSummary, now: BeliefSummary, contacts: tuple[int, int]
    ) -> list[float]:
        """m rewards of the step from ``before`` to ``now``: the belief terms from each
        robot's own belief, the rest (``contacts``: robot-robot, robot-wall events) the team's."""
        w = self.config.reward
        found = w.detection * float(self._n_detections)
        hit = w.collision * float(contacts[0] + contacts[1])
        waited = w.time * self.dt
        return [
            w.entropy * (h0 - h1) + w.accessible_mass * (m0 - m1) + found - hit - waited
            for h0, h1, m0, m1 in zip(
                before.robot_entropy,
                now.robot_entropy,
                before.robot_mass,
                now.robot_mass,
                strict=True,
            )
        ]

    def _is_terminated(self, now: BeliefSummary) -> bool:
        """Whether the episode's task is done: the accessible region cleared (``clear``), a
        true detection (``find``); never in ``track``."""
        mode = self.config.episode.mode
        if mode == "clear":
            return bool(now.accessible_mass < self.config.episode.clear_threshold)
        if mode == "find":
            return self._n_detections > 0
        return False

    def _record_completions(self, now: BeliefSummary, terminated: bool) -> None:
        """The team's completion time (at termination) and each live robot's (its own belief
        cleared), the first time each happens."""
        if terminated and self._completion is None:
            self._completion = self.sim_time
        threshold = self.config.episode.clear_threshold
        if min(now.robot_mass) >= threshold:
            return
        alive = self.alive.tolist()
        for i, mass in enumerate(now.robot_mass):
            if mass < threshold and alive[i] and self._robot_completion[i] is None:
                self._robot_completion[i] = self.sim_time

    def _track(self) -> None:
        if self._first_detection is not None:
            self._tracking_errors.append(
                float(np.hypot(*(self.belief.mean() - self.target.position)))
            )

    def _observe(self) -> dict[AgentID, ObsType]:
        obs, self._shared_raster, states = self._obs_builder.build(
            self.world.positions,
            self.world.velocities,
            self.world.headings,
            self._readings,
            min(self.sim_time / self.max_time, 1.0),
            self.belief.positions,
            self.belief.weights,
        )
        if not self._beliefs.shared:  # each robot sees its own belief (state() the oracle's)
            same = self._beliefs.same_as_oracle()  # those already hold the oracle's raster
            for o, pf, s in zip(obs, self.beliefs, same, strict=True):
                if not s:
                    o["belief"][0] = self._obs_builder.density(pf.positions, pf.weights)
        self._state_vectors = states.copy()  # the observations' rows may be changed by users
        self._global_state = None  # built on demand by state()
        return {a: obs[self._index[a]] for a in self.agents}

    def _infos(self, rr: list[int], rw: list[int]) -> dict[AgentID, dict[str, Any]]:
        """Every live robot's info from this step's contact events per robot ``rr`` and ``rw``:
        the same keys at every step, each a bool, an int or a float."""
        readings, detections = self._readings.tolist(), self._detections.tolist()
        summary, filters = self._summary, self.beliefs
        return {
            a: {
                "reading": readings[i],
                "detected": detections[i],
                "collisions_robot_robot": rr[i],
                "collisions_robot_wall": rw[i],
                "entropy": summary.robot_entropy[i],
                "accessible_mass": summary.robot_mass[i],
                "pf_collapse": PF_COLLAPSE[filters[i].last_collapse],
                **self._beliefs.agent_info(i),
            }
            for a, i in ((a, self._index[a]) for a in self.agents)
        }

    def episode_metrics(self) -> dict[str, Any]:
        """Metrics of the episode so far (DESIGN.md "Metrics"; policy metrics are added later).

        Times that did not happen (no completion, no detection) are ``None``, not NaN, so infos
        compare equal between identical episodes (PettingZoo's seed tests) and serialise to JSON.
        """
        return {
            "completion_time_s": self._completion,
            "first_detection_time_s": self._first_detection,
            "collisions_robot_robot": self._collisions[0],
            "collisions_robot_wall": self._collisions[1],
            "steps": self.steps,
            "sim_time_s": self.sim_time,
            "final_entropy": self._summary.entropy,
            "final_accessible_mass": self._summary.accessible_mass,
            "tracking_error_m": (
                float(np.mean(self._tracking_errors)) if self._tracking_errors else None
            ),
            "pf_collapses": self.belief.n_collapses,
            **self._network_metrics(),
        }

    def _network_metrics(self) -> dict[str, Any]:
        """Metrics of the belief mode and of robot failures (empty for the paper's setting)."""
        out: dict[str, Any] = dict(self._beliefs.metrics())
        if not self._beliefs.shared:
            for i, t in enumerate(self._robot_completion):
                out[f"robot{i}_completion_time_s"] = t
        if self._failures.active:
            out["robots_failed"] = int((~self.alive).sum())
            out["first_failure_s"] = self._first_failure
            out["completion_after_failure_s"] = (
                self._completion - self._first_failure
                if self._completion is not None and self._first_failure is not None
                else None
            )
        return out

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None  # pygame surfaces do not pickle; redrawn on demand
        return state


@functools.lru_cache(maxsize=16)
def _floorplan_from_json(map_json: str) -> FloorPlan:
    return FloorPlan(MapConfig.model_validate_json(map_json))


def _floorplan(config: ScenarioConfig) -> FloorPlan:
    """Floor plans are immutable and costly to rasterise: envs with the same map share one."""
    return _floorplan_from_json(config.map.model_dump_json())
