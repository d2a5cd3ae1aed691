"""A permutation-equivariant candidate scorer for PPO over ranked macro candidates.

The macro observation (:mod:`train.macro`) is a table with one row per candidate goal
(``goals``, and ``goals_extra`` with ``env.macro.extra_features``) plus the robot's ``state``.
SB3's ``CombinedExtractor`` flattens that table, so an MLP has to learn the same thing once per
candidate slot. :class:`CandidateScorerPolicy` instead scores every candidate with **one small
shared network** applied to the candidate's own row, the robot's state broadcast to every row
and a pooled summary of all rows (Deep Sets / pointer-network style)::

    h_j     = enc([row_j, state])                      (shared over j)
    logit_j = head([h_j, pool_k h_k])                  (one logit per candidate)
    value   = vf([pool_k h'_k, state, team])           (h' from the critic's own encoder)

``pool`` is the mean and the maximum over the candidates, taken after sorting each feature over
the candidates, so it does not depend on their order even in floating point: permuting the
candidates permutes the logits exactly and leaves the value unchanged (tested). The logits are
the categorical distribution's, with no further action layer; the head's weights start at an
orthogonal gain of 0.01, so the policy starts near uniform (no ``top_candidate_prior``). With
``policy.critic: central`` the value net also reads the critic-only ``team`` key; the actor never
does (decentralised execution).

Config: ``policy.extractor: scorer`` (``policy.net_arch``: the encoder's layers, shared by the
head and the value net's widths), PPO, ranked candidates (``env.macro.candidates``: K).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import MultiInputActorCriticPolicy
from stable_baselines3.common.preprocessing import get_flattened_obs_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

__all__ = ["CandidateExtractor", "CandidateScorerPolicy", "ScorerNet"]

ROW_KEYS = ("goals", "goals_extra")  # (K, F) tables, one row per candidate
CONTEXT_KEYS = ("state",)  # robot features broadcast to every candidate
CRITIC_KEYS = ("team",)  # critic-only


class CandidateExtractor(BaseFeaturesExtractor):
    """Features ``[rows (K·R) | context (C) | critic (T)]``: the candidate tables side by side
    per row (R = their summed widths), then the robot's state, then the critic-only keys."""

    def __init__(self, observation_space: spaces.Dict) -> None:
        keys = list(observation_space.spaces)
        unknown = [k for k in keys if k not in ROW_KEYS + CONTEXT_KEYS + CRITIC_KEYS]
        if "goals" not in keys or unknown:
            raise ValueError(
                "the candidate scorer needs a macro observation with a 'goals' table (keys "
                f"{list(ROW_KEYS + CONTEXT_KEYS + CRITIC_KEYS)}); got {keys}"
            )
        self.row_keys = [k for k in ROW_KEYS if k in keys]
        shapes = [tuple(observation_space[k].shape or ()) for k in self.row_keys]
        if any(len(s) != 2 or s[0] != shapes[0][0] for s in shapes):
            raise ValueError(f"candidate tables must be (K, F) with one K, got {shapes}")
        self.n_candidates = int(shapes[0][0])
        self.row_dim = sum(int(s[1]) for s in shapes)
        self.context_keys = [k for k in CONTEXT_KEYS if k in keys]
        self.critic_keys = [k for k in CRITIC_KEYS if k in keys]
        dims = {k: get_flattened_obs_dim(observation_space[k]) for k in keys}
        self.context_dim = sum(dims[k] for k in self.context_keys)
        self.critic_dim = sum(dims[k] for k in self.critic_keys)
        width = self.n_candidates * self.row_dim + self.context_dim + self.critic_dim
        super().__init__(observation_space, width)

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        rows = th.cat([observations[k].float() for k in self.row_keys], dim=2)
        flat = self.context_keys + self.critic_keys
        rest = [th.flatten(observations[k].float(), 1) for k in flat]
        return th.cat([th.flatten(rows, 1), *rest], dim=1)


def _mlp(width: int, layers: Sequence[int], activation: type[nn.Module]) -> nn.Sequential:
    modules: list[nn.Module] = []
    for size in layers:
        modules += [nn.Linear(width, size), activation()]
        width = size
    return nn.Sequential(*modules)


def _pool(h: th.Tensor) -> th.Tensor:
    """(B, 2H) mean and max over the candidates of ``h`` (B, K, H), order-independent bit for
    bit (each feature sorted over the candidates before summing)."""
    ordered = h.sort(dim=1).values
    return th.cat([ordered.mean(dim=1), ordered[:, -1]], dim=1)


