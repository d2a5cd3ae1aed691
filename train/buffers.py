"""PPO's rollout buffer that hands the belief rasters to the policy channels-last.

:class:`train.features.BeliefCNN` convolves its (C, H, W) rasters in torch's ``channels_last``
memory format (mkldnn's fast layout on the CPU). With SB3's ``DictRolloutBuffer`` every PPO
minibatch of rasters was copied three times before the first convolution: numpy's gather of
the minibatch, ``th.tensor``'s copy of it, and the conversion to ``channels_last`` (a quarter of
the update's time in ``acp bench``'s ``train`` suite). This buffer reorders each (C, H, W) Box
observation to (H, W, C) once per rollout, in the copy SB3 makes anyway, so a gathered
minibatch already is a ``channels_last`` tensor's memory: it is wrapped without a copy, and the
extractor's conversion is a no-op. The next minibatch is gathered in a helper thread while PPO
computes on the current one (numpy's gather and torch's kernels release the GIL; the other core
is idle during the single-threaded update). The values and their layout at the convolution are
the same, and SB3 shuffles at the same point, so training is the same bit for bit.
"""

from __future__ import annotations

from collections.abc import Generator
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import DictRolloutBuffer
from stable_baselines3.common.type_aliases import DictRolloutBufferSamples
from stable_baselines3.common.vec_env import VecNormalize

__all__ = ["ChannelsLastDictRolloutBuffer"]


class ChannelsLastDictRolloutBuffer(DictRolloutBuffer):
    """SB3's ``DictRolloutBuffer`` whose (C, H, W) Box observations are sampled as (N, C, H, W)
    tensors in ``channels_last`` memory format, without a copy after numpy's gather."""

    def reset(self) -> None:
        """SB3's reset, but each image key keeps its two arrays from one rollout to the next:
        the (steps, envs, C, H, W) one that ``add`` fills and the (envs, steps, H, W, C) one
        that ``get`` reorders it into (223 MB each for ``ppo_two_rooms``). Fresh arrays of that
        size are fresh pages from the kernel, and their page faults cost more than the copy.
        They are not zeroed: ``get`` needs a full buffer, so ``add`` writes every row first."""
        super().reset()
        if not hasattr(self, "_kept"):
            self._kept: dict[str, tuple[np.ndarray, np.ndarray]] = {}
            for key, space in self.observation_space.spaces.items():
                if isinstance(space, spaces.Box) and len(space.shape) == 3:
                    rows = self.observations[key]  # SB3's, zeroed: this first rollout's
                    steps, envs, c, h, w = rows.shape
                    self._kept[key] = (rows, np.empty((envs, steps, h, w, c), rows.dtype))
        for key, (rows, _) in self._kept.items():
            self.observations[key] = rows

    def get(  # type: ignore[override]
        self, batch_size: int | None = None
    ) -> Generator[DictRolloutBufferSamples, None, None]:
        """SB3's minibatches, each gathered while the previous one is in use. Before the first,
        each (steps, envs, C, H, W) image array is copied into (envs, steps, H, W, C) order,
        instead of SB3's copy into (envs, steps, C, H, W); SB3's ``swap_and_flatten`` of its
        transposed view is then a view."""
        if not self.generator_ready:
            for key, (rows, by_env) in self._kept.items():
                np.copyto(by_env, rows.transpose(1, 0, 3, 4, 2))
                self.observations[key] = by_env.swapaxes(0, 1)
        samples = super().get(batch_size)
        with ThreadPoolExecutor(1, thread_name_prefix="acp-minibatch") as ahead:
            batch = ahead.submit(next, samples, None)  # SB3's shuffle: here, as without it
            while (current := batch.result()) is not None:
                batch = ahead.submit(next, samples, None)  # gathered while PPO uses current
                yield current

    def _get_samples(  # type: ignore[override]
        self, batch_inds: np.ndarray, env: VecNormalize | None = None
    ) -> DictRolloutBufferSamples:
        """SB3's samples (the fields as ``DictRolloutBuffer._get_samples`` makes them), the
        images as (N, C, H, W) views of their gathered (N, H, W, C) rows."""
        observations = {
            key: (
                th.as_tensor(obs[batch_inds], device=self.device).permute(0, 3, 1, 2)
                if key in self._kept
                else self.to_torch(obs[batch_inds])
            )
            for key, obs in self.observations.items()
        }
        return DictRolloutBufferSamples(
            observations=observations,
            actions=self.to_torch(self.actions[batch_inds].astype(np.float32, copy=False)),
            old_values=self.to_torch(self.values[batch_inds].flatten()),
            old_log_prob=self.to_torch(self.log_probs[batch_inds].flatten()),
            advantages=self.to_torch(self.advantages[batch_inds].flatten()),
            returns=self.to_torch(self.returns[batch_inds].flatten()),
        )
