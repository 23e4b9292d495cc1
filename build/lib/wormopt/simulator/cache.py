"""Steady-state velocities per configuration, computed once: the simulator is deterministic, so a
cached value is exact (MODEL.md 6)."""

from __future__ import annotations

import numpy as np

from wormopt.model import configuration
from wormopt.simulator.engine import Simulator


class VelocityCache:
    """``velocities(active (B, N)) -> (B,)`` m/s, simulating only configurations not seen before,
    all of them in one batched call."""

    def __init__(self, simulator: Simulator) -> None:
        self.simulator = simulator
        self.values: dict[str, float] = {}
        self.simulated = 0  # configurations actually simulated (the rest were hits)

    def velocities(self, active: np.ndarray) -> np.ndarray:
        active = np.atleast_2d(np.asarray(active, dtype=bool))
        keys = [configuration.format(row) for row in active]
        missing = sorted({k for k in keys if k not in self.values})
        if missing:
            rows = np.array([configuration.parse(k, active.shape[1]) for k in missing])
            for key, v in zip(missing, self.simulator.steady_state(rows).velocity):
                self.values[key] = float(v)
            self.simulated += len(missing)
        return np.array([self.values[k] for k in keys])
