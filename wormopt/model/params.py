"""Physical parameters of the worm and its gait (docs/model.md §3), with validation.

All quantities are SI: metres, kilograms, seconds, newtons, radians. These dataclasses are also the
typed schema of the ``dynamics``, ``gait`` and ``sim`` config groups (see ``wormopt.config.schema``),
so their defaults are docs/model.md's defaults in one place.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any, Optional, Protocol

from wormopt.errors import PhysicsError
from wormopt.model.choice import Choice


class Inactive(Choice):
    """``dynamics.inactive``: a non-activated actuator holds L0 (``locked``) or gives no force (``passive``)."""

    locked = "locked"
    passive = "passive"


class MaskedAs(Choice):
    """``dynamics.masked_as``: a masked segment behaves as a non-activated one (``inactive``) or ``passive``."""

    inactive = "inactive"
    passive = "passive"


class FrictionSegment(Choice):
    """``dynamics.friction_segment`` (docs/model.md §8): the length that sets mass i's radial factor."""

    own = "own"  # l_i
    prev = "prev"  # l_{i-1}
    mean = "mean"


class Phase(Choice):
    """``gait.phase`` (docs/model.md §8): phi_j = (j-1) dphi (``index``) or (r_j-1) dphi, r_j the rank among the
    active segments (``rank``)."""

    index = "index"  # type: ignore[assignment]  # shadows str.index on Phase members; OmegaConf reads names
    rank = "rank"


class Steady(Choice):
    """``sim.steady``: docs/model.md §4's fixed window (``fixed``) or the per-configuration detector (``detect``)."""

    fixed = "fixed"
    detect = "detect"


INACTIVE_MODES = Inactive.values()
MASKED_MODES = MaskedAs.values()
FRICTION_SEGMENTS = FrictionSegment.values()
PHASE_MODES = Phase.values()
STEADY_MODES = Steady.values()


@dataclass
class Dynamics:
    """Lumped-mass chain: ``n_segments`` segments, ``n_segments + 1`` masses."""

    n_segments: int = 11
    L0: float = 0.0385  # segment rest length [m]
    beta: float = 5.0  # radial coefficient of the friction law [-]
    m: float = 0.07  # mass of every body [kg]
    g: float = 9.8  # gravity [m/s^2]
    k: float = 205.0  # segment stiffness [N/m]
    c: float = 0.1  # segment damping [N s/m]
    mu: float = 0.4  # Coulomb friction coefficient, static = kinetic [-]
    Kp: float = 2043.0  # actuator proportional gain [N/m]
    Kd: float = 158.9  # actuator derivative gain [N s/m]
    inactive: Inactive = Inactive.locked  # non-activated actuator: 'locked' holds L0, 'passive' gives no force
    masked_as: MaskedAs = MaskedAs.inactive  # masked segment behaves as 'inactive' or 'passive'
    # docs/model.md §8: the segment length that sets mass i's radial factor: 'own' (l_i), 'prev' (l_{i-1}), 'mean'
    friction_segment: FrictionSegment = FrictionSegment.own
    # docs/model.md §8: gain g in [0, 1] of a non-activated actuator, Fd = g (Kp (L0 - l) - Kd l'); applies where the
    # segment is 'locked' (inactive=locked, and masked_as=inactive for masked ones); a passive one has g = 0 regardless
    idle_gain: float = 1.0


@dataclass
class Gait:
    """Travelling contraction wave ``L*_j(t) = L0 (1 + a sin(w t - (j-1) dphi))``."""

    a: float = 0.3  # deformation coefficient [-]
    f: float = 1.335  # gait frequency [Hz]
    dphi: Optional[float] = None  # phase difference between segments [rad]; None = 2 pi / N
    # docs/model.md §8: phi_j = (j-1) dphi ('index') or (r_j-1) dphi with r_j the rank among active segments ('rank')
    phase: Phase = Phase.index

    def phase_step(self, n_segments: int) -> float:
        return 2.0 * math.pi / n_segments if self.dphi is None else float(self.dphi)


