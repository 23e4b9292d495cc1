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

COLUMNS = ["config", "n_active", "velocity_mps", "drift"]


@dataclass(frozen=True)
class OracleTable:
    """One row per allowed configuration, in enumeration order; velocities and drifts in m/s, (R,)."""

    config: list[str]
    n_active: np.ndarray
    velocity_mps: np.ndarray
    drift: np.ndarray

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
        for c, k, v, d in zip(self.config, self.n_active.tolist(), self.velocity_mps.tolist(), self.drift.tolist()):
            out.write(f"{c},{k},{v:.9g},{d:.9g}\n")
        return out.getvalue()

    def to_frame(self):  # -> pandas.DataFrame
        import pandas as pd

        return pd.DataFrame(
            {"config": self.config, "n_active": self.n_active, "velocity_mps": self.velocity_mps, "drift": self.drift},
            columns=COLUMNS,
        )


def enumerate_velocities(model: WormModel, constraint: Constraint) -> OracleTable:
    """Simulate every configuration ``constraint`` allows (MODEL.md 4)."""
    active = constraint.configurations()
    steady = Simulator(model, constraint.mask_vector()).steady_state(active)
    return OracleTable(
        [configuration.format(row) for row in active], active.sum(axis=1).astype(int), steady.velocity, steady.drift
    )
