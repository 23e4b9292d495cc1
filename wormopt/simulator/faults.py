"""Where the velocities of failed configurations come from (docs/model.md §10): an oracle table's rows, or the
simulator.

A failed actuator behaves as ``dynamics.masked_as`` says. Where that is how an unchosen segment behaves (the
default, ``masked_as=inactive``), the configuration with actuator j failed is the configuration without j: a row of
the oracle's table of one actuator fewer (:func:`table_failures`). Otherwise segment j is simulated as masked
(:func:`simulate_failures`: one simulator per failed segment), and the answer is not any table's row.
"""

from __future__ import annotations

import numpy as np

from wormopt.config.enumeration import DEFAULT_LIMIT
from wormopt.model.constraint import Constraint
from wormopt.model.objective import FailedVelocities
from wormopt.model.params import Dynamics, WormModel
from wormopt.simulator.answer import answer_key
from wormopt.simulator.configs import Configurations
from wormopt.simulator.oracle import OracleTable
from wormopt.simulator.store import OracleStore


def failure_is_idle(dynamics: Dynamics) -> bool:
    """Whether a failed (masked) actuator behaves like an unchosen one: ``masked_as=inactive``, or an idle actuator
    that gives no force anyway (``inactive=passive`` or ``idle_gain=0``), as the simulator's gains say."""
    idle_gain = 0.0 if dynamics.inactive == "passive" else float(dynamics.idle_gain)
    return dynamics.masked_as == "inactive" or idle_gain == 0.0


def _keys(configs: Configurations) -> np.ndarray:
    """One opaque key per row (the packed bytes), comparable and sortable."""
    bits = np.ascontiguousarray(configs.bits)
    return bits.view(np.dtype((np.void, bits.shape[1]))).reshape(-1)


def table_failures(table: OracleTable) -> FailedVelocities:
    """Failed configurations' velocities as rows of ``table`` (which must hold them: KeyError otherwise), for
    physics where :func:`failure_is_idle`. One sort of the table, then a binary search per row asked."""
    keys = _keys(table.config)
    order = np.argsort(keys, kind="stable")
    sorted_keys = keys[order]

    def lookup(failed: np.ndarray, segment: np.ndarray) -> np.ndarray:
        asked = _keys(Configurations.from_active(np.atleast_2d(failed)))
        at = np.minimum(np.searchsorted(sorted_keys, asked), len(sorted_keys) - 1)
        found = sorted_keys[at] == asked if len(sorted_keys) else np.zeros(len(asked), dtype=bool)
        if not found.all():
            missing = Configurations.from_active(np.atleast_2d(failed)[~found][:1])[0]
            raise KeyError(f"failed configuration {missing} is not in the table")
        return table.velocity_mps[order[at]]

    return lookup


class FailureSimulator:
    """Failed configurations' velocities simulated, remembered per (configuration, failed segment): where the failure
    is idle (:func:`failure_is_idle`) by the constraint's simulator (the key is the configuration alone), else by one
    with the failed segment masked too. ``simulated`` counts the distinct simulations."""

    def __init__(self, model: WormModel, masked: np.ndarray) -> None:
        self.model = model
        self.masked = np.asarray(masked, dtype=bool)
        self.idle = failure_is_idle(model.dynamics)
        self.known: dict[tuple[bytes, int], float] = {}
        self._sims: dict[int, object] = {}

    @property
    def simulated(self) -> int:
        return len(self.known)

    def key(self, failed_row: np.ndarray, segment: int) -> tuple[bytes, int]:
        """The memo key of one failed configuration: idle failures share the unfailed physics (segment -1)."""
        return np.packbits(failed_row).tobytes(), -1 if self.idle else int(segment)

    def _simulator(self, segment: int):  # -> Simulator; numba only imported to simulate
        from wormopt.simulator.engine import Simulator

        if segment not in self._sims:
            masked = self.masked.copy()
            if segment >= 0:
                masked[segment] = True
            self._sims[segment] = Simulator(self.model, masked)
        return self._sims[segment]

    def __call__(self, failed: np.ndarray, segment: np.ndarray) -> np.ndarray:
        failed = np.atleast_2d(np.asarray(failed, dtype=bool))
        keys = [self.key(row, int(j)) for row, j in zip(failed, segment)]
        new: dict[tuple[bytes, int], int] = {}
        for i, k in enumerate(keys):
            if k not in self.known and k not in new:
                new[k] = i
        for j in sorted({k[1] for k in new}):  # one batched call per failed segment's physics
            rows = [i for k, i in new.items() if k[1] == j]
            v = self._simulator(j).steady_state(failed[rows]).velocity
            for i, vel in zip(rows, v.tolist()):
                self.known[keys[i]] = vel
        return np.array([self.known[k] for k in keys], dtype=float)


def failure_source(
    model: WormModel,
    constraint: Constraint,
    table: OracleTable | None = None,
    store: OracleStore | None = None,
    limit: int = DEFAULT_LIMIT,
) -> FailedVelocities:
    """The oracle's source of failed velocities for ``constraint`` (not charged: the answer key's own cost). Where
    failures are idle: ``table`` itself without a budget (it holds every configuration minus one actuator), else the
    answer key of one actuator fewer (from ``store``, or enumerated within ``limit``); otherwise, or over the limit,
    simulated."""
    if failure_is_idle(model.dynamics):
        if constraint.budget is None and table is not None:
            return table_failures(table)
        if constraint.budget is not None and constraint.budget > 1:
            fewer = Constraint(constraint.n_segments, constraint.budget - 1, constraint.masked)
            smaller = answer_key(model, fewer, store, limit)
            if smaller is not None:
                return table_failures(smaller)
    return FailureSimulator(model, constraint.mask_vector())
