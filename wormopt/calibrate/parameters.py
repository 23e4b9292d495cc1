"""The search space of a calibration: continuous model parameters with bounds, categorical model options.

A *point* is a dict ``{"gait.f": 1.3, "dynamics.inactive": "passive", ...}`` of dotted config keys.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from wormopt.config.calibrate import CalibrateConf
from wormopt.errors import ConfigError, PhysicsError
from wormopt.model.params import Dynamics, FrictionSegment, Gait, Inactive, MaskedAs, Phase, WormModel

# Categorical model options and their candidate values (docs/model.md §2 and 8), default first. Keys the model
# of this version lacks are refused with a one-line error when asked for.
OPTIONS: dict[str, tuple[str, ...]] = {
    "dynamics.inactive": Inactive.values(),
    "dynamics.masked_as": MaskedAs.values(),
    "dynamics.friction_segment": FrictionSegment.values(),
    "gait.phase": Phase.values(),
}

# Physical range of each continuous parameter: (low, high, low allowed, high allowed), docs/model.md §3 and 8.
# The search box must lie in it.
_POSITIVE = (0.0, math.inf, False, False)
_NONNEG = (0.0, math.inf, True, False)
PHYSICAL: dict[str, tuple[float, float, bool, bool]] = {
    "gait.f": _POSITIVE,
    "gait.a": (0.0, 1.0, True, False),  # a >= 1 collapses a segment
    "gait.dphi": (-math.inf, math.inf, False, False),
    "dynamics.idle_gain": (0.0, 1.0, True, True),
    "dynamics.L0": _POSITIVE,
    "dynamics.m": _POSITIVE,
    **{f"dynamics.{k}": _NONNEG for k in ("beta", "g", "k", "c", "mu", "Kp", "Kd")},
}
# a dynamics scalar without a bound in calibrate.bounds searches its box here, else [default / 4, default * 4]
DEFAULT_BOUNDS: dict[str, tuple[float, float]] = {"dynamics.idle_gain": (0.0, 1.0)}
DEFAULT_SPAN = 4.0


def _schema_fields() -> dict[str, Any]:
    """Dotted keys of the dynamics and gait sections -> their annotated types."""
    out: dict[str, Any] = {}
    for section, cls in (("dynamics", Dynamics), ("gait", Gait)):
        for f in fields(cls):
            out[f"{section}.{f.name}"] = f.type
    return out


@dataclass(frozen=True)
class Space:
    """Continuous ``params`` with ``bounds`` (low, high) each, categorical ``options`` with their values."""

    params: tuple[str, ...]
    bounds: tuple[tuple[float, float], ...]
    options: tuple[str, ...]
    values: tuple[tuple[str, ...], ...]

    def combinations(self) -> list[dict[str, str]]:
        """Every combination of option values, in table order (the first is all defaults)."""
        return [dict(zip(self.options, combo)) for combo in itertools.product(*self.values)]

    def to_unit(self, x: list[float]) -> list[float]:
        return [(v - lo) / (hi - lo) for v, (lo, hi) in zip(x, self.bounds)]

    def from_unit(self, u: Any) -> list[float]:
        """Unit-cube coordinates -> parameter values, clipped into the bounds."""
        return [lo + min(max(float(w), 0.0), 1.0) * (hi - lo) for w, (lo, hi) in zip(u, self.bounds)]


def value_of(model: WormModel, key: str) -> Any:
    """The model's value of a dotted key (``gait.f``)."""
    section, name = key.split(".")
    return getattr(getattr(model, section), name)


