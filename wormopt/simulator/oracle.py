"""The exhaustive oracle: every configuration a constraint allows, simulated, ranked."""

from __future__ import annotations

import numpy as np
import pandas as pd

from wormopt.model import configuration
from wormopt.model.constraint import Constraint
from wormopt.model.params import WormModel
from wormopt.simulator.engine import Simulator

COLUMNS = ["config", "n_active", "velocity_mps", "drift"]


def enumerate_velocities(model: WormModel, constraint: Constraint) -> pd.DataFrame:
    """One row per allowed configuration: ``config, n_active, velocity_mps, drift`` (m/s)."""
    active = constraint.configurations()
    steady = Simulator(model, constraint.mask_vector()).steady_state(active)
    return pd.DataFrame({
        "config": [configuration.format(row) for row in active],
        "n_active": active.sum(axis=1).astype(int),
        "velocity_mps": steady.velocity,
        "drift": steady.drift,
    }, columns=COLUMNS)


def best_per_budget(table: pd.DataFrame) -> pd.DataFrame:
    """The fastest configuration for each number of active segments (ties: first in enumeration order),
    with pattern words, sorted by ``n_active``."""
    best = table.loc[table.groupby("n_active", sort=True)["velocity_mps"].idxmax()].reset_index(drop=True)
    patterns = [configuration.pattern(configuration.parse(c, len(c))) for c in best["config"]]
    best["pattern"] = [p.words() for p in patterns]
    return best


def optimum(table: pd.DataFrame) -> tuple[str, float]:
    """The single best configuration and its velocity [m/s]."""
    row = table.loc[table["velocity_mps"].idxmax()]
    return str(row["config"]), float(row["velocity_mps"])
