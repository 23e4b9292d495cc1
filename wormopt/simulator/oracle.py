"""The exhaustive oracle: every configuration a constraint allows, simulated, ranked.

Plain numpy, no pandas, and the simulator (numba) only imported to simulate: ``wormopt oracle`` stays quick to
start, and answers from the store without numba (``OracleTable.to_frame()`` for pandas). The
configuration column is packed (:class:`~wormopt.simulator.configs.Configurations`, ceil(N/8) bytes a row), so a
table of 16.8 M rows (N = 24) fits in about 0.9 GB: look rows up (:meth:`OracleTable.row`) rather than building
a dict of strings (:meth:`OracleTable.velocities`) for a big table.
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable, Iterable, Iterator, MutableMapping
from dataclasses import dataclass
from itertools import chain, combinations, islice
from typing import TYPE_CHECKING

import numpy as np

from wormopt.config.enumeration import DEFAULT_LIMIT
from wormopt.errors import ConfigError
from wormopt.model import configuration
from wormopt.model.constraint import Constraint
from wormopt.model.objective import FailedVelocities, Failures, Objective, failures
from wormopt.model.params import WormModel
from wormopt.simulator.configs import Configurations, row_bytes

if TYPE_CHECKING:
    from wormopt.simulator.engine import SteadyState
    from wormopt.simulator.store import OracleStore

COLUMNS = ["config", "n_active", "velocity_mps", "drift", "power_w", "abs_power_w", "cost_of_transport"]
CSV_ROWS = 65536  # lines formatted at a time when a table is written as CSV


@dataclass(frozen=True)
class OracleTable:
    """One row per allowed configuration, in enumeration order, each column (R,): velocities and drifts [m/s],
    mean positive and mean absolute actuator power [W], cost of transport [-] (NaN where v <= 0; docs/model.md §9).
    ``config`` is packed (:class:`Configurations`); a list of strings given in its place is packed on the way in."""

    config: Configurations
    n_active: np.ndarray
    velocity_mps: np.ndarray
    drift: np.ndarray
    power_w: np.ndarray
    abs_power_w: np.ndarray
    cost_of_transport: np.ndarray

    def __post_init__(self) -> None:
        if not isinstance(self.config, Configurations):
            object.__setattr__(self, "config", Configurations.from_strings(self.config))

    def __len__(self) -> int:
        return len(self.config)

    @classmethod
    def of(cls, active: np.ndarray, steady: SteadyState) -> OracleTable:
        """The rows of simulated configurations ``active`` (B, N) bool, in that order, from their ``steady``
        state (:meth:`Simulator.steady_state`, each field (B,))."""
        return cls(
            Configurations.from_active(active),  # packed as it comes: no string per row
            active.sum(axis=1).astype(int),
            steady.velocity,
            steady.drift,
            steady.power_w,
            steady.abs_power_w,
            steady.cost_of_transport,
        )

    def row(self, config: str) -> int:
        """The row of configuration string ``config``; ValueError if the table does not hold it. Compares packed
        rows: no string per row is made."""
        return self.config.index(config)

    def velocity(self, config: str) -> float:
        """The steady-state velocity [m/s] of ``config`` (ValueError if the table does not hold it)."""
        return float(self.velocity_mps[self.row(config)])

    def take(self, rows: np.ndarray) -> OracleTable:
        """The sub-table of ``rows`` (integer indices, or a boolean mask (R,)), in that order."""
        return OracleTable(self.config[rows], *(getattr(self, name)[rows] for name in COLUMNS[1:]))

    def optimum(self) -> tuple[str, float]:
        """The single best configuration and its velocity (ties: first in enumeration order)."""
        i = int(np.argmax(self.velocity_mps))
        return self.config[i], float(self.velocity_mps[i])

    def energy(self, config: str) -> dict[str, float | None]:
        """docs/model.md §9 of one configuration: P+, |P| [W], cost of transport (None where it does not advance)."""
        i = self.row(config)
        cot = float(self.cost_of_transport[i])
        return {
            "power_w": float(self.power_w[i]),
            "abs_power_w": float(self.abs_power_w[i]),
            "cost_of_transport": cot if np.isfinite(cot) else None,
        }

    def velocities(self) -> dict[str, float]:
        """configuration -> velocity [m/s] of every row: one string per row, about 150 bytes each. For a small
        table; :meth:`velocity_map` looks rows up instead."""
        return dict(zip(self.config, self.velocity_mps.tolist()))

    def velocity_map(self) -> TableVelocities:
        """configuration -> velocity [m/s] as a mapping that looks rows up (no string per row)."""
        return TableVelocities(self)

    def failures(self, failed: FailedVelocities) -> Failures:
        """Every row's worst and mean velocity under single actuator failures (docs/model.md §10), the failed
        configurations' velocities from ``failed`` (:mod:`wormopt.simulator.faults`)."""
        return failures(self.config.active(), self.velocity_mps, failed)

    def scores(self, objective: Objective, failed: FailedVelocities | None = None) -> np.ndarray:
        """Every row's score (R,) under ``objective`` (:mod:`wormopt.model.objective`, to maximise); ``failed``
        is required by objectives that read failures (fault_tolerant)."""
        fails = self.failures(failed) if objective.needs_failures and failed is not None else None
        return objective.score(self.velocity_mps, self.power_w, self.n_active, self.cost_of_transport, fails)

    def best(self, objective: Objective, failed: FailedVelocities | None = None) -> tuple[str, float, float]:
        """The best configuration under ``objective``, its velocity [m/s] and its score (ties: first in
        enumeration order)."""
        score = self.scores(objective, failed)
        i = int(np.argmax(score))
        return self.config[i], float(self.velocity_mps[i]), float(score[i])

    def ranked(self, objective: Objective, failed: FailedVelocities | None = None, top: int = 1) -> list[str]:
        """The ``top`` best configurations under ``objective``, best first (ties: first in enumeration order, so
        the first is :meth:`best`'s)."""
        order = np.argsort(-self.scores(objective, failed), kind="stable")[:top]
        return [self.config[int(i)] for i in order]

    def best_per_budget(self, objective: Objective | None = None, failed: FailedVelocities | None = None) -> list[dict]:
        """The best configuration per number of active segments, with pattern words, by n_active: the fastest,
        or with ``objective`` the best by its score (the row then has ``score``, P+ [W] and COT too; under
        fault_tolerant also ``mean_failure_velocity_mps``, the mean over its failures beside the worst, the score)."""
        fails = None
        if objective is not None and objective.needs_failures and failed is not None:
            fails = self.failures(failed)
        rank = self.velocity_mps
        if objective is not None:
            rank = objective.score(self.velocity_mps, self.power_w, self.n_active, self.cost_of_transport, fails)
        rows = []
        for k in np.unique(self.n_active):
            idx = np.flatnonzero(self.n_active == k)
            i = int(idx[np.argmax(rank[idx])])
            words = configuration.pattern(configuration.parse(self.config[i], self.config.n_segments)).words()
            rows.append(
                {
                    "n_active": int(k),
                    "config": self.config[i],
                    "velocity_mps": float(self.velocity_mps[i]),
                    "drift": float(self.drift[i]),
                    "pattern": words,
                    **({} if objective is None else {"score": float(rank[i]), **self.energy(self.config[i])}),
                    **({} if fails is None else {"mean_failure_velocity_mps": float(fails.mean[i])}),
                }
            )
        return rows

    def csv_blocks(self, rows: int = CSV_ROWS) -> Iterator[str]:
        """The table as CSV (header, then one line per row), in pieces of at most ``rows`` lines, so a file
        of a million rows is written without holding all of its text."""
        yield ",".join(COLUMNS) + "\n"
        for lo in range(0, len(self), rows):
            out = io.StringIO()
            hi = min(lo + rows, len(self))
            numbers = zip(*(getattr(self, name)[lo:hi].tolist() for name in COLUMNS[2:]))
            for c, k, row in zip(self.config.strings(lo, hi), self.n_active[lo:hi].tolist(), numbers):
                out.write(f"{c},{k}," + ",".join(f"{x:.9g}" for x in row) + "\n")  # NaN is written as nan
            yield out.getvalue()

    def to_csv(self) -> str:
        return "".join(self.csv_blocks())

    def to_frame(self):  # -> pandas.DataFrame
        import pandas as pd

        columns = {name: getattr(self, name) for name in COLUMNS[1:]}
        return pd.DataFrame({"config": self.config.strings(), **columns}, columns=COLUMNS)


