"""A placement policy over segment features: the same weights for any number of segments N.

The flat policy (:mod:`wormopt.training.two_rate`) maps the (2N+1,) observation through dense layers, so
its weights only fit one N. Here each segment j gets features (picked, masked, may follow the last pick,
position j / (N - 1), picks left / 10, picks left / free segments left); 1-D convolutions along the body
mix neighbours (a wave's phase only depends on the distance between segments), a mean over segments
gives the body's context, and one per-segment linear head scores every segment: logits (B, N). The
critic reads the mean over segments. Nothing in it has a size that depends on N, so a policy trained at
N = 11 can start a run at N = 20 (``ppo.init_from``).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import torch as th
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from wormopt.env.family import PICKS_SCALE  # one scale of picks left for both segment policies
from wormopt.training.two_rate import TwoRatePolicy

N_FEATURES = 6  # per segment, see the module docstring


def segment_inputs(observations: th.Tensor) -> th.Tensor:
    """Placement observations (B, 2N+1) -> per-segment features (B, N_FEATURES, N)."""
    n = (observations.shape[1] - 1) // 2
    chosen, masked = observations[:, :n], observations[:, n : 2 * n]
    left = observations[:, 2 * n : 2 * n + 1] * n  # picks left [count]
    j = th.arange(n, dtype=observations.dtype, device=observations.device)
    last = th.where(chosen > 0.5, j, th.full_like(chosen, -1.0)).max(dim=1, keepdim=True).values
    after = (j[None] > last).to(observations.dtype)
    free_left = ((1.0 - masked) * (1.0 - chosen) * after).sum(dim=1, keepdim=True).clamp(min=1.0)
    position = (j / max(n - 1, 1)).expand_as(chosen)
    rows = [
        chosen,
        masked,
        after,
        position,
        (left / PICKS_SCALE).expand_as(chosen),
        (left / free_left).expand_as(chosen),
    ]
    return th.stack(rows, dim=1)


class SegmentFeatures(BaseFeaturesExtractor):
    """(B, 2N+1) -> (B, N * channels): per-segment features after ``depth`` convolutions of width
    ``kernel`` along the body and a per-segment layer that also reads the body's mean (tanh throughout).
    ``features_dim`` is the N this extractor was built for; its weights do not depend on it."""

    def __init__(self, observation_space: gym.spaces.Box, channels: int = 32, kernel: int = 5, depth: int = 2) -> None:
        if channels < 1 or depth < 1 or kernel < 1 or kernel % 2 == 0:
            raise ValueError(f"channels={channels}, depth={depth} must be >= 1 and kernel={kernel} odd")
        n = (int(observation_space.shape[0]) - 1) // 2
        super().__init__(observation_space, n * channels)
        self.channels = channels
        widths = [N_FEATURES, *[channels] * depth]
        convs = [nn.Conv1d(a, b, kernel, padding=kernel // 2) for a, b in zip(widths, widths[1:])]
        self.convs = nn.Sequential(*[m for conv in convs for m in (conv, nn.Tanh())])
        self.mix = nn.Sequential(nn.Conv1d(2 * channels, channels, 1), nn.Tanh())

    def forward(self, observations: th.Tensor) -> th.Tensor:
        local = self.convs(segment_inputs(observations.flatten(1)))  # (B, C, N)
        body = local.mean(dim=2, keepdim=True).expand_as(local)
        return self.mix(th.cat([local, body], dim=1)).transpose(1, 2).flatten(1)  # (B, N * C), segment-major


class SegmentLogits(nn.Module):
    """(B, N * C) -> (B, N): one linear score per segment, the same for every segment."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.channels = channels
        self.score = nn.Linear(channels, 1)
        nn.init.orthogonal_(self.score.weight, gain=0.01)  # SB3's action-net gain: near-uniform at the start
        nn.init.zeros_(self.score.bias)

    def forward(self, latent: th.Tensor) -> th.Tensor:
        return self.score(latent.view(latent.shape[0], -1, self.channels)).squeeze(-1)


class SegmentValue(nn.Module):
    """(B, N * C) -> (B, 1): the value from the mean over segments."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.channels = channels
        self.net = nn.Sequential(nn.Linear(channels, channels), nn.Tanh(), nn.Linear(channels, 1))

    def forward(self, latent: th.Tensor) -> th.Tensor:
        return self.net(latent.view(latent.shape[0], -1, self.channels).mean(dim=1))


class SegmentPolicy(TwoRatePolicy):
    """:class:`TwoRatePolicy` with :class:`SegmentFeatures` and per-segment heads; ``net_arch`` must be
    empty (the extractor is the whole trunk)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("features_extractor_class", SegmentFeatures)
        kwargs["net_arch"] = {"pi": [], "vf": []}
        super().__init__(*args, **kwargs)

    def _build_heads(self) -> None:
        assert isinstance(self.features_extractor, SegmentFeatures)
        channels = self.features_extractor.channels
        self.action_net = SegmentLogits(channels)
        self.value_net = SegmentValue(channels)  # type: ignore[assignment]  # SB3 annotates it nn.Linear
