"""The fused multi-categorical (wormopt/training/multicategorical.py) against sb3-contrib's, bit for bit."""

import pytest
import torch as th
from sb3_contrib.common.maskable.distributions import MaskableMultiCategoricalDistribution

from wormopt.training.multicategorical import FusedMultiCategorical
from wormopt.training.regularizer import LogBarrierMultiCategorical, log_barrier

SEGMENTS = 11


class PerSegmentLogBarrier(MaskableMultiCategoricalDistribution):
    """The log barrier on sb3-contrib's per-sub-action objects: what LogBarrierMultiCategorical replaced."""

    def entropy(self) -> th.Tensor:
        return th.stack([log_barrier(d) for d in self.distributions], dim=1).sum(dim=1)


def outputs(kind: type, logits: th.Tensor, masks: th.Tensor | None, seed: int) -> list[th.Tensor]:
    """A PPO step's uses of the distribution: a sample, the mode, log-probabilities, the regulariser, and the
    gradient of a loss built from them."""
    logits = logits.clone().requires_grad_(True)
    dist = kind([2] * SEGMENTS).proba_distribution(logits)
    if masks is not None:
        dist.apply_masking(masks)
    th.manual_seed(seed)
    sample, mode = dist.sample(), dist.mode()
    log_prob, entropy = dist.log_prob(sample), dist.entropy()
    loss = (log_prob * th.linspace(-1.0, 1.0, log_prob.shape[0])).mean() - 0.01 * entropy.mean()
    (grad,) = th.autograd.grad(loss, logits)
    return [sample, mode, log_prob.detach(), entropy.detach(), grad]


@pytest.mark.parametrize(
    "reference, fused",
    [(MaskableMultiCategoricalDistribution, FusedMultiCategorical), (PerSegmentLogBarrier, LogBarrierMultiCategorical)],
)
@pytest.mark.parametrize("trial", range(12))
def test_the_fused_distribution_samples_and_differentiates_as_sb3_contrib_bit_for_bit(reference, fused, trial):
    gen = th.Generator().manual_seed(trial)
    batch = [1, 7, 32, 64][trial % 4]
    logits = th.randn(batch, 2 * SEGMENTS, generator=gen) * (1.0 + 5.0 * trial)
    masks = None
    if trial % 3:  # masked segments (one choice left) and free ones
        masks = (th.rand(batch, SEGMENTS, 2, generator=gen) > 0.3).reshape(batch, 2 * SEGMENTS)
        masks.view(batch, SEGMENTS, 2)[..., 0] |= ~masks.view(batch, SEGMENTS, 2).any(-1)
    expected, got = outputs(reference, logits, masks, trial), outputs(fused, logits, masks, trial)
    assert [e.shape for e in expected] == [g.shape for g in got]
    for name, e, g in zip(("sample", "mode", "log_prob", "entropy", "gradient"), expected, got, strict=True):
        assert th.equal(e, g), name


def test_a_fused_distribution_needs_sub_actions_of_one_size():
    with pytest.raises(ValueError, match="sub-actions of one size, got \\[2, 3\\]"):
        FusedMultiCategorical([2, 3])