class ScorerNet(nn.Module):
    """SB3's ``MlpExtractor`` interface: ``latent_pi`` is the (B, K) candidate logits,
    ``latent_vf`` the value net's last layer (module docstring)."""

    def __init__(
        self,
        extractor: CandidateExtractor,
        layers: Sequence[int],
        activation: type[nn.Module],
        central: bool,
    ) -> None:
        super().__init__()
        if not layers:
            raise ValueError("the candidate scorer needs at least one layer (policy.net_arch)")
        self.k, self.r = extractor.n_candidates, extractor.row_dim
        self.c, self.t = extractor.context_dim, extractor.critic_dim if central else 0
        width = int(layers[-1])
        self.encoder = _mlp(self.r + self.c, layers, activation)
        self.head = nn.Linear(3 * width, 1)  # [h_j, mean, max]
        self.critic_encoder = _mlp(self.r + self.c, layers, activation)
        self.value_mlp = _mlp(2 * width + self.c + self.t, layers, activation)
        self.latent_dim_pi = self.k
        self.latent_dim_vf = width

    def _split(self, features: th.Tensor) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        n = self.k * self.r
        rows = features[:, :n].reshape(-1, self.k, self.r)
        context = features[:, n : n + self.c]
        critic = features[:, n + self.c : n + self.c + self.t]
        return rows, context, critic

    def _encode(self, encoder: nn.Module, rows: th.Tensor, context: th.Tensor) -> th.Tensor:
        broadcast = context[:, None, :].expand(-1, self.k, -1)
        out: th.Tensor = encoder(th.cat([rows, broadcast], dim=2))
        return out

    def forward(self, features: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        return self.forward_actor(features), self.forward_critic(features)

    def forward_actor(self, features: th.Tensor) -> th.Tensor:
        rows, context, _ = self._split(features)
        h = self._encode(self.encoder, rows, context)
        pooled = _pool(h)[:, None, :].expand(-1, self.k, -1)
        logits: th.Tensor = self.head(th.cat([h, pooled], dim=2)).squeeze(-1)
        return logits

    def forward_critic(self, features: th.Tensor) -> th.Tensor:
        rows, context, critic = self._split(features)
        h = self._encode(self.critic_encoder, rows, context)
        out: th.Tensor = self.value_mlp(th.cat([_pool(h), context, critic], dim=1))
        return out


class CandidateScorerPolicy(MultiInputActorCriticPolicy):
    """SB3 actor-critic policy whose categorical logits are :class:`ScorerNet`'s candidate
    scores (module docstring). ``central``: the value net reads the critic-only keys."""

    def __init__(self, *args: Any, central: bool = False, **kwargs: Any) -> None:
        self.central = central
        kwargs.setdefault("features_extractor_class", CandidateExtractor)
        kwargs["share_features_extractor"] = True
        super().__init__(*args, **kwargs)

    def _build_mlp_extractor(self) -> None:
        extractor = self.features_extractor
        if not isinstance(extractor, CandidateExtractor):
            raise TypeError("CandidateScorerPolicy needs the CandidateExtractor")
        if self.central and not extractor.critic_dim:
            raise ValueError("a central scorer critic needs the 'team' key (macro.critic_state)")
        net_arch = self.net_arch
        layers = list(net_arch.get("pi", [])) if isinstance(net_arch, dict) else list(net_arch)
        self.mlp_extractor = ScorerNet(  # type: ignore[assignment]
            extractor, layers, self.activation_fn, self.central
        )

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        if not isinstance(self.action_space, spaces.Discrete):
            raise ValueError("the candidate scorer needs a Discrete action space")
        if int(self.action_space.n) != self.mlp_extractor.latent_dim_pi:
            raise ValueError(
                f"the candidate scorer scores {self.mlp_extractor.latent_dim_pi} candidates, "
                f"the action space has {self.action_space.n}"
            )
        self.action_net = nn.Identity()  # the scores are the logits
        head = self.mlp_extractor.head
        assert isinstance(head, nn.Linear)
        nn.init.orthogonal_(head.weight, gain=0.01)  # near-uniform start
        nn.init.zeros_(head.bias)
        self.optimizer = self.optimizer_class(
            self.parameters(),
            lr=lr_schedule(1),  # type: ignore[call-arg]
            **self.optimizer_kwargs,
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data["central"] = self.central
        return data
