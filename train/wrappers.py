"""Wrappers that turn the team env into what a learner needs: mixed teams, an allocation channel,
and a single-agent Gymnasium env.

=====================  ====================================================================
``MixedTeamEnv``       PettingZoo parallel wrapper: any subset of the robots is driven by a
                       scripted policy (``teammates``), the others are this env's agents
``AllocationChannel``  PettingZoo parallel wrapper: ``belief`` gains a fifth channel, the
                       robot's own DWAA-allocated particles (paper III-C), so a learned local
                       planner can be coordinated by the paper's allocator
``SingleRobotEnv``     ``gymnasium.Env``: one robot learns, the others run ``teammates``;
                       registered as ``acp/SingleRobot-v0`` when ``acp_env`` is imported
=====================  ====================================================================

Nothing here imports torch or stable-baselines3: env worker processes import this module.

The env's end-of-episode metrics (``env.unwrapped.episode_metrics()`` in ``acp_env``, whose infos
hold only numbers) are added as ``info["episode_metrics"]`` at the last step by the SB3-facing
layers (:class:`SingleRobotEnv` and the VecEnv adapter); ``info["episode"]`` is left to SB3's
``Monitor`` and ``VecMonitor`` (``{"r", "l", "t"}``), which SB3 reads from any env that sets it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import gymnasium
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from pettingzoo import ParallelEnv
from pettingzoo.utils.wrappers import BaseParallelWrapper

import acp_env
from acp_env.config import ScenarioConfig
from acp_env.observations import ObservationBuilder
from acp_env.policies import Policy, make_policy
from baselines.allocation import allocate, consistent_owners

__all__ = [
    "EPISODE_METRICS_KEY",
    "AllocationChannel",
    "AllocationRaster",
    "MixedTeamEnv",
    "SingleRobotEnv",
    "SpacesWrapper",
    "episode_metrics",
    "make_team_env",
    "with_episode_metrics",
]

EPISODE_METRICS_KEY = "episode_metrics"

AgentID = str
Scenario = str | Path | Mapping[str, Any] | ScenarioConfig
Obs = dict[str, NDArray[np.float32]]


def with_episode_metrics(info: Mapping[str, Any], env: Any, done: bool) -> dict[str, Any]:
    """A copy of ``info``; at the episode's last step (``done``) with ``episode_metrics`` added.

    ``env`` is the team env (any wrapper of ``acp_env``): the metrics are its unwrapped env's
    :meth:`~acp_env.env.ACPParallelEnv.episode_metrics`, read before any reset.
    """
    info = dict(info)
    if done:
        info[EPISODE_METRICS_KEY] = env.unwrapped.episode_metrics()
    return info


def episode_metrics(info: Mapping[str, Any]) -> dict[str, Any] | None:
    """The end-of-episode metrics added to ``info`` by :func:`with_episode_metrics`, or None."""
    value = info.get(EPISODE_METRICS_KEY)
    if isinstance(value, Mapping) and "completion_time_s" in value:
        return dict(value)
    return None


class SpacesWrapper(BaseParallelWrapper):
    """A PettingZoo parallel wrapper whose spaces are its own ``observation_spaces`` and
    ``action_spaces`` dicts (agent -> space), set by the subclass's ``__init__``.

    :class:`pettingzoo.utils.wrappers.BaseParallelWrapper` forwards ``observation_space(agent)``
    and ``action_space(agent)`` to the wrapped env; a wrapper that changes a space (or the set
    of agents) fills the dicts instead, and this class answers from them.
    """

    observation_spaces: dict[AgentID, spaces.Space[Any]]
    action_spaces: dict[AgentID, spaces.Space[Any]]

    def observation_space(self, agent: AgentID) -> spaces.Space[Any]:
        return self.observation_spaces[agent]

    def action_space(self, agent: AgentID) -> spaces.Space[Any]:
        return self.action_spaces[agent]


class MixedTeamEnv(SpacesWrapper):
    """Robots in ``scripted`` are driven by the policy ``teammates``; the others are the agents.

    ``MixedTeamEnv(env, scripted=["robot_1", "robot_2"], teammates="pf_dwaa")`` exposes only the
    learning robots (``possible_agents``, spaces, observations, rewards, infos); at each step the
    scripted robots' actions come from ``teammates`` (any name of
    :func:`acp_env.policies.make_policy`, options in ``teammate_options``), which acts on the
    underlying env's state exactly as it would with a fully scripted team.

    Seeding: ``reset(seed=s)`` seeds the env with ``s`` and the teammate policy with a seed drawn
    from a generator made from ``s``; ``reset()`` continues both.
    """

    def __init__(
        self,
        env: ParallelEnv,
        scripted: Sequence[AgentID] = (),
        teammates: str = "pf_dwaa",
        teammate_options: Mapping[str, Any] | None = None,
    ) -> None:
        super().__init__(env)
        robots = list(env.possible_agents)
        unknown = [a for a in scripted if a not in robots]
        if unknown:
            raise ValueError(f"scripted: unknown robot(s) {unknown}; robots are {robots}")
        chosen = set(scripted)
        self.scripted = [a for a in robots if a in chosen]
        self.learners = [a for a in robots if a not in chosen]
        if not self.learners:
            raise ValueError(
                f"scripted: every robot ({robots}) is scripted; at least one must learn"
            )
        self.teammates = teammates
        self.teammate: Policy | None = (
            make_policy(teammates, env, **dict(teammate_options or {})) if self.scripted else None
        )
        self.possible_agents = list(self.learners)
        self.agents: list[AgentID] = []
        self.observation_spaces = {a: env.observation_space(a) for a in self.learners}
        self.action_spaces = {a: env.action_space(a) for a in self.learners}
        self._seeds = np.random.default_rng()
        self._last_obs: dict[AgentID, Any] = {}
        self._last_infos: dict[AgentID, dict[str, Any]] = {}

    def reset(
        self,
        seed: int | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[dict[AgentID, Any], dict[AgentID, dict[str, Any]]]:
        obs, infos = self.env.reset(seed=seed, options=options)
        if seed is not None:
            self._seeds = np.random.default_rng(seed)
        if self.teammate is not None:
            self.teammate.reset(seed=int(self._seeds.integers(2**31)))
        self._last_obs, self._last_infos = obs, infos
        self.agents = [a for a in self.learners if a in self.env.agents]
        return {a: obs[a] for a in self.agents}, {a: infos[a] for a in self.agents}

    def step(
        self, actions: Mapping[AgentID, Any]
    ) -> tuple[
        dict[AgentID, Any],
        dict[AgentID, float],
        dict[AgentID, bool],
        dict[AgentID, bool],
        dict[AgentID, dict[str, Any]],
    ]:
        scripted = [a for a in actions if a in self.scripted]
        if scripted:
            raise ValueError(
                f"action for scripted robot(s) {scripted}: they are driven by "
                f"'{self.teammates}'; the learning robots are {self.learners}"
            )
        full = dict(actions)
        live = [a for a in self.scripted if a in self.env.agents]
        if live and self.teammate is not None:
            full.update(self.teammate.act({a: self._last_obs[a] for a in live}, self._last_infos))
        obs, rewards, terms, truncs, infos = self.env.step(full)
        self._last_obs, self._last_infos = obs, infos
        self.agents = [a for a in self.learners if a in self.env.agents]
        keep = [a for a in self.learners if a in obs]
        return (
            {a: obs[a] for a in keep},
            {a: rewards[a] for a in keep},
            {a: terms[a] for a in keep},
            {a: truncs[a] for a in keep},
            {a: infos[a] for a in keep},
        )


class AllocationRaster:
    """Adds each robot's DWAA-allocated particles as channel 4 of its ``belief`` raster.

    The channel is the robot's own subset of the shared belief, rasterised like channel 0
    (particle mass per cell over the largest cell mass; all zero when the robot owns no
    particle). The subset is :func:`baselines.allocation.allocate` with the scenario's
    ``p_ini``/``p_end``: the paper's Algorithm 1 for ``variant="paper"``, or the partition of
    :func:`baselines.allocation.consistent_owners` for ``"consistent"`` (the default: 5x
    cheaper, never overlapping). Shared by :class:`AllocationChannel` and the
    SB3 policy, so that training and evaluation build the same observation.
    """

    def __init__(self, env: Any, variant: Literal["paper", "consistent"] = "consistent") -> None:
        if variant not in ("paper", "consistent"):
            raise ValueError(f"allocation variant must be 'paper' or 'consistent', got {variant!r}")
        self.env = env.unwrapped
        cfg = self.env.config
        self.variant = variant
        self.builder = ObservationBuilder(
            self.env.floorplan, cfg.observation.cell, self.env.n_robots, cfg.robots.max_speed
        )
        self.p_ini = np.array(cfg.coordination.p_ini)
        self.p_end = np.array(cfg.coordination.p_end)
        self.index = {a: i for i, a in enumerate(self.env.possible_agents)}

    def space(self, space: spaces.Dict) -> spaces.Dict:
        """The observation space with one more ``belief`` channel."""
        belief = space["belief"]
        assert isinstance(belief, spaces.Box)
        c, h, w = belief.shape
        return spaces.Dict(
            {"belief": spaces.Box(0.0, 1.0, (c + 1, h, w), np.float32), "state": space["state"]}
        )

    def channels(self, agents: Sequence[AgentID]) -> dict[AgentID, NDArray[np.float32]]:
        """(H, W) float32 in [0, 1] per agent: its allocated belief mass per cell, max-normalised.

        ``"consistent"`` computes the team's owners once (a partition, ~0.1 ms for N = 1000);
        ``"paper"`` runs Algorithm 1 per robot as each robot would (~0.7 ms per robot).
        """
        pf = self.env.belief
        m = self.env.n_robots
        out = {}
        if self.variant == "consistent":
            owners = consistent_owners(pf.positions, pf.weights, m, self.p_ini, self.p_end)
            for a in agents:
                mine = owners == self.index[a]
                out[a] = self.builder.density(pf.positions[mine], pf.weights[mine])
        else:
            for a in agents:
                idx = allocate(
                    pf.positions, pf.weights, m, self.index[a], self.p_ini, self.p_end, "paper"
                )
                out[a] = self.builder.density(pf.positions[idx], pf.weights[idx])
        return out

    def add(self, observations: Mapping[AgentID, Obs]) -> dict[AgentID, Obs]:
        """The observations with the allocation channel appended to every ``belief``."""
        extra = self.channels(list(observations))
        return {
            a: {"belief": np.concatenate([o["belief"], extra[a][None]]), "state": o["state"]}
            for a, o in observations.items()
        }


class AllocationChannel(SpacesWrapper):
    """Parallel wrapper: ``belief`` is ``(5, H, W)``, channel 4 from :class:`AllocationRaster`."""

    def __init__(
        self,
        env: ParallelEnv,
        variant: Literal["paper", "consistent"] = "consistent",
    ) -> None:
        super().__init__(env)
        self.raster = AllocationRaster(env, variant)
        self.observation_spaces = {
            a: self.raster.space(env.observation_space(a)) for a in env.possible_agents
        }
        self.action_spaces = {a: env.action_space(a) for a in env.possible_agents}

    def reset(
        self,
        seed: int | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[dict[AgentID, Any], dict[AgentID, dict[str, Any]]]:
        obs, infos = self.env.reset(seed=seed, options=options)
        return self.raster.add(obs), infos

    def step(
        self, actions: Mapping[AgentID, Any]
    ) -> tuple[
        dict[AgentID, Any],
        dict[AgentID, float],
        dict[AgentID, bool],
        dict[AgentID, bool],
        dict[AgentID, dict[str, Any]],
    ]:
        obs, rewards, terms, truncs, infos = self.env.step(dict(actions))
        return self.raster.add(obs), rewards, terms, truncs, infos


def make_team_env(
    scenario: Scenario = "two_rooms",
    scripted: Sequence[AgentID] = (),
    teammates: str = "pf_dwaa",
    teammate_options: Mapping[str, Any] | None = None,
    allocation_channel: bool = False,
    allocation_variant: Literal["paper", "consistent"] = "consistent",
    render_mode: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    macro: Mapping[str, Any] | None = None,
) -> ParallelEnv:
    """The env a learner sees: ``acp_env`` → :class:`MixedTeamEnv` → :class:`AllocationChannel`,
    or ``acp_env`` → :class:`MixedTeamEnv` → :class:`train.macro.MacroActionEnv` (keywords
    ``macro``) for goal actions.

    Each layer is added only when asked for (no scripted robots: no :class:`MixedTeamEnv`).
    """
    env: ParallelEnv = acp_env.parallel_env(
        scenario, render_mode=render_mode, **dict(overrides or {})
    )
    if scripted:
        env = MixedTeamEnv(env, scripted, teammates, teammate_options)
    if macro is not None:
        if allocation_channel:
            raise ValueError(
                "macro actions do not combine with the allocation raster (the goal features "
                "hold the allocation: macro.allocation)"
            )
        from train.macro import MacroActionEnv

        return MacroActionEnv(env, **dict(macro))
    if allocation_channel:
        env = AllocationChannel(env, allocation_variant)
    return env


class SingleRobotEnv(gymnasium.Env[dict[str, NDArray[np.float32]], NDArray[np.float32]]):
    """One robot learns while the others run a scripted policy: train against the DWAA baseline.

    ``SingleRobotEnv("two_rooms", controlled="robot_0", teammates="pf_dwaa")``; also
    ``gymnasium.make("acp/SingleRobot-v0", scenario=..., controlled=..., teammates=...)``.

    **Observation** and **action** are those of the controlled robot in ``acp_search_v0``
    (``Dict(belief=Box(0, 1, (4, H, W)), state=Box(-1, 1, (8,)))`` — five channels with
    ``allocation_channel=True`` — and ``Box(-1, 1, (2,), float32)``); the **reward** is the
    team reward; **termination** and **truncation** are the team's. **Info** is the robot's, with
    the end-of-episode metrics under ``episode_metrics`` (SB3's Monitor owns ``episode``).

    **Macro actions.** With ``macro`` (the :class:`train.macro.MacroActionEnv` keywords, e.g.
    ``{"period_s": 1.0, "cell": 1.2, "candidates": 8}``) the robot instead picks one of its
    ranked goal cells every ``period_s`` (``Discrete(K)``; observation ``Dict(goals=Box(0, 1,
    (K, F)), state=...)``) while the teammates keep acting every env step: one learned robot
    beside PF-DWAA, for any SB3 algorithm.

    **Arguments.** ``scenario`` (name, path, mapping or config), ``controlled`` (the learning
    robot), ``teammates`` and ``teammate_options`` (the scripted policy of the other robots),
    ``allocation_channel`` / ``allocation_variant`` (see :class:`AllocationChannel`),
    ``render_mode``, ``overrides`` (dotted scenario paths), ``macro`` (above).

    **Seeding.** ``reset(seed=s)`` reproduces the episode bit for bit (env and teammates).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}  # noqa: RUF012

    def __init__(
        self,
        scenario: Scenario = "two_rooms",
        controlled: AgentID = "robot_0",
        teammates: str = "pf_dwaa",
        teammate_options: Mapping[str, Any] | None = None,
        allocation_channel: bool = False,
        allocation_variant: Literal["paper", "consistent"] = "consistent",
        render_mode: str | None = None,
        overrides: Mapping[str, Any] | None = None,
        macro: Mapping[str, Any] | None = None,
    ) -> None:
        base = acp_env.parallel_env(scenario, render_mode=render_mode, **dict(overrides or {}))
        if controlled not in base.possible_agents:
            raise ValueError(
                f"controlled: unknown robot {controlled!r}; robots are {base.possible_agents}"
            )
        self.controlled = controlled
        self.render_mode = render_mode
        team: ParallelEnv = MixedTeamEnv(
            base, [a for a in base.possible_agents if a != controlled], teammates, teammate_options
        )
        if macro is not None:
            if allocation_channel:
                raise ValueError(
                    "macro actions do not combine with the allocation raster (the goal "
                    "features hold the allocation: macro allocation)"
                )
            from train.macro import MacroActionEnv

            team = MacroActionEnv(team, **dict(macro))
        elif allocation_channel:
            team = AllocationChannel(team, allocation_variant)
        self.team = team
        self.observation_space = team.observation_space(controlled)
        self.action_space = team.action_space(controlled)

    def reset(
        self,
        *,
        seed: int | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[dict[str, NDArray[np.float32]], dict[str, Any]]:
        super().reset(seed=seed)
        obs, infos = self.team.reset(seed=seed, options=options)
        return obs[self.controlled], dict(infos[self.controlled])

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[dict[str, NDArray[np.float32]], float, bool, bool, dict[str, Any]]:
        obs, rewards, terms, truncs, infos = self.team.step({self.controlled: action})
        a = self.controlled
        done = bool(terms[a] or truncs[a])
        return (
            obs[a],
            float(rewards[a]),
            bool(terms[a]),
            bool(truncs[a]),
            with_episode_metrics(infos[a], self.team, done),
        )

    def render(self) -> NDArray[np.uint8] | None:
        frame: NDArray[np.uint8] | None = self.team.render()
        return frame

    def close(self) -> None:
        self.team.close()
