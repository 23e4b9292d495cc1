"""What one step of a batched MDP core returns, and the per-copy info dict built from it.

Both the single gymnasium envs and the batched VecEnv build their infos here, so they agree.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from wormopt.model import configuration


@dataclass(frozen=True)
class StepResult:
    """Shapes (B,) unless noted; velocity [m/s] is NaN where the step measured none."""

    reward: np.ndarray
    terminated: np.ndarray
    velocity: np.ndarray
    invalid: np.ndarray
    active: np.ndarray  # (B, N) the configuration applied (paper) or chosen so far (placement)


def step_info(result: StepResult, b: int) -> dict[str, Any]:
    info: dict[str, Any] = {
        "invalid_action": bool(result.invalid[b]),
        "configuration": configuration.format(result.active[b]),
    }
    if np.isfinite(result.velocity[b]):
        info["velocity"] = float(result.velocity[b])
    return info