class TableVelocities(MutableMapping[str, float]):
    """configuration string -> velocity [m/s]: a table's rows, looked up (:meth:`OracleTable.row`), and any
    configuration set here beside them (kept in a small dict). No string per row of the table is made; the rows
    looked up are remembered (a policy picks few distinct configurations), so each costs one pass over the table."""

    def __init__(self, table: OracleTable) -> None:
        self.table = table
        self.extra: dict[str, float] = {}
        self._found: dict[str, float] = {}  # table rows looked up before

    def __getitem__(self, config: str) -> float:
        if config in self.extra:
            return self.extra[config]
        if config not in self._found:
            i = self.table.config.find(config)
            if i < 0:
                raise KeyError(config)
            self._found[config] = float(self.table.velocity_mps[i])
        return self._found[config]

    def __setitem__(self, config: str, velocity: float) -> None:
        if config not in self.extra:
            try:
                known = self[config]  # a row of the table
            except KeyError:
                known = None
            if known is not None:
                if velocity != known:  # the table's numbers are exact (docs/model.md §6): not replaced
                    raise ValueError(f"{config} is in the oracle's table at {known} m/s, not {velocity}")
                return
        self.extra[config] = velocity

    def __delitem__(self, config: str) -> None:
        del self.extra[config]  # the table's rows stay

    def __iter__(self) -> Iterator[str]:
        yield from self.table.config
        yield from self.extra

    def __len__(self) -> int:
        return len(self.table) + len(self.extra)


