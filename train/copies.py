"""Env copies stepped in lock-step with batched arrays: the worker-side half of the VecEnv adapter.

:class:`EnvCopies` holds K copies of a team env (built from a picklable :class:`TeamSpec`) and
speaks in slot arrays: slot ``k·m + i`` is learning robot i of copy k. :func:`worker` serves one
:class:`EnvCopies` over a pipe in a worker process, with the observations in
:class:`SharedObservations`. Nothing here imports torch or
stable-baselines3, so a worker process costs what the env costs.

Shapes (n = K·m slots): observations ``{"belief": (n, C, H, W), "state": (n, 8)}`` float32
(``{"goals": (n, K, F), "state": (n, 8)}`` with macro actions); actions ``(n, 2)`` float32
(``(n,)`` goal indices with macro actions); rewards ``(n,)`` float32; dones ``(n,)`` bool;
infos a list of n dicts.
"""

from __future__ import annotations

import math
import signal
import traceback
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from typing import Any, Literal

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from pettingzoo import ParallelEnv

from acp_env.config import ScenarioConfig
from train.wrappers import make_team_env, with_episode_metrics

__all__ = ["EnvCopies", "SharedObservations", "TeamSpec", "worker"]

SlotObs = dict[str, NDArray[np.float32]]


@dataclass(frozen=True)
class TeamSpec:
    """Everything needed to build one env copy, in any process (plain data, picklable).

    ``scenario`` is a validated config (overrides applied); ``scripted`` robots are driven by
    ``teammates``; ``allocation_channel`` adds the DWAA channel (:mod:`train.wrappers`).
    """

    scenario: ScenarioConfig
    scripted: tuple[str, ...] = ()
    teammates: str = "pf_dwaa"
    teammate_options: Mapping[str, Any] = field(default_factory=dict)
    allocation_channel: bool = False
    allocation_variant: Literal["paper", "consistent"] = "consistent"
    render_mode: str | None = None
    macro: Mapping[str, Any] | None = None  # MacroActionEnv keywords (None: velocity actions)

    def make(self) -> ParallelEnv:
        return make_team_env(
            self.scenario,
            self.scripted,
            self.teammates,
            self.teammate_options,
            self.allocation_channel,
            self.allocation_variant,
            self.render_mode,
            macro=self.macro,
        )


class EnvCopies:
    """K copies of a team env; every call takes and returns slot arrays (module docstring)."""

    def __init__(self, spec: TeamSpec, n_copies: int) -> None:
        self.envs = [spec.make() for _ in range(n_copies)]
        self.agents = list(self.envs[0].possible_agents)
        self.n_agents = len(self.agents)
        self.observation_space: spaces.Dict = self.envs[0].observation_space(self.agents[0])
        self.action_space: spaces.Box = self.envs[0].action_space(self.agents[0])

    def spaces(self) -> tuple[spaces.Dict, spaces.Box, int]:
        return self.observation_space, self.action_space, self.n_agents

    def _stack(self, per_copy: Sequence[Mapping[str, SlotObs]]) -> SlotObs:
        return {
            key: np.stack([obs[a][key] for obs in per_copy for a in self.agents])
            for key in self.observation_space.spaces
        }

    def reset(
        self,
        seeds: Sequence[int | None],
        options: Sequence[dict[str, Any]],
    ) -> tuple[SlotObs, list[dict[str, Any]]]:
        """Reset every copy k with ``seeds[k]`` (None: continue its generator), ``options[k]``."""
        observations, infos = [], []
        for env, seed, opts in zip(self.envs, seeds, options, strict=True):
            obs, info = env.reset(seed=seed, options=opts or None)
            observations.append(obs)
            infos += [info[a] for a in self.agents]
        return self._stack(observations), infos

    def step(
        self, actions: NDArray[np.float32]
    ) -> tuple[
        SlotObs,
        NDArray[np.float32],
        NDArray[np.bool_],
        list[dict[str, Any]],
        list[tuple[int, dict[str, Any]]],
    ]:
        """One step of every copy; a finished copy is reset (its generator continues).

        Returns slot observations (the new episode's for reset copies), rewards, dones, infos
        (with ``terminal_observation`` and ``TimeLimit.truncated`` at episode ends), and the
        reset infos as ``(slot, info)`` pairs.
        """
        m = self.n_agents
        observations = []
        rewards = np.zeros(len(self.envs) * m, dtype=np.float32)
        dones = np.zeros(len(self.envs) * m, dtype=bool)
        infos: list[dict[str, Any]] = []
        reset_infos: list[tuple[int, dict[str, Any]]] = []
        for k, env in enumerate(self.envs):
            obs, rew, term, trunc, info = env.step(
                {a: actions[k * m + i] for i, a in enumerate(self.agents)}
            )
            done = [bool(term[a] or trunc[a]) for a in self.agents]
            if any(done) and not all(done):
                raise RuntimeError(
                    f"copy {k}: robots {self.agents} did not finish together; "
                    "the adapter needs team episodes"
                )
            for i, a in enumerate(self.agents):
                rewards[k * m + i] = rew[a]
                slot_info = with_episode_metrics(info[a], env, done[i])
                slot_info["TimeLimit.truncated"] = bool(trunc[a] and not term[a])
                if done[i]:
                    slot_info["terminal_observation"] = obs[a]
                infos.append(slot_info)
            if all(done):
                dones[k * m : (k + 1) * m] = True
                obs, reset_info = env.reset()
                reset_infos += [(k * m + i, reset_info[a]) for i, a in enumerate(self.agents)]
            observations.append(obs)
        return self._stack(observations), rewards, dones, infos, reset_infos

    def get_attr(self, name: str, copies: Sequence[int]) -> list[Any]:
        return [getattr(self.envs[k], name) for k in copies]

    def set_attr(self, name: str, value: Any, copies: Sequence[int]) -> None:
        for k in copies:
            setattr(self.envs[k], name, value)

    def call(
        self, method: str, copies: Sequence[int], args: tuple[Any, ...], kwargs: dict[str, Any]
    ) -> list[Any]:
        return [getattr(self.envs[k], method)(*args, **kwargs) for k in copies]

    def render(self) -> list[Any]:
        return [env.render() for env in self.envs]

    def close(self) -> None:
        for env in self.envs:
            env.close()


