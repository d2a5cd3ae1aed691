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
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from pettingzoo import ParallelEnv

from acp_env.backend import env_kernels
from acp_env.belief import ParticleFilter
from acp_env.config import MapConfig, ScenarioConfig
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

    **Reward** (one team reward, the same for every robot), per step:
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
    0 none, 1 the particles were redrawn, 2 the update was skipped).

    **Episode metrics** (see DESIGN.md, "Metrics"; ``None`` for a time that did not happen) are
    not in the infos: :meth:`episode_metrics` gives the episode so far (after the last step: the
    finished one), and :attr:`last_episode_metrics` keeps the last finished episode's through
    ``reset`` (for wrappers that reset on their own, e.g. vector envs). ``info["episode"]`` is left
    to Gymnasium's ``RecordEpisodeStatistics`` and SB3's ``Monitor``.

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

    def observation_space(self, agent: AgentID) -> spaces.Space:
        return self.observation_spaces[agent]

    def action_space(self, agent: AgentID) -> spaces.Space:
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
        infos = {
            a: self._agent_info(
                i, np.zeros(self.n_robots, np.int64), np.zeros(self.n_robots, np.int64)
            )
            for i, a in enumerate(self.agents)
        }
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
        rr, rw = self.world.step(velocities)
        self.target.step(self.dt, self._rng)
        self._sense()
        self.belief.step(self.robot_positions, self._readings, self.sensor, self._rng)
        self.sim_time += self.dt
        self.steps += 1
        reward = self._reward(rr, rw)
        terminated = self._is_terminated()
        truncated = not terminated and self.steps >= self.max_steps
        self._track()
        self._collisions += np.array([rr.sum() // 2, rw.sum()])
        self._wall_time += time.perf_counter() - t0
        obs = self._observe()
        infos = {a: self._agent_info(i, rr, rw) for i, a in enumerate(self.agents)}
        if terminated or truncated:
            self.last_episode_metrics = self.episode_metrics()
        agents = self.agents
        rewards = dict.fromkeys(agents, reward)
        terminations = dict.fromkeys(agents, terminated)
        truncations = dict.fromkeys(agents, truncated)
        if terminated or truncated:
            self.agents = []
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
        return self._renderer.draw()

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
        self.belief = ParticleFilter(
            self.floorplan,
            cfg.filter.n_particles,
            cfg.filter.sigma,
            rng,
            cfg.filter.resample,
            cfg.filter.ess_threshold,
        )
        self.sim_time = 0.0  # [s]
        self.steps = 0
        self._readings = np.zeros(self.n_robots, dtype=bool)
        self._detections = np.zeros(self.n_robots, dtype=bool)
        self._collisions = np.zeros(2, dtype=np.int64)  # robot-robot, robot-wall events
        self._first_detection: float | None = None
        self._completion: float | None = None
        self._tracking_errors: list[float] = []
        self._wall_time = 0.0
        self._accessible_mass = self.belief.accessible_mass()
        self._entropy = self.belief.spatial_entropy(cfg.reward.entropy_cell)
        self.annotations = {}

    def _velocities(self, actions: Mapping[AgentID, Any]) -> NDArray[np.float64]:
        v = self._all_actions(actions)
        if v is None:
            v = self._checked_actions(actions)
        kernels = env_kernels()
        if kernels is not None:
            finite, scaled = kernels.velocities(v, float(self.config.robots.max_speed))
            if finite:
                return scaled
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

    def _sense(self) -> None:
        # one draw per robot, in robot order: the same stream as a sensor.sample call per robot
        self._readings, self._detections = self.sensor.sample_many(
            self.world.positions, self.target.position, self._rng.random(self.n_robots)
        )
        if self._detections.any() and self._first_detection is None:
            self._first_detection = self.sim_time + self.dt

    def _reward(self, rr: NDArray[np.int64], rw: NDArray[np.int64]) -> float:
        w = self.config.reward
        mass = self.belief.accessible_mass()
        entropy = self.belief.spatial_entropy(w.entropy_cell)
        reward = (
            w.entropy * (self._entropy - entropy)
            + w.accessible_mass * (self._accessible_mass - mass)
            + w.detection * float(self._detections.sum())
            - w.collision * float(rr.sum() // 2 + rw.sum())
            - w.time * self.dt
        )
        self._entropy, self._accessible_mass = entropy, mass
        return float(reward)

    def _is_terminated(self) -> bool:
        mode = self.config.episode.mode
        if mode == "clear":
            done = self._accessible_mass < self.config.episode.clear_threshold
            if done and self._completion is None:
                self._completion = self.sim_time
            return bool(done)
        if mode == "find":
            done = bool(self._detections.any())
            if done and self._completion is None:
                self._completion = self.sim_time
            return done
        return False

    def _track(self) -> None:
        if self._first_detection is not None:
            self._tracking_errors.append(
                float(np.hypot(*(self.belief.mean() - self.target.position)))
            )

    def _observe(self) -> dict[AgentID, ObsType]:
        obs, self._shared_raster = self._obs_builder.build(
            self.world.positions,
            self.world.velocities,
            self.world.headings,
            self._readings,
            min(self.sim_time / self.max_time, 1.0),
            self.belief.positions,
            self.belief.weights,
        )
        self._state_vectors = np.stack([o["state"] for o in obs])
        self._global_state = None  # built on demand by state()
        return {a: obs[self._index[a]] for a in self.agents}

    def _agent_info(self, i: int, rr: NDArray[np.int64], rw: NDArray[np.int64]) -> dict[str, Any]:
        """Robot i's info: the same keys at every step, each a bool, an int or a float."""
        return {
            "reading": bool(self._readings[i]),
            "detected": bool(self._detections[i]),
            "collisions_robot_robot": int(rr[i]),
            "collisions_robot_wall": int(rw[i]),
            "entropy": float(self._entropy),
            "accessible_mass": float(self._accessible_mass),
            "pf_collapse": PF_COLLAPSE[self.belief.last_collapse],
        }

    def episode_metrics(self) -> dict[str, Any]:
        """Metrics of the episode so far (DESIGN.md "Metrics"; policy metrics are added later).

        Times that did not happen (no completion, no detection) are ``None``, not NaN, so infos
        compare equal between identical episodes (PettingZoo's seed tests) and serialise to JSON.
        """
        return {
            "completion_time_s": self._completion,
            "first_detection_time_s": self._first_detection,
            "collisions_robot_robot": int(self._collisions[0]),
            "collisions_robot_wall": int(self._collisions[1]),
            "steps": self.steps,
            "sim_time_s": self.sim_time,
            "final_entropy": self._entropy,
            "final_accessible_mass": self._accessible_mass,
            "tracking_error_m": (
                float(np.mean(self._tracking_errors)) if self._tracking_errors else None
            ),
            "pf_collapses": self.belief.n_collapses,
        }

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