CHUNK_ROWS = 65536  # configurations simulated per batch: bounds memory for any N (about 100 MB of state at N = 40)


def check_count(constraint: Constraint, limit: int = DEFAULT_LIMIT) -> int:
    """``constraint.count``; a one-line ConfigError when it exceeds ``limit``."""
    count = constraint.count
    if count > limit:
        raise ConfigError(
            f"constraint {constraint.label} with n_segments={constraint.n_segments} allows {count:,} configurations, "
            f"over the oracle's limit of {limit:,}: use a search method, a budget, or a higher limit"
        )
    return count


def shard_range(total: int, shard: tuple[int, int] | None) -> tuple[int, int]:
    """Rows ``lo..hi-1`` of an enumeration of ``total`` configurations that shard ``(i, n)`` computes: the
    i-th of n contiguous slices, sizes differing by at most one (None: all of them)."""
    if shard is None:
        return 0, total
    i, n = shard
    if not (isinstance(i, int) and isinstance(n, int) and n >= 1 and 0 <= i < n):
        raise ConfigError(f"shard={shard!r} is not a shard: allowed (i, n) with 0 <= i < n")
    return i * total // n, (i + 1) * total // n


def check_shard(constraint: Constraint, limit: int, shard: tuple[int, int] | None) -> tuple[int, int]:
    """:func:`shard_range` of ``constraint``'s enumeration; the limit applies per shard, so a one-line
    ConfigError when the shard (the whole enumeration for None) holds more than ``limit`` configurations."""
    if shard is None:
        return 0, check_count(constraint, limit)
    total = constraint.count
    lo, hi = shard_range(total, shard)
    if hi - lo > limit:
        raise ConfigError(
            f"shard {shard[0]} of {shard[1]} of constraint {constraint.label} with n_segments={constraint.n_segments} "
            f"holds {hi - lo:,} of {total:,} configurations, over the oracle's limit of {limit:,} per shard: "
            "use more oracle.shards, a budget, or a higher limit"
        )
    return lo, hi


def iter_configurations(constraint: Constraint, lo: int, hi: int, chunk: int = CHUNK_ROWS) -> Iterator[np.ndarray]:
    """Rows lo..hi-1 of ``constraint.configurations()`` (same order), as boolean (<= chunk, N) arrays, streamed."""
    n = constraint.n_segments
    free = [j for j in range(n) if j + 1 not in constraint.masked]
    counts = range(len(free) + 1) if constraint.budget is None else [constraint.budget]
    pieces = []  # per number of active segments, the slice of its combinations inside lo..hi (whole blocks skipped)
    start = 0
    for k in counts:
        size = math.comb(len(free), k)
        a, b = max(lo, start), min(hi, start + size)
        if a < b:
            pieces.append(islice(combinations(free, k), a - start, b - start))
        start += size
    chosen = chain.from_iterable(pieces)
    while True:
        block = list(islice(chosen, chunk))
        if not block:
            return
        rows = np.zeros((len(block), n), dtype=bool)
        for r, segments in enumerate(block):
            rows[r, list(segments)] = True
        yield rows