class SharedObservations:
    """Slot observation arrays in shared memory: workers write their slots, the main process
    reads all of them, so the ~25 kB rasters per slot never go through a pipe.

    Made in the main process before the workers start and passed to them as a process argument
    (``multiprocessing`` ``RawArray``: no locks, no resource tracker).
    """

    def __init__(self, ctx: Any, space: spaces.Dict, n_slots: int) -> None:
        self.n_slots = n_slots
        self.layout = {
            key: (tuple(box.shape or ()), np.dtype(box.dtype)) for key, box in space.spaces.items()
        }
        self.raw = {
            key: ctx.RawArray("b", n_slots * math.prod(shape) * dtype.itemsize)
            for key, (shape, dtype) in self.layout.items()
        }

    def arrays(self) -> SlotObs:
        """Numpy views of the shared buffers, ``{key: (n_slots, *shape)}``."""
        return {
            key: np.frombuffer(self.raw[key], dtype).reshape(self.n_slots, *shape)
            for key, (shape, dtype) in self.layout.items()
        }


def worker(
    remote: Connection,
    parent: Connection,
    spec: TeamSpec,
    n_copies: int,
    shared: SharedObservations,
    first_slot: int,
) -> None:
    """Serve ``(command, args)`` requests on ``remote`` with one :class:`EnvCopies`.

    ``reset`` and ``step`` write their observations into ``shared`` (slots from ``first_slot``)
    and reply ``None`` in their place. Every reply is ``(ok, result)``; an exception is sent back
    (``ok = False``) instead of killing the worker, so the main process raises it and nothing
    hangs.
    """
    parent.close()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the main process's to handle
    copies = None
    views = shared.arrays()
    while True:
        try:
            command, args = remote.recv()
        except EOFError:  # the main process went away
            break
        try:
            if command == "close":
                if copies is not None:
                    copies.close()
                remote.send((True, None))
                break
            if copies is None:
                copies = EnvCopies(spec, n_copies)
            result: Any = getattr(copies, command)(*args)
            if command in ("reset", "step"):
                obs = result[0]
                for key, view in views.items():
                    view[first_slot : first_slot + len(obs[key])] = obs[key]
                result = (None, *result[1:])
            remote.send((True, result))
        except Exception as exc:  # reported to the main process, which raises it
            try:
                remote.send((False, exc))
            except Exception:  # the exception itself does not pickle
                remote.send((False, RuntimeError(traceback.format_exc())))
    remote.close()
