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
``train/entropy_loss`` is minus the mean barrier when this regulariser is on.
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


def log_barrier(distribution: MaskableCategorical) -> th.Tensor:
    """(B,) mean log-probability of the allowed actions: -log n for a uniform choice among n,
    0 for a forced one (no gradient), towards -inf as any allowed action's probability goes to 0."""
    allowed = distribution.masks if distribution.masks is not None else th.ones_like(distribution.logits, dtype=th.bool)
    log_p = th.where(allowed, distribution.logits, th.zeros_like(distribution.logits))  # normalised logits
    return log_p.sum(-1) / allowed.sum(-1)


class LogBarrierCategorical(MaskableCategoricalDistribution):
    """Discrete actions (placement); ``entropy()`` is the log barrier, (B,)."""

    def entropy(self) -> th.Tensor:
        return log_barrier(self.distribution)


class LogBarrierMultiCategorical(MaskableMultiCategoricalDistribution):
    """MultiDiscrete actions (paper); ``entropy()`` is the sum of each sub-action's log barrier, (B,)."""

    def entropy(self) -> th.Tensor:
        return th.stack([log_barrier(d) for d in self.distributions], dim=1).sum(dim=1)


def regularized(distribution: MaskableDistribution, regularizer: Regularizer | str) -> MaskableDistribution:
    """``distribution`` (as sb3-contrib made it for the action space) with ``regularizer``'s entropy()."""
    if Regularizer(regularizer) is Regularizer.entropy:
        return distribution
    if type(distribution) is MaskableMultiCategoricalDistribution:
        return LogBarrierMultiCategorical(list(distribution.action_dims))
    if type(distribution) is MaskableCategoricalDistribution:
        return LogBarrierCategorical(distribution.action_dim)
    raise ValueError(
        f"the log barrier needs a categorical or multi-categorical action distribution, "
        f"not {type(distribution).__name__}"
    )
