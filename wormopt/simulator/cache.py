"""Steady states per configuration, computed once: the simulator is deterministic, so a cached value is
exact (docs/model.md §6). One simulation per configuration gives its velocity and its energy (docs/model.md §9)."""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import numpy as np

from wormopt.model import configuration
from wormopt.simulator.engine import Simulator, SteadyState

STEADY_FIELDS = tuple(f.name for f in fields(SteadyState))


class VelocityCache:
    """``velocities(active (B, N)) -> (B,)`` m/s and ``states(active) -> SteadyState`` of (B,) rows,
    simulating only configurations not seen before, all of them in one batched call.

    ``values`` maps a configuration string to its velocity (it may be filled from elsewhere, e.g. an oracle
    table: the same simulator gives the same numbers); ``steady`` to its whole steady-state row.
    """

    def __init__(self, simulator: Simulator) -> None:
        self.simulator = simulator
        self.values: dict[str, float] = {}
        self.steady: dict[str, tuple[Any, int]] = {}  # configuration -> (the batch's SteadyState, its row)
        self.simulated = 0  # configurations actually simulated (the rest were hits)

    def _simulate(self, keys: list[str], n: int) -> None:
        rows = np.array([configuration.parse(k, n) for k in keys])
        steady = self.simulator.steady_state(rows)
        for i, (key, v) in enumerate(zip(keys, steady.velocity)):
            self.values[key] = float(v)
            self.steady[key] = (steady, i)
        self.simulated += len(keys)

    def velocities(self, active: np.ndarray) -> np.ndarray:
        active = np.atleast_2d(np.asarray(active, dtype=bool))
        keys = [configuration.format(row) for row in active]
        missing = sorted({k for k in keys if k not in self.values})
        if missing:
            self._simulate(missing, active.shape[1])
        return np.array([self.values[k] for k in keys])

    def states(self, active: np.ndarray) -> SteadyState:
        """Steady states (each field (B,)) of configurations (B, N). New configurations go through
        ``self.velocities`` (so whatever wraps it, e.g. training's cap on evaluations, sees them); a
        configuration whose velocity came from elsewhere without its row is simulated once more here."""
        active = np.atleast_2d(np.asarray(active, dtype=bool))
        self.velocities(active)
        keys = [configuration.format(row) for row in active]
        unknown = sorted({k for k in keys if k not in self.steady})
        if unknown:
            self._simulate(unknown, active.shape[1])
        columns = {
            name: np.array([float(getattr(self.steady[k][0], name)[self.steady[k][1]]) for k in keys])
            for name in STEADY_FIELDS
        }
        return SteadyState(**columns)
