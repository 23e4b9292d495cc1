"""Constraints on a configuration: a budget of active actuators and a set of masked segments."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wormopt.errors import ConfigError
from wormopt.model import configuration


@dataclass(frozen=True)
class Constraint:
    """``budget``: exactly that many active segments (None = any); ``masked``: 1-based unavailable segments."""

    n_segments: int
    budget: int | None = None
    masked: frozenset[int] = frozenset()

    def __post_init__(self) -> None:
        n = self.n_segments
        bad = sorted(s for s in self.masked if not 1 <= s <= n)
        if bad:
            raise ConfigError(f"mask.segments has {bad}: segments are numbered 1..{n}")
        if len(self.masked) == n:
            raise ConfigError(f"mask.segments masks all {n} segments: at least one must stay free to carry an actuator")
        if self.budget is not None:
            if not 1 <= self.budget <= n:
                raise ConfigError(f"budget={self.budget} is out of range: allowed 1..{n} or null")
            free = self.free
            if self.budget > free:
                raise ConfigError(
                    f"budget={self.budget} is infeasible with mask.segments={sorted(self.masked)}: "
                    f"only {free} segments are available"
                )

    @property
    def free(self) -> int:
        """Segments that may carry an actuator: those not masked."""
        return self.n_segments - len(self.masked)

    @property
    def count(self) -> int:
        """How many configurations the constraint allows, without enumerating them: C(free, budget), or
        2^free without a budget."""
        return 2**self.free if self.budget is None else math.comb(self.free, self.budget)

    @property
    def label(self) -> str:
        """Short stable name: ``full``, ``budget=3``, ``mask=6,7``, ``budget=3,mask=6,7``."""
        parts = []
        if self.budget is not None:
            parts.append(f"budget={self.budget}")
        if self.masked:
            parts.append("mask=" + ",".join(str(s) for s in sorted(self.masked)))
        return ",".join(parts) or "full"

    def allows(self, active: np.ndarray) -> bool:
        active = np.asarray(active, dtype=bool)
        if any(active[s - 1] for s in self.masked):
            return False
        return self.budget is None or int(active.sum()) == self.budget

    def configurations(self) -> np.ndarray:
        """Every allowed configuration, boolean (n_configs, N)."""
        return configuration.enumerate_configs(self.n_segments, self.masked, self.budget)

    def mask_vector(self) -> np.ndarray:
        """Boolean (N,), True where the segment is masked."""
        out = np.zeros(self.n_segments, dtype=bool)
        out[[s - 1 for s in self.masked]] = True
        return out