def enumerate_velocities(
    model: WormModel,
    constraint: Constraint,
    *,
    limit: int = DEFAULT_LIMIT,
    shard: tuple[int, int] | None = None,
    progress: Callable[[int, int], None] | None = None,
    store: OracleStore | None = None,
    chunk: int = CHUNK_ROWS,
) -> OracleTable:
    """Simulate every configuration ``constraint`` allows (docs/model.md §4), streamed in chunks of ``chunk`` rows.

    Refuses (ConfigError) when the constraint allows more than ``limit`` configurations (with ``shard``: when
    the shard holds more). ``shard=(i, n)`` computes only the i-th of n disjoint, contiguous slices of the
    enumeration order (:func:`merge` joins them).
    ``progress(done, total)`` is called after each chunk, with counts of this shard's configurations.
    ``store``: an :class:`OracleStore`; a table it holds for the same physics, constraint and shard is read
    instead of simulated, and a simulated one is written to it. The entry is locked while it is simulated,
    so concurrent jobs of one physics (a sweep's) wait for the first and read its table.
    """
    lo, hi = check_shard(constraint, limit, shard)
    if store is None:
        return _simulate(model, constraint, lo, hi, progress, chunk)
    with store.lock(model, constraint, shard):
        cached = store.load(model, constraint, shard)
        if cached is not None:
            return cached
        table = _simulate(model, constraint, lo, hi, progress, chunk)
        store.simulated += len(table)
        store.save(table, model, constraint, shard)
    return table


def _simulate(
    model: WormModel,
    constraint: Constraint,
    lo: int,
    hi: int,
    progress: Callable[[int, int], None] | None,
    chunk: int,
) -> OracleTable:
    """Rows lo..hi-1 of the enumeration, simulated chunk by chunk (docs/model.md §4)."""
    from wormopt.simulator.engine import Simulator  # numba: about 0.5 s a process reading the store skips

    sim = Simulator(model, constraint.mask_vector())
    parts: list[OracleTable] = []
    done = 0
    for active in iter_configurations(constraint, lo, hi, chunk):
        parts.append(OracleTable.of(active, sim.steady_state(active)))
        done += len(active)
        if progress is not None:
            progress(done, hi - lo)
    return merge(parts) if parts else _empty(constraint.n_segments)


def _empty(n_segments: int, rows: int = 0) -> OracleTable:
    """A table of ``rows`` zeroed rows of ``n_segments`` segments (rows of all-idle configurations)."""
    config = Configurations(np.zeros((rows, row_bytes(n_segments)), dtype=np.uint8), n_segments)
    return OracleTable(config, np.zeros(rows, dtype=int), *(np.zeros(rows) for _ in COLUMNS[2:]))


def merge(tables: Iterable[OracleTable], rows: int | None = None) -> OracleTable:
    """Concatenate tables in the given order: shards 0..n-1 of one enumeration give the unsharded table.

    With ``rows`` (their total) the result is allocated once and each table copied into it as it comes, so a
    generator that loads one shard at a time holds one shard beside the result, not all of them twice."""
    if rows is None:
        parts = list(tables)
        if not parts:
            return _empty(0)
        return OracleTable(
            Configurations.concat([t.config for t in parts]),
            np.concatenate([t.n_active for t in parts]),
            *(np.concatenate([getattr(t, name) for t in parts]) for name in COLUMNS[2:]),
        )
    out: OracleTable | None = None
    at = 0
    for t in tables:
        if out is None:
            out = _empty(t.config.n_segments, rows)
        if t.config.n_segments != out.config.n_segments or at + len(t) > rows:
            raise ValueError(
                f"tables of {t.config.n_segments} segments, {at + len(t)} rows or more: expected "
                f"{out.config.n_segments} segments, {rows} rows"
            )
        out.config.bits[at : at + len(t)] = t.config.bits
        for name in COLUMNS[1:]:
            getattr(out, name)[at : at + len(t)] = getattr(t, name)
        at += len(t)
    if out is None or at != rows:
        raise ValueError(f"tables of {at} rows merged, expected {rows}")
    return out
