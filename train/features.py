"""``BeliefCNN``: the default feature extractor for the ``{"belief", "state"}`` observation.

SB3's ``MultiInputPolicy`` with its ``CombinedExtractor`` sends image-like boxes through
``NatureCNN``, which needs images of at least 36x36 (and uint8); the two_rooms raster is 18x86
float32. So: two 3x3 convolutions with stride 2 over the belief raster, adaptive average pooling
to a fixed ``pool`` grid (the same network runs on any map size), a linear layer, and a small
MLP on the state vector; the two are concatenated.

Speed (this network is most of a PPO update's cost on CPU, and the update half of the training
time): the raster is fed in channels-last memory format, about 30 % faster than NCHW on one
core here. PPO on two_rooms (2 epochs, batch 1024, in-process, one thread) measured 2,800-3,200
agent-steps/s with the default (6, 12) channels and 64-wide belief branch, ~2,850 with (8, 16)
and 128, ~3,450 with (4, 8) and 64. Torch should run on one thread for these tiny batches: a
second OpenMP thread competing with other processes for a core was up to 100x slower here
(``train.trainer`` and ``train.policy`` set it for their duration only).

Shapes: ``belief`` (B, C, H, W) float32 in [0, 1] (C = 4, or 5 with the allocation channel);
``state`` (B, 8) float32 in [-1, 1]; output (B, features_dim + state_features).
"""

from __future__ import annotations

import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

__all__ = ["BeliefCNN"]


class BeliefCNN(BaseFeaturesExtractor):
    """Conv(3x3, s2) → ReLU → Conv(3x3, s2) → ReLU → AdaptiveAvgPool(pool) → Linear → ReLU,
    concatenated with Linear(state) → ReLU.

    Args:
        observation_space: ``Dict(belief=Box(C, H, W), state=Box(S,))``.
        channels: output channels of the two convolutions.
        pool: (rows, cols) of the pooled grid.
        features_dim: width of the belief branch's linear layer.
        state_features: width of the state branch.
    """

    def __init__(
        self,
        observation_space: spaces.Dict,
        channels: tuple[int, int] = (6, 12),
        pool: tuple[int, int] = (4, 8),
        features_dim: int = 64,
        state_features: int = 32,
    ) -> None:
        belief, state = observation_space["belief"], observation_space["state"]
        if not (
            isinstance(belief, spaces.Box)
            and len(belief.shape) == 3
            and isinstance(state, spaces.Box)
            and len(state.shape) == 1
        ):
            raise ValueError(
                f"BeliefCNN needs Dict(belief=Box(C, H, W), state=Box(S,)), got {observation_space}"
            )
        super().__init__(observation_space, features_dim + state_features)
        c1, c2 = channels
        self.belief_net = nn.Sequential(
            nn.Conv2d(belief.shape[0], c1, kernel_size=3, stride=2, padding=1),
            nn.ReLU(),
            nn.Conv2d(c1, c2, kernel_size=3, stride=2, padding=1),
            nn.ReLU(),
            nn.AdaptiveAvgPool2d(pool),
            nn.Flatten(),
            nn.Linear(c2 * pool[0] * pool[1], features_dim),
            nn.ReLU(),
        )
        self.state_net = nn.Sequential(nn.Linear(state.shape[0], state_features), nn.ReLU())

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        belief = observations["belief"].contiguous(memory_format=th.channels_last)
        return th.cat([self.belief_net(belief), self.state_net(observations["state"])], dim=1)