@dataclass
class SimSettings:
    """Integration and measurement settings (docs/model.md sections 2 and 4)."""

    dt: float = 1e-4  # time step [s]
    warmup_cycles: int = 6  # gait periods simulated before measuring
    measure_cycles: int = 4  # gait periods over which the velocity is averaged
    trajectory_hz: float = 100.0  # sample rate of recorded trajectories [Hz]
    threads: Optional[int] = None  # numba threads for batched runs; None = all cores
    # steady state: 'fixed' (docs/model.md §4's warm-up + measured window, the reference) or 'detect' (stop each
    # configuration once two successive cycle-to-cycle velocity changes are <= steady_rtol |v| + steady_atol)
    steady: Steady = Steady.fixed
    steady_rtol: float = 3e-4  # relative tolerance of the detector [-]
    steady_atol: float = 1e-7  # absolute tolerance of the detector [m/s]


class PhysicsSections(Protocol):
    """What :meth:`WormModel.from_cfg` reads of a composed config (the schema sits above the model)."""

    dynamics: Dynamics
    gait: Gait
    sim: SimSettings


@dataclass(frozen=True)
class WormModel:
    """Everything the simulator needs: dynamics, gait and settings, validated."""

    dynamics: Dynamics = field(default_factory=Dynamics)
    gait: Gait = field(default_factory=Gait)
    sim: SimSettings = field(default_factory=SimSettings)

    def __post_init__(self) -> None:
        validate(self)

    @property
    def n(self) -> int:
        return self.dynamics.n_segments

    @property
    def period(self) -> float:
        """Gait period T = 1/f [s]."""
        return 1.0 / self.gait.f

    def steps(self, cycles: float) -> int:
        """Number of time steps closest to ``cycles`` gait periods."""
        return int(round(cycles * self.period / self.sim.dt))

    def with_(self, **sections: Any) -> WormModel:
        """Copy with fields replaced per section: ``model.with_(gait={'dphi': -0.5})``."""
        parts = {name: replace(getattr(self, name), **fields) for name, fields in sections.items()}
        return replace(self, **parts)

    @classmethod
    def from_cfg(cls, cfg: PhysicsSections | Mapping[str, Any]) -> WormModel:
        """Build from a composed config (``WormoptConf``: its dynamics, gait and sim sections) or the same
        as nested mappings."""

        def get(node: Any, key: str) -> Any:
            return node[key] if isinstance(node, Mapping) else getattr(node, key)

        return cls(
            Dynamics(**{k: get(get(cfg, "dynamics"), k) for k in Dynamics.__dataclass_fields__}),
            Gait(**{k: get(get(cfg, "gait"), k) for k in Gait.__dataclass_fields__}),
            SimSettings(**{k: get(get(cfg, "sim"), k) for k in SimSettings.__dataclass_fields__}),
        )


def _require(ok: bool, name: str, allowed: str, value: Any) -> None:
    if not ok:
        raise PhysicsError(f"{name}={value!r} is not physical: allowed {allowed}")


def critical_dt(model: WormModel) -> float:
    """Largest stable step of semi-implicit Euler for the chain's stiffest, most damped mode [s].

    With every actuator engaged the chain's stiffness and damping matrices are both
    ``(k+Kp) Lap`` and ``(c+Kd) Lap`` for the same graph Laplacian ``Lap`` of the N+1 masses, so its modes
    decouple. A mode with ``w2 = lam (k+Kp)/m`` and ``gam = lam (c+Kd)/m`` is stable iff
    ``dt gam < 2`` and ``dt^2 w2 + 2 dt gam < 4``; the top eigenvalue is ``lam = 2 - 2 cos(pi N/(N+1))``.
    Friction is a projection and only removes energy, so it does not change the bound.
    """
    d = model.dynamics
    lam = 2.0 - 2.0 * math.cos(math.pi * d.n_segments / (d.n_segments + 1))
    w2 = lam * (d.k + d.Kp) / d.m
    gam = lam * (d.c + d.Kd) / d.m
    # positive root of w2 h^2 + 2 gam h - 4 = 0, and the damping bound 2/gam
    h_mix = (-gam + math.sqrt(gam * gam + 4.0 * w2)) / w2 if w2 > 0 else math.inf
    h_damp = 2.0 / gam if gam > 0 else math.inf
    return min(h_mix, h_damp)


