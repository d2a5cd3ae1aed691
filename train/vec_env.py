"""Parameter sharing for stable-baselines3: a team env as one SB3 ``VecEnv`` of robot slots.

``SharedPolicyVecEnv(spec, n_copies)`` runs K copies of the team env built from ``spec`` (a
:class:`train.copies.TeamSpec`) and presents their learning robots as ``K·m`` VecEnv slots: slot
``k·m + i`` is robot i of copy k. One SB3 policy acts for every slot (parameter sharing); every
slot receives the team reward. ``SubprocSharedPolicyVecEnv(spec, n_copies, n_workers)`` is the
same with the copies split over worker processes (copies ``[0, K/W)`` in worker 0, ...), to use
more cores: observations come back through shared memory, the rest (rewards, dones, infos)
through pipes. Both give identical results for the same seeds.

Why not SuperSuit (``pettingzoo_env_to_vec_env_v1`` + ``concat_vec_envs_v1``): with SuperSuit
3.11 and SB3 2.9, ``PPO(..., seed=0)`` raises ``AttributeError: 'ConcatVecEnv' object has no
attribute 'seed'``; the vectorised copies all start from the same state unless reseeded by hand;
a worker pool hung after that error; and the final-step info is overwritten by the reset info.
This adapter is small and does what SB3 expects of a ``VecEnv``:

- **Seeding**: SB3's ``seed(s)`` (called by ``PPO(seed=s)``) sets ``_seeds`` so that every slot
  of copy k holds ``s + k``; the next ``reset()`` resets copy k with ``_seeds[k·m]`` and
  ``_options[k·m]``, then forgets them (SB3's contract). Copies are therefore distinct, and a
  run is reproducible bit for bit. Later episodes continue each copy's own generator.
- **Episode ends**: a copy whose team terminated or was truncated is reset at once; its slots'
  infos keep the final step's info plus ``terminal_observation`` and ``TimeLimit.truncated``
  (``truncated and not terminated``: SB3 bootstraps the value there); the reset info goes to
  ``reset_infos``. The final step's info also holds the env's metrics as ``episode_metrics``
  (``info["episode"]`` belongs to SB3's ``VecMonitor``).
- Works under ``VecMonitor``, ``VecNormalize`` (dict observations), ``VecCheckNan`` and with
  ``evaluate_policy``. ``get_attr``/``set_attr``/``env_method`` address slots and act once per
  copy; ``env_is_wrapped`` is False (PettingZoo envs carry no Gymnasium wrappers: use
  ``VecMonitor``); ``get_images`` returns one frame per copy.
"""

from __future__ import annotations

import itertools
import multiprocessing as mp
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

from train.copies import EnvCopies, SharedObservations, TeamSpec, worker

__all__ = ["SharedPolicyVecEnv", "SubprocSharedPolicyVecEnv", "TeamSpec", "WorkerDied"]


