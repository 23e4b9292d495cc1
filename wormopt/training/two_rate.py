"""A maskable actor-critic with shared layers and two learning rates (actor and critic).

The study trains the actor at 1e-3 and the critic at 1e-2. SB3 has one optimizer and one
learning rate; here the optimizer gets two parameter groups, each with an ``lr_ratio``, and
:class:`TwoRateMaskablePPO` scales its schedule per group instead of overwriting them all.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import torch as th
from sb3_contrib import MaskablePPO
from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.type_aliases import Schedule
from torch import nn

from wormopt.config.schema import Regularizer
from wormopt.training.regularizer import regularized

# torch's multi-tensor ("foreach") optimizer steps: on the CPU they loop over the parameters with the same ops in
# the same order as the single-tensor steps torch picks there by default, so the weights come out bitwise the same
# (tests/test_training.py) with fewer Python calls: a Table 3 job 0.96 times the wall time (docs/benchmarks.md)
OPTIMIZER_DEFAULTS: dict[str, Any] = {"foreach": True}


class SharedLayers(BaseFeaturesExtractor):
    """The layers actor and critic share: flat observation (B, obs) -> features (B, layers[-1]), tanh."""

    def __init__(self, observation_space: gym.spaces.Box, layers: list[int]) -> None:
        if not layers:
            raise ValueError("shared layers need at least one width, e.g. [64]")
        super().__init__(observation_space, layers[-1])
        widths = [int(observation_space.shape[0]), *layers]
        self.net = nn.Sequential(*[m for a, b in zip(widths, widths[1:]) for m in (nn.Linear(a, b), nn.Tanh())])

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return self.net(observations.flatten(1))


class TwoRatePolicy(MaskableActorCriticPolicy):
    """Optimizer groups: ``actor`` (shared layers, actor head, action net) at the schedule's rate,
    ``critic`` (critic head, value net) at ``critic_lr_ratio`` times it. ``regularizer``: what PPO's
    ``ent_coef`` term maximises (:mod:`wormopt.training.regularizer`)."""

    def __init__(self, *args: Any, critic_lr_ratio: float = 10.0, regularizer: str = "entropy", **kwargs: Any) -> None:
        if critic_lr_ratio <= 0:
            raise ValueError(f"critic_lr_ratio must be > 0, got {critic_lr_ratio}")
        # both read by _build, which the parent __init__ calls
        self.critic_lr_ratio, self.regularizer = critic_lr_ratio, Regularizer(regularizer).value
        super().__init__(*args, **kwargs)

    def _build(self, lr_schedule: Schedule) -> None:
        self.action_dist = regularized(self.action_dist, self.regularizer)  # before the action net is made
        super()._build(lr_schedule)
        self._build_heads()
        critic = [*self.mlp_extractor.value_net.parameters(), *self.value_net.parameters()]
        critic_ids = {id(p) for p in critic}
        actor = [p for p in self.parameters() if id(p) not in critic_ids]
        lr = lr_schedule(1)
        # SB3 types optimizer_class as torch's base class; every torch optimizer takes lr
        self.optimizer = self.optimizer_class(  # type: ignore[call-arg]
            [
                {"params": actor, "name": "actor", "lr_ratio": 1.0, "lr": lr},
                {"params": critic, "name": "critic", "lr_ratio": self.critic_lr_ratio, "lr": lr * self.critic_lr_ratio},
            ],
            lr=lr,
            **{**OPTIMIZER_DEFAULTS, **self.optimizer_kwargs},
        )

    def _build_heads(self) -> None:
        """Replace ``action_net`` / ``value_net`` before the optimizer groups are made (default: SB3's)."""

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {
            **super()._get_constructor_parameters(),
            "critic_lr_ratio": self.critic_lr_ratio,
            "regularizer": self.regularizer,
        }


class TwoRateMaskablePPO(MaskablePPO):
    """MaskablePPO whose learning-rate update keeps each parameter group's ratio to the schedule."""

    def _update_learning_rate(self, optimizers: list[th.optim.Optimizer] | th.optim.Optimizer) -> None:
        lr = self.lr_schedule(self._current_progress_remaining)
        self.logger.record("train/learning_rate", lr)
        for optimizer in optimizers if isinstance(optimizers, list) else [optimizers]:
            for group in optimizer.param_groups:
                group["lr"] = lr * group.get("lr_ratio", 1.0)
                if group.get("name") == "critic":
                    self.logger.record("train/critic_learning_rate", group["lr"])