def validate(model: WormModel) -> None:
    """Raise :class:`PhysicsError` naming the first parameter outside its physical range."""
    d, g, s = model.dynamics, model.gait, model.sim
    _require(
        isinstance(d.n_segments, int) and d.n_segments >= 2, "dynamics.n_segments", "an integer >= 2", d.n_segments
    )
    for name, allowed, ok in (
        ("L0", "> 0", d.L0 > 0),
        ("m", "> 0", d.m > 0),
        ("beta", ">= 0", d.beta >= 0),
        ("g", ">= 0", d.g >= 0),
        ("k", ">= 0", d.k >= 0),
        ("c", ">= 0", d.c >= 0),
        ("mu", ">= 0", d.mu >= 0),
        ("Kp", ">= 0", d.Kp >= 0),
        ("Kd", ">= 0", d.Kd >= 0),
    ):
        value = getattr(d, name)
        _require(math.isfinite(value) and ok, f"dynamics.{name}", f"finite and {allowed}", value)
    _require(d.inactive in INACTIVE_MODES, "dynamics.inactive", " or ".join(INACTIVE_MODES), d.inactive)
    _require(d.masked_as in MASKED_MODES, "dynamics.masked_as", " or ".join(MASKED_MODES), d.masked_as)
    _require(
        d.friction_segment in FRICTION_SEGMENTS,
        "dynamics.friction_segment",
        " or ".join(FRICTION_SEGMENTS),
        d.friction_segment,
    )
    _require(
        isinstance(d.idle_gain, (int, float)) and math.isfinite(d.idle_gain) and 0 <= d.idle_gain <= 1,
        "dynamics.idle_gain",
        "a number in [0, 1] (0 = passive, 1 = locked)",
        d.idle_gain,
    )
    _require(g.phase in PHASE_MODES, "gait.phase", " or ".join(PHASE_MODES), g.phase)
    _require(math.isfinite(g.a) and 0 <= g.a < 1, "gait.a", "0 <= a < 1 (a >= 1 collapses the segment)", g.a)
    _require(math.isfinite(g.f) and g.f > 0, "gait.f", "finite and > 0", g.f)
    _require(g.dphi is None or math.isfinite(g.dphi), "gait.dphi", "a finite angle or null", g.dphi)
    _require(math.isfinite(s.dt) and s.dt > 0, "sim.dt", "> 0", s.dt)
    _require(s.warmup_cycles >= 0, "sim.warmup_cycles", ">= 0", s.warmup_cycles)
    _require(s.measure_cycles >= 1, "sim.measure_cycles", ">= 1", s.measure_cycles)
    _require(math.isfinite(s.trajectory_hz) and s.trajectory_hz > 0, "sim.trajectory_hz", "> 0", s.trajectory_hz)
    _require(s.threads is None or s.threads >= 1, "sim.threads", ">= 1 or null", s.threads)
    _require(s.steady in STEADY_MODES, "sim.steady", " or ".join(STEADY_MODES), s.steady)
    _require(math.isfinite(s.steady_rtol) and s.steady_rtol >= 0, "sim.steady_rtol", "finite and >= 0", s.steady_rtol)
    _require(math.isfinite(s.steady_atol) and s.steady_atol >= 0, "sim.steady_atol", "finite and >= 0", s.steady_atol)
    _require(s.dt <= s.measure_cycles / g.f / 2, "sim.dt", "at most half the measured window", s.dt)
    limit = critical_dt(model)
    if s.dt >= limit:
        raise PhysicsError(
            f"sim.dt={s.dt:g} is unstable for semi-implicit Euler with these gains: "
            f"allowed dt < {limit:.3g} s (stiffest mode, k+Kp={d.k + d.Kp:g} N/m, c+Kd={d.c + d.Kd:g} N s/m)"
        )
