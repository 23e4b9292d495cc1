"""The log barrier (wormopt/training/regularizer.py): closed-form values and gradients, and the policy keeps it."""

import math

import pytest
import torch as th
from sb3_contrib.common.maskable.distributions import (
    MaskableBernoulliDistribution,
    MaskableCategorical,
    MaskableCategoricalDistribution,
    MaskableMultiCategoricalDistribution,
)
from settings import train_tiny as run

from wormopt.training.multicategorical import FusedMultiCategorical
from wormopt.training.regularizer import LogBarrierCategorical, LogBarrierMultiCategorical, log_barrier, regularized
from wormopt.training.two_rate import TwoRateMaskablePPO


def test_log_barrier_is_the_mean_log_probability_of_the_allowed_actions():
    logits = th.tensor([[0.0, 0.0, 0.0, 5.0], [1.0, 2.0, 3.0, 4.0], [0.0, math.log(3.0), 9.0, 9.0]])
    masks = th.tensor([[True, True, True, False], [False, False, True, False], [True, True, False, False]])
    value = log_barrier(MaskableCategorical(logits=logits, masks=masks))
    # uniform among 3; forced (one allowed); p = (1/4, 3/4)
    assert value.tolist() == pytest.approx([-math.log(3), 0.0, 0.5 * (math.log(0.25) + math.log(0.75))])


def test_its_pull_on_an_unlikely_action_does_not_vanish_unlike_entropy():
    # n = 4 allowed, one action at p ~ 1.4e-4:
    # d(barrier)/d logit_j = 1/n - p_j, d(entropy)/d logit_j = -p_j (log p_j + H)
    logits = th.tensor([[0.0, 9.0, 9.0, 9.0]], dtype=th.float64, requires_grad=True)
    masks = th.ones(1, 4, dtype=th.bool)
    (barrier_grad,) = th.autograd.grad(log_barrier(MaskableCategorical(logits=logits, masks=masks)).sum(), logits)
    (entropy_grad,) = th.autograd.grad(MaskableCategorical(logits=logits, masks=masks).entropy().sum(), logits)
    p = th.softmax(logits.detach(), -1)[0]
    h = -(p * p.log()).sum()
    assert barrier_grad[0].tolist() == pytest.approx((0.25 - p).tolist(), rel=1e-9)
    assert entropy_grad[0].tolist() == pytest.approx((-p * (p.log() + h)).tolist(), rel=1e-9)
    assert barrier_grad[0, 0].item() == pytest.approx(0.25, abs=2e-4) and 0 < entropy_grad[0, 0].item() < 2e-3


def test_multi_discrete_sums_each_segments_barrier():
    dist = LogBarrierMultiCategorical([2, 2, 2]).proba_distribution(
        th.tensor([[0.0, math.log(3.0), 0.0, 4.0, 2.0, 2.0]])
    )
    dist.apply_masking(th.tensor([[True, True, True, False, True, True]]))  # segment 1 may only take 0
    assert dist.entropy().item() == pytest.approx(0.5 * (math.log(0.25) + math.log(0.75)) + 0.0 + math.log(0.5))


def test_regularized_swaps_what_entropy_returns_and_fuses_sub_actions_of_one_size():
    plain = MaskableCategoricalDistribution(11)
    assert regularized(plain, "entropy") is plain
    assert type(regularized(plain, "log_barrier")) is LogBarrierCategorical
    with pytest.raises(ValueError, match="'magic' is not a valid Regularizer"):
        regularized(plain, "magic")
    segments = MaskableMultiCategoricalDistribution([2] * 11)
    assert type(regularized(segments, "entropy")) is FusedMultiCategorical
    assert type(regularized(segments, "log_barrier")) is LogBarrierMultiCategorical
    assert regularized(segments, "log_barrier").action_dims == [2] * 11
    uneven = MaskableMultiCategoricalDistribution([2, 3])
    assert regularized(uneven, "entropy") is uneven
    with pytest.raises(ValueError, match="needs a categorical"):
        regularized(uneven, "log_barrier")
    with pytest.raises(ValueError, match="needs a categorical"):
        regularized(MaskableBernoulliDistribution(3), "log_barrier")


@pytest.mark.parametrize(
    "regularizer, kind", [("log_barrier", LogBarrierCategorical), ("entropy", MaskableCategoricalDistribution)]
)
def test_a_trained_and_reloaded_policy_keeps_its_regularizer(tmp_path, regularizer, kind):
    run(tmp_path, regularizer, "budget=2", f"ppo.regularizer={regularizer}")
    policy = TwoRateMaskablePPO.load(tmp_path / regularizer / "model.zip", device="cpu").policy
    assert type(policy.action_dist) is kind and policy.regularizer == regularizer
