"""A target's rows as the model sees them: a constraint (or one configuration) and a measured velocity."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wormopt.config.calibrate import TargetConf
from wormopt.errors import ConfigError
from wormopt.model import configuration
from wormopt.model.constraint import Constraint

SIDES = ("posterior", "anterior", "central")


@dataclass(frozen=True)
class Target:
    """One row: the model's number is the best velocity over ``configs`` (the oracle restricted to the
    constraint), or the one configuration's velocity. ``configs`` is boolean (R, N), enumeration order."""

    label: str
    constraint: Constraint
    configs: np.ndarray
    velocity_mps: float
    weight: float
    pattern: str | None
    side: str | None


def pattern_match(target: Target, active: np.ndarray) -> bool | None:
    """Does the model's configuration (N,) fit the row? A ``pattern`` written as a configuration
    (``..XXX``) must be equal; else ``side`` is checked (:func:`side_matches`); None: nothing to check."""
    n = active.size
    text = (target.pattern or "").strip()
    if len(text) == n and not set(text) - {configuration.ACTIVE, configuration.INACTIVE}:
        return configuration.format(active) == text
    return side_matches(target.side, active)


def side_matches(side: str | None, active: np.ndarray) -> bool | None:
    """Does a configuration (N,) sit where ``side`` says? posterior: bias > 0, anterior: bias < 0,
    central: |bias| <= 0.1 (bias as in :func:`configuration.pattern`); None when there is nothing to check."""
    if side is None:
        return None
    bias = configuration.pattern(active).posterior_bias
    return bias > 0 if side == "posterior" else bias < 0 if side == "anterior" else abs(bias) <= 0.1


def load_targets(target: TargetConf, n_segments: int) -> tuple[str, list[Target]]:
    """The target's name and rows, validated; one-line :class:`ConfigError` for a bad row."""
    if not target.rows:
        raise ConfigError(f"target={target.name} has no rows: list constraints with velocity_mps")
    out, labels = [], set()
    for i, row in enumerate(target.rows):
        key = f"target.rows[{i}]"
        velocity = float(row.velocity_mps)
        if not math.isfinite(velocity) or velocity == 0:
            raise ConfigError(f"{key}.velocity_mps={velocity}: needs a finite nonzero velocity (relative error)")
        weight = float(row.weight)
        if not math.isfinite(weight) or weight < 0:
            raise ConfigError(f"{key}.weight={weight}: allowed finite and >= 0")
        side = row.side
        if side is not None and side not in SIDES:
            raise ConfigError(f"{key}.side={side!r}: allowed {', '.join(SIDES)} or null")
        budget = row.budget
        constraint = Constraint(n_segments, None if budget is None else int(budget), frozenset(map(int, row.mask)))
        if row.config is not None:
            active = configuration.parse(row.config, n_segments)
            if not constraint.allows(active):
                raise ConfigError(f"{key}.config={row.config} violates its constraint {constraint.label}")
            configs, label = active[None, :], f"config={row.config}"
        else:
            configs, label = constraint.configurations(), constraint.label
        label = str(row.name) if row.name is not None else label
        if label in labels:
            raise ConfigError(f"{key} repeats the row {label!r}: give it a distinct name")
        labels.add(label)
        out.append(Target(label, constraint, configs, velocity, weight, row.pattern, side))
    return str(target.name), out
