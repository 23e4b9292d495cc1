"""How far a run's answer is from the optimum, and when the optimum counts as reached (docs/model.md §7).

Plain Python with no dependency, so search, training and the report all judge a run by this one rule.
"""

from __future__ import annotations

import math
from typing import Any, Optional

REACHED_WITHIN = 0.01  # a relative gap at or below this counts as the optimum reached
NEAR_ZERO_MPS = 0.0005  # below 10x this (or negative) an optimum is "near zero": reached means within this [m/s]


def relative_gap(velocity: float, optimum: float) -> Optional[float]:
    """``1 - v / v_opt``; None where ``v_opt <= 0``, where a relative gap means nothing."""
    return 1.0 - velocity / optimum if optimum > 0 else None


def reached(velocity: float, optimum: float) -> bool:
    """Whether ``velocity`` counts as the ``optimum`` [m/s] reached: a relative gap within 1 %, or within
    NEAR_ZERO_MPS where the optimum is near zero or negative."""
    relative = relative_gap(velocity, optimum)
    if relative is not None and optimum >= 10 * NEAR_ZERO_MPS:
        return bool(relative <= REACHED_WITHIN)
    return bool(optimum - velocity <= NEAR_ZERO_MPS)


def velocity_gap(velocity: float, optimum: float) -> dict[str, Any]:
    """A run's gap fields: ``gap`` (:func:`relative_gap`), ``gap_mps`` = ``v_opt - v`` and ``reached_optimum``
    (:func:`reached`); a NaN velocity (nothing allowed was evaluated) has no gap and has not reached it."""
    if math.isnan(velocity):
        return {"gap": None, "gap_mps": None, "reached_optimum": False}
    return {
        "gap": relative_gap(velocity, optimum),
        "gap_mps": optimum - velocity,
        "reached_optimum": reached(velocity, optimum),
    }


def unknown_gap() -> dict[str, Any]:
    """The gap fields of a run whose optimum is unknown (over the oracle's limit, nothing stored)."""
    return {"gap": None, "gap_mps": None, "reached_optimum": None}


def score_gap(score: float, best: float) -> dict[str, Any]:
    """A run's gap under an objective that is not the velocity: ``gap`` = (best - score) / |best| relative to
    the oracle's best score (None where best = 0), ``gap_score`` = best - score in the objective's units, and
    ``reached_optimum``: within 1 % of |best| (exactly at it where best = 0)."""
    if math.isnan(score):  # nothing allowed was evaluated
        return {"gap": None, "gap_score": None, "reached_optimum": False}
    gap_score = best - score
    relative = gap_score / abs(best) if best != 0 else None
    reached = relative <= REACHED_WITHIN if relative is not None else gap_score <= 0
    return {"gap": relative, "gap_score": gap_score, "reached_optimum": bool(reached)}
