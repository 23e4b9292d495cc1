"""What a design study maximises: one definition for PPO's rewards, every search method and the oracle.

Inputs per configuration (or per control period), each (B,): the velocity v [m/s], the mean positive
actuator power P+ [W], the number of active actuators n and the cost of transport COT = P+ / (M g v) [-]
(docs/model.md §9, NaN where v <= 0). The scores, to MAXIMISE:

| name | score | unit |
|---|---|---|
| ``study`` (default) | ``alpha v + beta n`` (docs/model.md §5, 6) | - (alpha in s/m) |
| ``speed`` | ``v`` | m/s |
| ``cost_of_transport`` | ``-min(COT, COT_CAP)``; ``-COT_CAP`` where the worm does not advance (v <= 0) | - |
| ``speed_per_watt`` | ``v / P+``; 0 where P+ = 0 (no work done: the worm cannot advance) | m/J |
| ``speed_minus_power`` | ``v - lambda P+``, lambda = ``weight`` | m/s (lambda in m/s per W) |
| ``fault_tolerant`` | ``min_j v(c with actuator j failed)`` over the active segments j (docs/model.md §10) | m/s |

Every score is finite for finite inputs, so PPO's rewards stay finite (a worm that does not advance has no
COT; it gets the worst score, ``-COT_CAP``, instead of minus infinity).

``fault_tolerant`` reads other configurations' velocities: those of the configuration with one actuator failed.
Its caller hands :func:`failures` a :data:`FailedVelocities` lookup (an oracle table's rows, or a simulator that
charges them) and :meth:`Objective.score` the resulting :class:`Failures`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Optional

import numpy as np
from numpy.typing import ArrayLike

from wormopt.errors import ConfigError
from wormopt.model.choice import Choice, unknown


class ObjectiveName(Choice):
    """``reward.objective``: what is maximised (the module docstring's table)."""

    study = "study"
    speed = "speed"
    cost_of_transport = "cost_of_transport"
    speed_per_watt = "speed_per_watt"
    speed_minus_power = "speed_minus_power"
    fault_tolerant = "fault_tolerant"


OBJECTIVES = ObjectiveName.values()
UNITS = {
    "study": "-",
    "speed": "m/s",
    "cost_of_transport": "-",
    "speed_per_watt": "m/J",
    "speed_minus_power": "m/s",
    "fault_tolerant": "m/s",
}
# The worst cost of transport a score tells apart [-]. With the default model every configuration that advances
# at 0.016 m/s or more has a COT between 0.49 and 2.5; above 100 (13 of the 2048) a worm practically stands still.
# Capping keeps ranking monotone (slower, costlier: never better than standing still) and PPO's rewards finite.
COT_CAP = 100.0


def cost_of_transport(power_w: ArrayLike, velocity: ArrayLike, mass_kg: float, g: float) -> np.ndarray:
    """COT = P+ / (M g v) [-] of power P+ [W] and velocity v [m/s] (B,), M = mass_kg the whole body's mass,
    g [m/s^2]; NaN where M g v <= 0 (docs/model.md §9: undefined for a worm that does not advance)."""
    power, v = np.asarray(power_w, dtype=float), np.asarray(velocity, dtype=float)
    weight = mass_kg * g * v  # M g v [W]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(weight > 0, power / np.where(weight > 0, weight, 1.0), np.nan)


# (F, N) bool configurations, each with its failed actuator removed, and (F,) the failed segment (0-based) -> (F,)
# steady-state velocity [m/s] with that segment behaving as dynamics.masked_as says (docs/model.md §10)
FailedVelocities = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Failures:
    """Velocities [m/s] under every single actuator failure, per configuration (B,): the worst and the mean. A
    configuration without an actuator has nothing to fail: both are its own velocity."""

    worst: np.ndarray
    mean: np.ndarray


def single_failures(active: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every single actuator failure of configurations (B, N) bool: the failed configurations (F, N) (the actuator
    removed), the row of each one's configuration (F,) and its failed segment (F,), 0-based; configuration by
    configuration, head first. F = the number of active segments over all rows."""
    active = np.atleast_2d(np.asarray(active, dtype=bool))
    owner, segment = np.nonzero(active)
    failed = active[owner].copy()
    failed[np.arange(owner.size), segment] = False
    return failed, owner, segment


def failures(active: ArrayLike, velocity: ArrayLike, failed_velocity: FailedVelocities) -> Failures:
    """:class:`Failures` of configurations (B, N) with velocities (B,) [m/s], the failed ones' velocities from
    ``failed_velocity`` (asked once, for all of them)."""
    active = np.atleast_2d(np.asarray(active, dtype=bool))
    v = np.asarray(velocity, dtype=float).reshape(-1)
    failed, owner, segment = single_failures(active)
    fv = np.asarray(failed_velocity(failed, segment), dtype=float).reshape(-1) if owner.size else np.zeros(0)
    worst = np.full(v.shape, np.inf)
    np.minimum.at(worst, owner, fv)
    counts = np.bincount(owner, minlength=v.size)
    sums = np.bincount(owner, weights=fv, minlength=v.size)
    some = counts > 0
    return Failures(np.where(some, worst, v), np.where(some, sums / np.maximum(counts, 1), v))


@dataclass(frozen=True)
class Objective:
    """The score to maximise (module docstring). Fields in ``reward``'s order: ``alpha`` [s/m] and ``beta``
    weigh velocity and active actuators (``study`` only), ``name`` one of :data:`OBJECTIVES`, ``weight``
    lambda [m/s per W] (``speed_minus_power`` only). Invalid values are a one-line :class:`ConfigError`."""

    alpha: float = 10.0
    beta: float = 0.33
    name: str = "study"
    weight: float = 0.0

    def __post_init__(self) -> None:
        if self.name not in OBJECTIVES:
            raise ConfigError(unknown("reward.objective", self.name, ObjectiveName))
        if not (isinstance(self.weight, (int, float)) and math.isfinite(self.weight) and self.weight >= 0):
            raise ConfigError(f"reward.weight={self.weight} must be a finite number >= 0 [m/s per W]")
        for key in ("alpha", "beta"):
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ConfigError(f"reward.{key}={value} must be a finite number")

    @classmethod
    def from_conf(cls, reward: Any) -> Objective:
        """From a config's ``reward`` section (``alpha``, ``beta``, ``objective``, ``weight``)."""
        return cls(float(reward.alpha), float(reward.beta), str(reward.objective), float(reward.weight))

    @property
    def needs_energy(self) -> bool:
        """Whether the score reads power or COT (study and speed read only v and n)."""
        return self.name not in ("study", "speed", "fault_tolerant")

    @property
    def needs_failures(self) -> bool:
        """Whether the score reads the velocities of the configuration with one actuator failed (:func:`failures`)."""
        return self.name == "fault_tolerant"

    @property
    def ranks_velocity(self) -> bool:
        """Whether a run's gap is the velocity gap (study and speed), not the score's."""
        return self.name in ("study", "speed")

    def check_budget(self, budget: Optional[int]) -> None:
        """A one-line ConfigError where no configuration of ``budget`` actuators can score: under
        ``fault_tolerant`` a single actuator's failure leaves none, every design then stands still."""
        if self.needs_failures and budget == 1:
            raise ConfigError(
                "reward.objective=fault_tolerant with budget=1: every design fails to a standstill when its one "
                "actuator fails; use a budget of 2 or more"
            )

    @property
    def unit(self) -> str:
        return UNITS[self.name]

    def score(
        self,
        velocity: ArrayLike,
        power_w: ArrayLike,
        n_active: ArrayLike,
        cot: ArrayLike,
        failed: Optional[Failures] = None,
    ) -> np.ndarray:
        """Scores (B,) float64 of velocity [m/s], P+ [W], active actuators and COT [-] (B,) each, and (fault_tolerant
        only, required there) their :class:`Failures`. Inputs an objective does not read may be anything (NaN):
        study reads v and n, speed v, fault_tolerant the failures, the others v and P+ or COT."""
        if self.needs_failures:
            if failed is None:
                raise ValueError("objective fault_tolerant scores the failed configurations: pass failed=")
            return np.asarray(failed.worst, dtype=float).copy()
        v = np.asarray(velocity, dtype=float)
        if self.name == "study":
            return self.alpha * v + self.beta * np.asarray(n_active)  # the expression the envs always used
        if self.name == "speed":
            return v.copy()
        p = np.asarray(power_w, dtype=float)
        if self.name == "speed_minus_power":
            return v - self.weight * p
        if self.name == "speed_per_watt":
            with np.errstate(divide="ignore", invalid="ignore"):
                return np.where(p > 0, v / np.where(p > 0, p, 1.0), 0.0)
        c = np.asarray(cot, dtype=float)
        return np.where((v > 0) & np.isfinite(c), -np.minimum(c, COT_CAP), -COT_CAP)
