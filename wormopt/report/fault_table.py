"""Table 3's fault columns (docs/model.md §10): per budget, how much the fastest configuration loses when its worst
actuator fails, and the most fault-tolerant configuration (the best worst case over single failures) beside it."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from wormopt.config.enumeration import DEFAULT_LIMIT
from wormopt.model import configuration
from wormopt.model.objective import FailedVelocities, single_failures
from wormopt.model.params import WormModel
from wormopt.report.pareto import row_constraint
from wormopt.simulator.faults import failure_is_idle, failure_source, table_failures
from wormopt.simulator.oracle import OracleTable
from wormopt.simulator.store import OracleStore

FAULT_COLUMNS = [
    "oracle_worst_failure_mps",  # the fastest configuration's velocity with its worst actuator failed [m/s]
    "oracle_failure_loss",  # 1 - that / its velocity: the share of its speed that failure costs
    "oracle_worst_segment",  # which actuator's failure that is (1-based; the first of equals)
    "tolerant_config",  # the configuration of the best worst case (ties: first in enumeration order)
    "tolerant_velocity_mps",  # its velocity, no failure [m/s]
    "tolerant_worst_failure_mps",  # its worst case [m/s]
    "tolerant_mean_failure_mps",  # its mean over single failures [m/s]
]


def fault_cells(
    table: OracleTable | None, fastest: object, source: FailedVelocities | None, budget: int | None
) -> dict[str, object]:
    """The FAULT_COLUMNS of one row: its constraint's ``table``, the fastest configuration, the failed velocities'
    ``source``; NaN where the row has no table. Under a budget of 1 no design survives a failure: the most tolerant
    is left empty."""
    cells: dict[str, object] = dict.fromkeys(FAULT_COLUMNS, math.nan)
    if table is None or source is None or not isinstance(fastest, str):
        return cells
    v = table.velocity(fastest)
    failed, _, segment = single_failures(configuration.parse(fastest, table.config.n_segments)[None])
    velocities = np.asarray(source(failed, segment), dtype=float)
    worst = float(velocities.min())
    cells.update(oracle_worst_failure_mps=worst, oracle_failure_loss=1.0 - worst / v if v > 0 else math.nan)
    cells["oracle_worst_segment"] = int(segment[int(np.argmin(velocities))]) + 1
    if budget != 1:
        fails = table.failures(source)
        i = int(np.argmax(fails.worst))
        cells.update(
            tolerant_config=table.config[i],
            tolerant_velocity_mps=float(table.velocity_mps[i]),
            tolerant_worst_failure_mps=float(fails.worst[i]),
            tolerant_mean_failure_mps=float(fails.mean[i]),
        )
    return cells


def with_faults(
    table3: pd.DataFrame,
    tables: dict[str, OracleTable],
    model: WormModel | None,
    store: OracleStore | None = None,
    limit: int = DEFAULT_LIMIT,
) -> pd.DataFrame:
    """Table 3 with FAULT_COLUMNS at its end, from each row's constraint table in ``tables`` (report.pareto's):
    failures are rows of the ``full`` table where it is there and a failure is idle, else
    :func:`~wormopt.simulator.faults.failure_source`'s. NaN where the runs' physics differ (``model`` None)."""
    out = table3.copy()
    rows = []
    full = tables.get("full")
    shared = (
        table_failures(full) if full is not None and model is not None and failure_is_idle(model.dynamics) else None
    )
    for _, r in table3.iterrows():
        if model is None:
            rows.append(fault_cells(None, None, None, None))
            continue
        c = row_constraint(r, model.n)
        table = tables.get(c.label)
        source = shared if shared is not None else failure_source(model, c, table, store, limit)
        rows.append(fault_cells(table, r["oracle_config"], source, c.budget))
    for column in FAULT_COLUMNS:
        out[column] = [row[column] for row in rows]
    return out
