"""The reward both MDPs share (docs/model.md §5, 6): the objective of what a step or an episode measured.

``Reward(alpha, beta)`` is the study's ``r = alpha v + beta n`` (alpha [s/m] weighs velocity, beta the number of
active actuators: positive as the study prints it, which rewards activation; negative makes it a cost);
``Reward(name="speed_minus_power", weight=...)`` and the others are :mod:`wormopt.model.objective`'s.
"""

from __future__ import annotations

from wormopt.model.objective import Objective

Reward = Objective

__all__ = ["Reward"]
