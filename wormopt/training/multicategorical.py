"""sb3-contrib's masked multi-categorical distribution as one tensor: the same numbers in a few torch calls.

The paper env's action is one on/off choice per segment (MultiDiscrete [2] * N). sb3-contrib holds it as N
``MaskableCategorical`` objects, each normalised three times (at construction, on clearing its mask, on applying it)
and each taking its own small torch calls: at N = 11 about 190,000 ``Categorical`` constructions in one
40,000-step training run, 8.5 of its 57 s under cProfile. When every sub-action has the same number of choices,
the logits fit one (B, D, n) tensor, and every op sb3-contrib applies to a sub-action's (B, n) logits works along
the last axis row by row, so applying it once to the whole tensor gives bitwise the same values and gradients.
Sampling still draws sub-action by sub-action, in sb3-contrib's order, so the random stream is consumed as before.
``tests/test_multicategorical.py`` holds it to sb3-contrib's class: values, samples and gradients, bit for bit.
"""

from __future__ import annotations

import torch as th
from sb3_contrib.common.maskable.distributions import MaskableMultiCategoricalDistribution, MaybeMasks

HUGE_NEG = -1e8  # what sb3-contrib's MaskableCategorical gives a masked choice's logit


def normalised(logits: th.Tensor) -> th.Tensor:
    """torch's ``Categorical`` normalisation, along the last axis."""
    return logits - logits.logsumexp(dim=-1, keepdim=True)


class FusedMultiCategorical(MaskableMultiCategoricalDistribution):
    """MultiDiscrete actions whose D sub-actions all have n choices, held as (B, D, n) logits.

    ``distributions`` stays empty: nothing here builds per-sub-action objects. After :meth:`proba_distribution`,
    ``logits`` are the normalised, masked logits and ``masks`` the (B, D, n) mask or None."""

    logits: th.Tensor
    masks: th.Tensor | None
    _original: th.Tensor  # normalised, unmasked
    _probs: th.Tensor | None  # softmax of logits, once asked for

    def __init__(self, action_dims: list[int]) -> None:
        if len(set(action_dims)) != 1:
            raise ValueError(f"a fused multi-categorical needs sub-actions of one size, got {action_dims}")
        super().__init__(action_dims)
        self.masks, self._probs = None, None

    def proba_distribution(self, action_logits: th.Tensor) -> FusedMultiCategorical:
        self._original = normalised(action_logits.view(-1, len(self.action_dims), self.action_dims[0]))
        self.apply_masking(None)
        return self

    def apply_masking(self, masks: MaybeMasks) -> None:
        assert hasattr(self, "_original"), "Must set distribution parameters"
        if masks is None:
            self.masks, logits = None, self._original
        else:
            self.masks = th.as_tensor(masks, dtype=th.bool, device=self._original.device).reshape(self._original.shape)
            huge_neg = th.tensor(HUGE_NEG, dtype=self._original.dtype, device=self._original.device)
            logits = th.where(self.masks, self._original, huge_neg)
        self.logits, self._probs = normalised(logits), None

    @property
    def probs(self) -> th.Tensor:
        """(B, D, n) softmax of the logits, computed once per masking (as ``Categorical.probs`` is)."""
        if self._probs is None:
            self._probs = th.softmax(self.logits, dim=-1)
        return self._probs

    def log_prob(self, actions: th.Tensor) -> th.Tensor:
        index = actions.long().view(-1, len(self.action_dims), 1)
        return self.logits.gather(-1, index).squeeze(-1).sum(dim=1)

    def entropy(self) -> th.Tensor:
        if self.masks is None:  # Categorical.entropy
            p_log_p = th.clamp(self.logits, min=th.finfo(self.logits.dtype).min) * self.probs
        else:  # MaskableCategorical.entropy: masked choices contribute nothing
            p_log_p = th.where(self.masks, self.logits * self.probs, th.tensor(0.0, device=self.logits.device))
        return (-p_log_p.sum(-1)).sum(dim=1)

    def sample(self) -> th.Tensor:
        # one multinomial per sub-action, in order: the generator's stream as sb3-contrib draws it
        probs = self.probs
        return th.stack([th.multinomial(probs[:, d], 1, True).T.reshape(-1) for d in range(probs.shape[1])], dim=1)

    def mode(self) -> th.Tensor:
        return th.argmax(self.probs, dim=-1)
