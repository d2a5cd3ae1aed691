"""A centralised critic for SB3's PPO (MAPPO-style): a shared actor on each robot's own
observation, a value function that also reads the team's situation.

With ``env.macro.critic_state: true`` the macro observation carries a ``team`` key
(:class:`train.macro.MacroController`, "Critic input"); ``policy.critic: central`` then builds
:class:`CentralCriticPolicy`: :class:`SplitExtractor` flattens the actor's keys (``goals``,
``state``) and the critic-only keys (``team``) side by side, and :class:`SplitMlpExtractor`
feeds the policy network the actor's part only and the value network all of it. The action a
robot takes therefore depends on its own observation alone (decentralised execution: the
``team`` key changes the value estimate, never the action distribution; tested), while the
advantages PPO learns from come from a critic that sees how much belief is left and where every
robot is.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import MultiInputActorCriticPolicy
from stable_baselines3.common.preprocessing import get_flattened_obs_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, CombinedExtractor
from torch import nn

__all__ = ["CRITIC_KEYS", "CentralCriticPolicy", "SplitExtractor", "SplitMlpExtractor"]

CRITIC_KEYS = ("team",)


class SplitExtractor(BaseFeaturesExtractor):
    """Features ``[actor part | critic part]``: SB3's ``CombinedExtractor`` over every key but
    ``critic_keys``, then those keys flattened. ``actor_dim`` is the width of the first part."""

    def __init__(
        self, observation_space: spaces.Dict, critic_keys: Sequence[str] = CRITIC_KEYS
    ) -> None:
        keys = [k for k in observation_space.spaces if k in critic_keys]
        if not keys:
            raise ValueError(
                f"a centralised critic needs a critic-only observation key of {list(critic_keys)}"
                f" (env.macro.critic_state: true); the observation has "
                f"{list(observation_space.spaces)}"
            )
        actor_space = spaces.Dict(
            {k: s for k, s in observation_space.spaces.items() if k not in keys}
        )
        actor = CombinedExtractor(actor_space)
        critic_dim = sum(get_flattened_obs_dim(observation_space[k]) for k in keys)
        super().__init__(observation_space, actor.features_dim + critic_dim)
        self.actor = actor
        self.actor_keys = list(actor_space.spaces)
        self.critic_keys = keys
        self.actor_dim = actor.features_dim

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        mine = self.actor({k: observations[k] for k in self.actor_keys})
        team = [th.flatten(observations[k], start_dim=1) for k in self.critic_keys]
        return th.cat([mine, *team], dim=1)


def _mlp(width: int, layers: Sequence[int], activation: type[nn.Module]) -> nn.Sequential:
    modules: list[nn.Module] = []
    for size in layers:
        modules += [nn.Linear(width, size), activation()]
        width = size
    return nn.Sequential(*modules)


class SplitMlpExtractor(nn.Module):
    """SB3's ``MlpExtractor`` interface: the policy net reads the first ``actor_dim`` features,
    the value net all ``feature_dim`` of them."""

    def __init__(
        self,
        actor_dim: int,
        feature_dim: int,
        net_arch: dict[str, list[int]],
        activation_fn: type[nn.Module],
    ) -> None:
        super().__init__()
        self.actor_dim = actor_dim
        pi, vf = list(net_arch.get("pi", [])), list(net_arch.get("vf", []))
        self.policy_net = _mlp(actor_dim, pi, activation_fn)
        self.value_net = _mlp(feature_dim, vf, activation_fn)
        self.latent_dim_pi = pi[-1] if pi else actor_dim
        self.latent_dim_vf = vf[-1] if vf else feature_dim

    def forward(self, features: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        return self.forward_actor(features), self.forward_critic(features)

    def forward_actor(self, features: th.Tensor) -> th.Tensor:
        out: th.Tensor = self.policy_net(features[:, : self.actor_dim])
        return out

    def forward_critic(self, features: th.Tensor) -> th.Tensor:
        out: th.Tensor = self.value_net(features)
        return out


class CentralCriticPolicy(MultiInputActorCriticPolicy):
    """SB3's ``MultiInputActorCriticPolicy`` with :class:`SplitExtractor` (one, shared) and
    :class:`SplitMlpExtractor`: a shared actor on the robot's own keys, a centralised critic."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("features_extractor_class", SplitExtractor)
        kwargs["share_features_extractor"] = True
        super().__init__(*args, **kwargs)

    def _build_mlp_extractor(self) -> None:
        extractor = self.features_extractor
        if not isinstance(extractor, SplitExtractor):
            raise TypeError("CentralCriticPolicy needs the SplitExtractor")
        net_arch = self.net_arch
        if isinstance(net_arch, list):
            net_arch = {"pi": list(net_arch), "vf": list(net_arch)}
        self.mlp_extractor = SplitMlpExtractor(  # type: ignore[assignment]
            extractor.actor_dim, self.features_dim, net_arch, self.activation_fn
        )