def build_space(settings: CalibrateConf, base: WormModel) -> Space:
    """Validate ``calibrate`` against the model's keys (a dynamics key's default box is around ``base``'s value);
    one-line :class:`ConfigError` otherwise."""
    known = _schema_fields()
    params = tuple(str(p) for p in settings.params)
    options = tuple(str(o) for o in settings.options)
    if not params and not options:
        raise ConfigError("calibrate.params=[] and calibrate.options=[]: nothing to fit, name at least one key")
    for key in params:
        if key in OPTIONS:
            raise ConfigError(f"calibrate.params has {key}: it is categorical, put it in calibrate.options")
        if key not in PHYSICAL or key not in known:
            allowed = ", ".join(k for k in PHYSICAL if k in known)
            raise ConfigError(f"calibrate.params has unknown key {key!r}: allowed {allowed}")
    for key in options:
        if key not in OPTIONS or key not in known:
            raise ConfigError(f"calibrate.options has unknown key {key!r}: allowed {', '.join(OPTIONS)}")
    if len(set(params)) < len(params) or len(set(options)) < len(options):
        raise ConfigError(f"calibrate.params={list(params)} calibrate.options={list(options)}: a key is repeated")
    bounds = tuple(box_of(base, key, settings.bounds, "calibrate") for key in params)
    if int(settings.max_evals) < 1:
        raise ConfigError(f"calibrate.max_evals={settings.max_evals} is out of range: allowed >= 1")
    for key in ("xtol", "ftol"):  # scipy's convergence tests (0: run to max_evals)
        tol = getattr(settings, key)
        if not (math.isfinite(tol) and tol >= 0):
            raise ConfigError(f"calibrate.{key}={tol} is out of range: allowed finite and >= 0")
    return Space(params, bounds, options, tuple(OPTIONS[o] for o in options))


def box_of(base: WormModel, key: str, bounds: Mapping[str, Any] | None, group: str) -> tuple[float, float]:
    """The search box of ``key``: ``bounds`` (nested like the config, ``{group}.bounds.gait.f=[lo,hi]``), else
    its default box (a dynamics key's around ``base``'s value); a one-line ConfigError unless it is a finite,
    nonempty box inside the key's PHYSICAL range."""
    section, name = key.split(".")
    given = (bounds or {}).get(section, {}) or {}
    if name in given:
        box = list(given[name])
        if len(box) != 2:
            raise ConfigError(f"{group}.bounds.{key}={box} is not a [low, high] pair")
        lo, hi = float(box[0]), float(box[1])
    elif key in DEFAULT_BOUNDS:
        lo, hi = DEFAULT_BOUNDS[key]
    else:
        default = value_of(base, key)
        if section != "dynamics" or default is None or float(default) <= 0:
            raise ConfigError(f"{group}.bounds.{key} is missing: give +{group}.bounds.{key}=[low,high]")
        lo, hi = float(default) / DEFAULT_SPAN, float(default) * DEFAULT_SPAN
    plo, phi, lo_ok, hi_ok = PHYSICAL[key]
    inside = (lo >= plo if lo_ok else lo > plo) and (hi <= phi if hi_ok else hi < phi)
    if not (math.isfinite(lo) and math.isfinite(hi) and inside and lo < hi):
        rng = f"{'[' if lo_ok else '('}{plo:g}, {phi:g}{']' if hi_ok else ')'}"
        raise ConfigError(
            f"{group}.bounds.{key}=[{lo:g}, {hi:g}] is not physical: allowed low < high, finite, within {rng}"
        )
    return lo, hi


def start_point(base: WormModel, space: Space) -> list[float]:
    """The base model's parameter values (``gait.dphi`` null is its phase step), clipped into the bounds."""
    out = []
    for key, (lo, hi) in zip(space.params, space.bounds):
        value = base.gait.phase_step(base.n) if key == "gait.dphi" else value_of(base, key)
        out.append(min(max(float(value), lo), hi))
    return out


def model_at(base: WormModel, point: dict[str, Any]) -> WormModel:
    """The base model with the point's keys set; :class:`PhysicsError` if it is not physical."""
    try:
        return base.with_(**nested(point))
    except TypeError as exc:  # a key the dataclass lacks, or a value validation cannot compare
        raise PhysicsError(str(exc)) from exc


def nested(point: dict[str, Any]) -> dict[str, Any]:
    """``{"gait.f": 1.3}`` -> ``{"gait": {"f": 1.3}}``, sections and keys in the point's order; a key without a
    section (``config``) stays at the top."""
    out: dict[str, Any] = {}
    for key, value in point.items():
        if "." not in key:
            out[key] = value
            continue
        section, name = key.split(".")
        out.setdefault(section, {})[name] = value
    return out