class SharedPolicyVecEnv(VecEnv):
    """K env copies in this process; slot ``k·m + i`` is learning robot i of copy k."""

    def __init__(self, spec: TeamSpec, n_copies: int) -> None:
        if n_copies < 1:
            raise ValueError(f"n_copies must be >= 1, got {n_copies}")
        self.team_spec = spec
        self.n_copies = n_copies
        self._start_backend()
        self._actions: np.ndarray | None = None
        super().__init__(n_copies * self.n_agents, self._obs_space, self._act_space)

    # ---------------------------------------------------------------- backend (one chunk here)

    def _start_backend(self) -> None:
        self._copies = EnvCopies(self.team_spec, self.n_copies)
        self._obs_space, self._act_space, self.n_agents = self._copies.spaces()
        self.chunks = [range(self.n_copies)]  # copy indices held by each backend

    def _call(self, command: str, per_chunk: Sequence[tuple[Any, ...]]) -> list[Any]:
        """Run ``command(*args)`` on every chunk's :class:`EnvCopies`, results in chunk order."""
        return [getattr(self._copies, command)(*per_chunk[0])]

    def _observations(self, results: list[Any]) -> dict[str, np.ndarray]:
        """The slot observations of ``reset``/``step`` results (one per chunk)."""
        return _concat([r[0] for r in results])

    # ---------------------------------------------------------------- VecEnv API

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        if seed is None:  # fresh entropy, not the global numpy generator
            seed = int(np.random.SeedSequence().generate_state(1)[0])
        self._seeds = [seed + slot // self.n_agents for slot in range(self.num_envs)]
        return self._seeds

    def reset(self) -> VecEnvObs:
        m = self.n_agents
        args = [
            ([self._seeds[k * m] for k in chunk], [self._options[k * m] for k in chunk])
            for chunk in self.chunks
        ]
        results = self._call("reset", args)
        self.reset_infos = [info for _, infos in results for info in infos]
        self._reset_seeds()
        self._reset_options()
        return self._observations(results)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        m = self.n_agents
        args = [(self._actions[c.start * m : c.stop * m],) for c in self.chunks]
        self._actions = None
        results = self._call("step", args)
        return self._gather(results)

    def _gather(self, results: list[Any]) -> VecEnvStepReturn:
        m = self.n_agents
        infos: list[dict[str, Any]] = []
        for chunk, (_, _, _, chunk_infos, reset_infos) in zip(self.chunks, results, strict=True):
            infos += chunk_infos
            for slot, info in reset_infos:
                self.reset_infos[chunk.start * m + slot] = info
        return (
            self._observations(results),
            np.concatenate([r[1] for r in results]),
            np.concatenate([r[2] for r in results]),
            infos,
        )

    def close(self) -> None:
        self._call("close", [() for _ in self.chunks])

    def _per_chunk(self, indices: VecEnvIndices) -> tuple[list[int], list[list[int]]]:
        """Slots of ``indices`` and, per chunk, the distinct local copy indices they touch."""
        slots = list(self._get_indices(indices))
        copies = sorted({s // self.n_agents for s in slots})
        return slots, [[k - c.start for k in copies if k in c] for c in self.chunks]

    def _per_slot(
        self,
        slots: list[int],
        per_chunk: list[list[int]],
        results: list[list[Any]],
    ) -> list[Any]:
        value = {
            c.start + k: v
            for c, ks, vs in zip(self.chunks, per_chunk, results, strict=True)
            for k, v in zip(ks, vs, strict=True)
        }
        return [value[s // self.n_agents] for s in slots]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        slots, per_chunk = self._per_chunk(indices)
        results = self._call("get_attr", [(attr_name, ks) for ks in per_chunk])
        return self._per_slot(slots, per_chunk, results)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        _, per_chunk = self._per_chunk(indices)
        self._call("set_attr", [(attr_name, value, ks) for ks in per_chunk])

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        slots, per_chunk = self._per_chunk(indices)
        results = self._call(
            "call", [(method_name, ks, method_args, method_kwargs) for ks in per_chunk]
        )
        return self._per_slot(slots, per_chunk, results)

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [
            frame for frames in self._call("render", [() for _ in self.chunks]) for frame in frames
        ]


class SubprocSharedPolicyVecEnv(SharedPolicyVecEnv):
    """:class:`SharedPolicyVecEnv` with the copies split over ``n_workers`` worker processes.

    ``start_method`` defaults to ``"forkserver"`` (as SB3's ``SubprocVecEnv``): safe with torch
    threads in the main process. A worker's exception is raised in the main process.
    """

    def __init__(
        self, spec: TeamSpec, n_copies: int, n_workers: int = 2, start_method: str | None = None
    ) -> None:
        if not 1 <= n_workers <= n_copies:
            raise ValueError(f"n_workers must be in [1, n_copies = {n_copies}], got {n_workers}")
        self.n_workers = n_workers
        self.start_method = start_method or (
            "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
        )
        self._pending = False
        self.closed = False
        super().__init__(spec, n_copies)

    def _start_backend(self) -> None:
        probe = EnvCopies(self.team_spec, 1)  # the spaces, to size the shared buffers
        self._obs_space, self._act_space, self.n_agents = probe.spaces()
        probe.close()
        ctx = mp.get_context(self.start_method)
        self._shared = SharedObservations(ctx, self._obs_space, self.n_copies * self.n_agents)
        self._views = self._shared.arrays()
        sizes = [len(part) for part in np.array_split(np.arange(self.n_copies), self.n_workers)]
        starts = np.cumsum([0, *sizes])
        self.chunks = [range(int(a), int(b)) for a, b in itertools.pairwise(starts)]
        self._remotes, self._processes = [], []
        for chunk in self.chunks:
            remote, child = ctx.Pipe()
            args = (
                child,
                remote,
                self.team_spec,
                len(chunk),
                self._shared,
                chunk.start * self.n_agents,
            )
            proc = ctx.Process(target=worker, args=args, daemon=True)  # type: ignore[attr-defined]
            proc.start()
            child.close()
            self._remotes.append(remote)
            self._processes.append(proc)

    def _observations(self, results: list[Any]) -> dict[str, np.ndarray]:
        # a copy: SB3 keeps the previous observation while the workers write the next one
        return {key: view.copy() for key, view in self._views.items()}

    def _died(self, k: int) -> WorkerDied:
        self._processes[k].join(timeout=1)
        code = self._processes[k].exitcode
        return WorkerDied(
            f"env worker process {k} exited (exit code {code}) before replying; its error, "
            "if any, is printed above"
        )

    def _send(self, command: str, per_chunk: Sequence[tuple[Any, ...]]) -> None:
        for k, (remote, args) in enumerate(zip(self._remotes, per_chunk, strict=True)):
            try:
                remote.send((command, args))
            except (BrokenPipeError, ConnectionError, EOFError):
                raise self._died(k) from None

    def _receive(self) -> list[Any]:
        replies = []
        for k, remote in enumerate(self._remotes):
            try:
                replies.append(remote.recv())
            except (EOFError, ConnectionError):
                raise self._died(k) from None
        for ok, result in replies:
            if not ok:
                raise result
        return [result for _, result in replies]

    def _call(self, command: str, per_chunk: Sequence[tuple[Any, ...]]) -> list[Any]:
        self._send(command, per_chunk)
        return self._receive()

    def step_async(self, actions: np.ndarray) -> None:
        m = self.n_agents
        actions = np.asarray(actions)
        self._send("step", [(actions[c.start * m : c.stop * m],) for c in self.chunks])
        self._pending = True

    def step_wait(self) -> VecEnvStepReturn:
        if not self._pending:
            raise RuntimeError("step_wait() without step_async()")
        self._pending = False
        return self._gather(self._receive())

    def close(self) -> None:
        """Stop the workers; also after a worker failed or the user pressed Ctrl-C."""
        if self.closed:
            return
        self.closed = True
        for remote in self._remotes:
            try:
                if self._pending:
                    remote.recv()
                remote.send(("close", ()))
                remote.recv()
            except (OSError, EOFError):  # the worker is gone already
                pass
        for proc in self._processes:
            proc.join(timeout=10)
            if proc.is_alive():
                proc.terminate()


class WorkerDied(RuntimeError):
    """An env worker process of :class:`SubprocSharedPolicyVecEnv` is gone (killed, crashed)."""


def _concat(parts: Iterable[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    parts = list(parts)
    if len(parts) == 1:
        return parts[0]
    return {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}
