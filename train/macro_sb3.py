"""An SB3 model trained on :class:`train.macro.MacroActionEnv` as an ``acp_env`` policy.

``make_sb3_policy`` (the ``sb3`` evaluation method) hands a model folder whose ``policy.json``
has a ``macro`` block to :func:`make_macro_sb3_policy`: the robots then act through
:class:`train.macro.MacroPolicy`, which builds the goal observation every macro period exactly
as the training wrapper did and routes each robot to the goal the model chose.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import torch as th
from numpy.typing import NDArray

from train.macro import MacroPolicy

__all__ = ["ModelChooser", "make_macro_sb3_policy"]

MACRO_KEYS = (
    "period_s",
    "cell",
    "candidates",
    "allocation",
    "distance_scale",
    "critic_state",
    "extra_features",
)


class ModelChooser:
    """Candidate indices from an SB3 model with a ``Discrete`` action space.

    ``deterministic``: the most probable candidate (the "mean action" of a categorical policy);
    otherwise a sample from the model's categorical distribution drawn with this chooser's own
    generator (seeded by ``seed`` and by ``reset(seed)``; SB3's ``predict`` would use torch's
    global one). ``normalizer``: an SB3 ``VecNormalize`` whose observation statistics apply.
    """

    def __init__(
        self,
        model: Any,
        deterministic: bool = True,
        seed: int | None = None,
        normalizer: Any = None,
        torch_threads: int | None = 1,
    ) -> None:
        self.model = model
        self.deterministic = deterministic
        self.normalizer = normalizer
        self.torch_threads = torch_threads
        self._rng = np.random.default_rng(seed)
        self.top_probabilities: list[float] = []  # P(candidate 0) of every robot decision

    def reset(self, seed: int | None = None) -> None:
        self.top_probabilities = []
        if seed is not None:
            self._rng = np.random.default_rng(seed)

    def probabilities(self, batch: dict[str, NDArray[np.float32]]) -> NDArray[np.float64]:
        """(n, K) the model's probability of each candidate for each robot of ``batch``."""
        if self.normalizer is not None:
            batch = self.normalizer.normalize_obs(batch)
        policy = self.model.policy
        previous = th.get_num_threads()
        if self.torch_threads is not None:
            th.set_num_threads(self.torch_threads)
        try:
            obs, _ = policy.obs_to_tensor(batch)
            with th.no_grad():
                probs = policy.get_distribution(obs).distribution.probs
        finally:
            th.set_num_threads(previous)
        return np.asarray(probs.cpu().numpy(), dtype=np.float64)

    def __call__(self, batch: dict[str, NDArray[np.float32]]) -> NDArray[np.int64]:
        probs = self.probabilities(batch)
        self.top_probabilities.extend(probs[:, 0].tolist())
        if self.deterministic:
            best: NDArray[np.int64] = np.argmax(probs, axis=1)
            return best
        cdf = np.cumsum(probs, axis=1)
        u = self._rng.random((len(probs), 1)) * cdf[:, -1:]
        drawn: NDArray[np.int64] = np.minimum((u > cdf).sum(axis=1), probs.shape[1] - 1)
        return drawn


def make_macro_sb3_policy(
    env: Any,
    model: Any,
    macro: Mapping[str, Any],
    *,
    deterministic: bool = True,
    seed: int | None = None,
    normalizer: Any = None,
    torch_threads: int | None = 1,
    controlled: Sequence[str] | None = None,
    teammates: str = "pf_dwaa",
    teammate_options: Mapping[str, Any] | None = None,
) -> MacroPolicy:
    """The macro policy of ``model`` (loaded SB3) with the ``macro`` settings of its training;
    ``controlled``/``teammates``: the model drives only some robots (:class:`MacroPolicy`)."""
    settings = {k: macro[k] for k in MACRO_KEYS if k in macro}
    policy = MacroPolicy(
        env,
        ModelChooser(model, deterministic, seed, normalizer, torch_threads),
        controlled=controlled,
        teammates=teammates,
        teammate_options=teammate_options,
        seed=seed,
        **settings,
    )
    expected_keys = sorted(model.observation_space.spaces)
    got_keys = sorted(policy.controller.observation_space.spaces)
    if expected_keys != got_keys:
        raise ValueError(
            f"the model reads the observation keys {expected_keys}, the macro settings "
            f"{settings} give {got_keys}"
        )
    expected = tuple(model.observation_space["goals"].shape or ())
    got = tuple(policy.controller.observation_space["goals"].shape or ())
    if expected != got:
        raise ValueError(
            f"the model expects goal observations of shape {expected}, this env gives "
            f"{got}: evaluate on the scenario (map, macro cell) it was trained on"
        )
    return policy
