"""The exhaustive oracle: every configuration a constraint allows, simulated, ranked.

Plain numpy, no pandas: ``wormopt oracle`` stays quick to start (``OracleTable.to_frame()`` for pandas).
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np

from wormopt.model import configuration
from wormopt.model.constraint import Constraint
from wormopt.model.params import WormModel
from wormopt.simulator.engine import Simulator

COLUMNS = ["config", "n_active", "velocity_mps", "drift", "power_w", "abs_power_w", "cost_of_transport"]


@dataclass(frozen=True)
class OracleTable:
    """One row per allowed configuration, in enumeration order, each column (R,): velocities and drifts [m/s],
    mean positive and mean absolute actuator power [W], cost of transport [-] (NaN where v <= 0; MODEL.md 9)."""

    config: list[str]
    n_active: np.ndarray
    velocity_mps: np.ndarray
    drift: np.ndarray
    power_w: np.ndarray
    abs_power_w: np.ndarray
    cost_of_transport: np.ndarray

    def __len__(self) -> int:
        return len(self.config)

    def optimum(self) -> tuple[str, float]:
        """The single best configuration and its velocity (ties: first in enumeration order)."""
        i = int(np.argmax(self.velocity_mps))
        return self.config[i], float(self.velocity_mps[i])

    def velocities(self) -> dict[str, float]:
        return dict(zip(self.config, self.velocity_mps.tolist()))

    def best_per_budget(self) -> list[dict]:
        """The fastest configuration per number of active segments, with pattern words, by n_active."""
        rows = []
        for k in np.unique(self.n_active):
            idx = np.flatnonzero(self.n_active == k)
            i = int(idx[np.argmax(self.velocity_mps[idx])])
            words = configuration.pattern(configuration.parse(self.config[i], len(self.config[i]))).words()
            rows.append(
                {
                    "n_active": int(k),
                    "config": self.config[i],
                    "velocity_mps": float(self.velocity_mps[i]),
                    "drift": float(self.drift[i]),
                    "pattern": words,
                }
            )
        return rows

    def to_csv(self) -> str:
        out = io.StringIO()
        out.write(",".join(COLUMNS) + "\n")
        numbers = zip(*(getattr(self, name).tolist() for name in COLUMNS[2:]))
        for c, k, row in zip(self.config, self.n_active.tolist(), numbers):
            out.write(f"{c},{k}," + ",".join(f"{x:.9g}" for x in row) + "\n")  # NaN is written as nan
        return out.getvalue()

    def to_frame(self):  # -> pandas.DataFrame
        import pandas as pd

        return pd.DataFrame({name: getattr(self, name) for name in COLUMNS}, columns=COLUMNS)


def enumerate_velocities(model: WormModel, constraint: Constraint) -> OracleTable:
    """Simulate every configuration ``constraint`` allows (MODEL.md 4)."""
    active = constraint.configurations()
    steady = Simulator(model, constraint.mask_vector()).steady_state(active)
    return OracleTable(
        [configuration.format(row) for row in active],
        active.sum(axis=1).astype(int),
        steady.velocity,
        steady.drift,
        steady.power_w,
        steady.abs_power_w,
        steady.cost_of_transport,
    )
