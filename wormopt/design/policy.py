"""The family policy: per-segment channels (wormopt.env.family.FEATURES) through convolutions along the body, a
masked mean over the problem's own segments as the body's context, one score per segment and a value from the
body's mean. No weight depends on N, and padding changes nothing: absent segments are zeroed after every layer
(exactly what a convolution's zero padding sees at the body's end) and left out of every mean.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import torch as th
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from wormopt.env.family import N_FEATURES
from wormopt.training.segments import SegmentLogits
from wormopt.training.two_rate import TwoRatePolicy


def masked_mean(h: th.Tensor, present: th.Tensor) -> th.Tensor:
    """(B, C, N) over the present segments (B, 1, N) -> (B, C, 1)."""
    return (h * present).sum(dim=2, keepdim=True) / present.sum(dim=2, keepdim=True).clamp(min=1.0)


class FamilyFeatures(BaseFeaturesExtractor):
    """(B, N_FEATURES * n) -> (B, (n + 1) * channels): n segments' features, then the body's masked mean."""

    def __init__(self, observation_space: gym.spaces.Box, channels: int = 16, kernel: int = 5, depth: int = 2) -> None:
        if channels < 1 or depth < 1 or kernel < 1 or kernel % 2 == 0:
            raise ValueError(f"channels={channels}, depth={depth} must be >= 1 and kernel={kernel} odd")
        n = int(observation_space.shape[0]) // N_FEATURES
        super().__init__(observation_space, (n + 1) * channels)
        self.channels = channels
        widths = [N_FEATURES, *[channels] * depth]
        self.convs = nn.ModuleList(nn.Conv1d(a, b, kernel, padding=kernel // 2) for a, b in zip(widths, widths[1:]))
        self.mix = nn.Conv1d(2 * channels, channels, 1)

    def forward(self, observations: th.Tensor) -> th.Tensor:
        x = observations.flatten(1).view(observations.shape[0], N_FEATURES, -1)
        present = x[:, :1]  # FEATURES[0]
        h = x
        for conv in self.convs:
            h = th.tanh(conv(h)) * present
        h = th.tanh(self.mix(th.cat([h, masked_mean(h, present).expand_as(h)], dim=1))) * present
        return th.cat([h, masked_mean(h, present)], dim=2).transpose(1, 2).flatten(1)  # segment-major


class FamilyLogits(SegmentLogits):
    """Scores of the n segments (the last slot, the body's mean, is the critic's)."""

    def forward(self, latent: th.Tensor) -> th.Tensor:
        return self.score(latent.view(latent.shape[0], -1, self.channels)[:, :-1]).squeeze(-1)


class FamilyValue(nn.Module):
    """The value from the body's masked mean (the last slot)."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.channels = channels
        self.net = nn.Sequential(nn.Linear(channels, channels), nn.Tanh(), nn.Linear(channels, 1))

    def forward(self, latent: th.Tensor) -> th.Tensor:
        return self.net(latent.view(latent.shape[0], -1, self.channels)[:, -1])


class FamilyPolicy(TwoRatePolicy):
    """:class:`TwoRatePolicy` with :class:`FamilyFeatures` as the whole trunk and per-segment heads."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("features_extractor_class", FamilyFeatures)
        kwargs["net_arch"] = {"pi": [], "vf": []}
        super().__init__(*args, **kwargs)

    def _build_heads(self) -> None:
        assert isinstance(self.features_extractor, FamilyFeatures)
        channels = self.features_extractor.channels
        self.action_net = FamilyLogits(channels)
        self.value_net = FamilyValue(channels)  # type: ignore[assignment]  # SB3 annotates it nn.Linear


def logits(policy: FamilyPolicy, observations: th.Tensor, masks: th.Tensor, grad: bool = False) -> th.Tensor:
    """Masked logits (B, n) for observations of any n (SB3's distribution is sized for the n it was built
    with; this path is not): disallowed segments get -inf. ``grad``: keep the graph (a fine-tune's step)."""
    with th.set_grad_enabled(grad):
        features = policy.extract_features(observations, policy.pi_features_extractor)
        assert isinstance(features, th.Tensor)  # one extractor shared by actor and critic
        scores = policy.action_net(policy.mlp_extractor.forward_actor(features))
    return scores.masked_fill(~masks, -th.inf)
