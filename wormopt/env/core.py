"""What every batched MDP core offers (:class:`BatchedCore`), what one of its steps returns, and the
per-copy info dict built from it.

A core holds ``n`` copies of one MDP and advances them together. The single gymnasium envs
(:class:`~wormopt.env.single.CoreEnv`, a core of one copy) and the batched VecEnv
(:class:`~wormopt.env.vec.BatchedVecEnv`) both build their transitions and infos from it, so they agree.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from wormopt.model import configuration


@dataclass(frozen=True)
class StepResult:
    """Shapes (B,) unless noted; velocity [m/s] is NaN where the step measured none. ``reward`` is
    float32, the precision SB3's buffers keep (so every path sums the same numbers). ``truncated``:
    the episode reached the core's ``time_limit`` without terminating."""

    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    velocity: np.ndarray
    invalid: np.ndarray
    active: np.ndarray  # (B, N) the configuration applied (paper) or chosen so far (placement)


class BatchedCore(Protocol):
    """B copies of an MDP stepped together (``PaperCore``, ``PlacementCore``).

    Attributes: ``n`` copies B; ``observation_space`` and ``action_space`` of ONE copy; ``time_limit``
    steps after which an episode is truncated; ``STATE`` the names of the arrays (first axis B) that,
    with ``rng`` (None for a core without randomness), fix every later transition (a checkpoint saves them).
    """

    @property
    def n(self) -> int: ...

    @property
    def observation_space(self) -> gym.spaces.Box: ...

    @property
    def action_space(self) -> gym.Space: ...

    @property
    def time_limit(self) -> int: ...

    @property
    def STATE(self) -> tuple[str, ...]: ...

    @property
    def rng(self) -> np.random.Generator | None: ...

    def reset(self, index: np.ndarray, rng: np.random.Generator | None = None) -> None:
        """Start new episodes in copies ``index``; draws (if any) from ``rng``, else from ``self.rng``."""

    def observe(self) -> np.ndarray:
        """(B, obs) float32."""

    def action_masks(self) -> np.ndarray:
        """(B, n_mask) bool, the masks MaskablePPO expects for the action space."""

    def step(self, actions: np.ndarray) -> StepResult:
        """Advance every copy by one action; it does not reset finished copies."""

    def seed(self, seed: int | None) -> None:
        """Reseed ``rng``."""


def step_info(result: StepResult, b: int) -> dict[str, Any]:
    """Copy ``b``'s info: ``invalid_action``, ``configuration`` (head first) and, where measured, ``velocity`` [m/s]."""
    info: dict[str, Any] = {
        "invalid_action": bool(result.invalid[b]),
        "configuration": configuration.format(result.active[b]),
    }
    if np.isfinite(result.velocity[b]):
        info["velocity"] = float(result.velocity[b])
    return info
