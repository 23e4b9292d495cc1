"""Typed schema of the ``target`` and ``calibrate`` config groups (``wormopt calibrate``), and :class:`Calibration`,
the parts of a composed config a calibration reads.

A target is a list of constraints with a measured velocity; calibration fits model parameters (continuous)
and model options (categorical) so that the oracle restricted to each constraint gives those velocities.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

from omegaconf import MISSING

from wormopt.config.compose import typed
from wormopt.model.choice import Choice
from wormopt.model.params import WormModel

# conf/wormopt.yaml searches ./conf of the working directory for the user's own targets and presets;
# Hydra warns when that folder does not exist, which is the usual case and not a problem.
warnings.filterwarnings("ignore", message=r"provider=hydra\.searchpath in main, path=conf is not available")


@dataclass
class TargetRow:
    """One measured number: the best velocity under a constraint, or the velocity of one configuration.

    The constraint is ``budget`` and/or ``mask`` (1-based segments) as for every command, or ``config``
    (one configuration, head first). ``side`` is what the pattern check compares: ``posterior`` (mean
    active segment behind the middle), ``anterior``, ``central`` or null (no check); ``pattern`` is the
    source's own words, reported beside the model's, or a configuration (``....XXXXX..``) the model's
    best configuration must equal.
    """

    velocity_mps: float = MISSING  # measured steady-state velocity [m/s], nonzero
    budget: Optional[int] = None
    mask: List[int] = field(default_factory=list)
    config: Optional[str] = None
    pattern: Optional[str] = None
    side: Optional[str] = None
    weight: float = 1.0  # weight of this row's squared relative error in the loss
    name: Optional[str] = None  # row label; null = the constraint's label (budget=3, mask=6,7, ...)


@dataclass
class TargetConf:
    name: str = "none"
    rows: List[TargetRow] = field(default_factory=list)


def _default_bounds() -> Dict[str, Any]:
    return {"gait": {"f": [0.3, 4.0], "a": [0.05, 0.6], "dphi": [0.05, 3.14]}}


class CalibrateMethod(Choice):
    """``calibrate.method``: ``scipy`` enumerates the options, bounded Nelder-Mead per combination; ``optuna``: TPE
    over both."""

    scipy = "scipy"
    optuna = "optuna"


@dataclass
class CalibrateConf:
    """What to fit and how. ``bounds`` is nested like the config: ``calibrate.bounds.gait.f=[0.5,3]``
    (``+calibrate.bounds.dynamics.k=[100,400]`` for a key without a default bound)."""

    params: List[str] = field(default_factory=lambda: ["gait.f", "gait.a", "gait.dphi"])
    options: List[str] = field(default_factory=list)
    bounds: Dict[str, Any] = field(default_factory=_default_bounds)
    method: CalibrateMethod = CalibrateMethod.scipy  # CalibrateMethod says what each does
    max_evals: int = 60  # loss evaluations: per option combination (scipy) or in all (optuna)
    xtol: float = 1e-3  # scipy: simplex size, parameters scaled to [0, 1] over their bounds
    ftol: float = 1e-6  # scipy: loss change that counts as converged


@dataclass(frozen=True)
class Calibration:
    """What a calibration reads, resolved once at the task's entry: the model it starts from (and whose keys it
    sets), what to fit and how, the measured velocities, and the seed (optuna's sampler)."""

    base: WormModel
    settings: CalibrateConf
    target: TargetConf
    seed: int

    @classmethod
    def from_cfg(cls, cfg: Any) -> Calibration:
        """The parts of a composed config; a one-line :class:`PhysicsError` / :class:`ConfigError` for bad physics
        or a section of the wrong shape (the fit's own checks are :func:`wormopt.calibrate.check`)."""
        return cls(
            WormModel.from_cfg(cfg),
            typed(cfg["calibrate"], CalibrateConf, "calibrate"),
            typed(cfg["target"], TargetConf, "target"),
            int(cfg["seed"]),
        )
