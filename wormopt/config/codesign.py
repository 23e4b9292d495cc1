"""Typed schema of the ``codesign`` config group (``wormopt codesign``): the design variables, their box within
the actuators' limits, the method and its cost, and (recovery) a fixed placement with a failed actuator.

The default box reuses calibration's (:func:`wormopt.config.calibrate._default_bounds`) for ``a`` and ``f``, and
lets ``dphi`` range over (0, 2 pi): see docs/codesign.md for where each limit comes from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

from wormopt.config.calibrate import _default_bounds as calibrate_bounds
from wormopt.model.choice import Choice


class CodesignMethod(Choice):
    """``codesign.method`` (docs/codesign.md): ``nested`` CMA-ES over the free keys, the best placement per point;
    ``joint`` TPE over both; ``ga`` pymoo's mixed-variable GA; ``fixed`` the free keys of a fixed placement;
    ``grid`` every cell of a grid of the free keys (the truth)."""

    nested = "nested"
    joint = "joint"
    ga = "ga"
    fixed = "fixed"
    grid = "grid"


CODESIGN_METHODS = CodesignMethod.values()
# dphi is a phase: 0 and 2 pi both put every segment in phase (no travelling wave); the box stays this far inside
DPHI_MARGIN = 0.05


def _default_bounds() -> Dict[str, Any]:
    box = calibrate_bounds()["gait"]
    return {"gait": {"a": box["a"], "f": box["f"], "dphi": [DPHI_MARGIN, round(2 * math.pi - DPHI_MARGIN, 4)]}}


@dataclass
class CodesignConf:
    """What is designed and how. ``bounds`` is nested like the config: ``codesign.bounds.gait.f=[0.5,3]``."""

    free: List[str] = field(default_factory=lambda: ["gait.dphi", "gait.f", "gait.a"])
    bounds: Dict[str, Any] = field(default_factory=_default_bounds)
    method: CodesignMethod = CodesignMethod.nested  # CodesignMethod says what each does
    gaits: int = 160  # nested: points of the free keys after the start (the last generation may overrun)
    scan: int = 32  # nested: the first of them a Sobol scan of the box, CMA-ES from its best (docs/codesign.md)
    sigma0: float = 0.2  # nested: CMA-ES's initial step from the scan's best, the box scaled to [0, 1]
    candidates: int = 8  # nested, then: placements whose own gait is polished (docs/codesign.md)
    polish: int = 96  # nested: (placement, point) pairs per polished placement (0: no polish)
    grid: List[int] = field(default_factory=lambda: [16, 8, 8])  # grid: values per free key (the truth)
    trials: int = 400  # joint, ga: (placement, point) pairs the optimiser asks for
    pop_size: int = 20  # ga: population of pymoo's mixed-variable GA
    inner: str = "greedy"  # nested beyond the oracle's limit: the search per point (method.* names, or policy)
    inner_evaluations: int = 200  # its cap of evaluations per point
    placement: Optional[str] = None  # a fixed placement (head first): only the free keys are designed
    failed: Optional[int] = None  # recovery: this 1-based segment of the fixed placement has failed
