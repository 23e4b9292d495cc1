"""The policy regulariser PPO's ``ent_coef`` term maximises: entropy, or the log barrier.

PPO adds ``ent_coef * distribution.entropy()`` to its objective. Entropy's pull on an action
vanishes with the action's probability (d H / d logit_a = -p_a (log p_a + H)), so once a choice
looks worse under the current policy it is never sampled again, even after the rest of the policy
has improved and it has become the better one. Placement's budget-8 optimum is such a choice: it
needs seven unforced "take the next segment" picks, and each looked worse until the ones after it
were learned. The log barrier, the mean log-probability of the allowed actions (Agarwal et al.,
"On the theory of policy gradient methods", 2021: log-barrier regularised softmax policy gradient
converges to the global optimum), pulls every logit up by ``1/n - p_a``, so no allowed action's
probability collapses while there is a bonus; annealed to 0 (``ppo.ent_coef_final``) the policy ends
greedy. The distributions below only change what ``entropy()`` returns, so SB3's
``train/entropy_loss`` is minus the mean barrier when this regulariser is on. Multi-discrete actions of one
sub-action size (the paper env's) are held fused, as one tensor (:mod:`wormopt.training.multicategorical`).
"""

from __future__ import annotations

import torch as th
from sb3_contrib.common.maskable.distributions import (
    MaskableCategorical,
    MaskableCategoricalDistribution,
    MaskableDistribution,
    MaskableMultiCategoricalDistribution,
)

from wormopt.config.schema import Regularizer
from wormopt.training.multicategorical import FusedMultiCategorical


def log_barrier(distribution: MaskableCategorical | FusedMultiCategorical) -> th.Tensor:
    """(B,) mean log-probability of the allowed actions: -log n for a uniform choice among n,
    0 for a forced one (no gradient), towards -inf as any allowed action's probability goes to 0; (B, D) for a
    fused multi-categorical, one per sub-action."""
    allowed = distribution.masks if distribution.masks is not None else th.ones_like(distribution.logits, dtype=th.bool)
    log_p = th.where(allowed, distribution.logits, th.zeros_like(distribution.logits))  # normalised logits
    return log_p.sum(-1) / allowed.sum(-1)


class LogBarrierCategorical(MaskableCategoricalDistribution):
    """Discrete actions (placement); ``entropy()`` is the log barrier, (B,)."""

    def entropy(self) -> th.Tensor:
        return log_barrier(self.distribution)


class LogBarrierMultiCategorical(FusedMultiCategorical):
    """MultiDiscrete actions (paper); ``entropy()`` is the sum of each sub-action's log barrier, (B,)."""

    def entropy(self) -> th.Tensor:
        return log_barrier(self).sum(dim=1)


def regularized(distribution: MaskableDistribution, regularizer: Regularizer | str) -> MaskableDistribution:
    """The action distribution a policy uses where sb3-contrib made ``distribution`` for the action space:
    ``regularizer``'s entropy(), and multi-discrete actions of one sub-action size fused."""
    regularizer = Regularizer(regularizer)
    if type(distribution) is MaskableMultiCategoricalDistribution and len(set(distribution.action_dims)) == 1:
        fused = LogBarrierMultiCategorical if regularizer is Regularizer.log_barrier else FusedMultiCategorical
        return fused(list(distribution.action_dims))
    if regularizer is Regularizer.entropy:
        return distribution
    if type(distribution) is MaskableCategoricalDistribution:
        return LogBarrierCategorical(distribution.action_dim)
    raise ValueError(
        f"the log barrier needs a categorical action distribution or a multi-categorical one of sub-actions of one "
        f"size, not {type(distribution).__name__}"
    )
