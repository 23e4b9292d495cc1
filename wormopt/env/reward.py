"""The reward weights both MDPs share (MODEL.md 5, 6)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Reward:
    """``r = alpha v + beta n``: alpha [s/m] weighs velocity, beta the number of active actuators
    (positive as the study prints it, which rewards activation; negative makes it a cost)."""

    alpha: float = 10.0
    beta: float = 0.33
