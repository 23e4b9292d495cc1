"""The exhaustive oracle: every configuration a constraint allows, simulated, ranked.

Plain numpy, no pandas: ``wormopt oracle`` stays quick to start (``OracleTable.to_frame()`` for pandas).
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from itertools import chain, combinations, islice
from typing import TYPE_CHECKING

import numpy as np

from wormopt.errors import ConfigError
from wormopt.model import configuration
from wormopt.model.constraint import Constraint
from wormopt.model.objective import Objective
from wormopt.model.params import WormModel
from wormopt.simulator.engine import Simulator

if TYPE_CHECKING:
    from wormopt.simulator.store import OracleStore

COLUMNS = ["config", "n_active", "velocity_mps", "drift", "power_w", "abs_power_w", "cost_of_transport"]
CSV_ROWS = 65536  # lines formatted at a time when a table is written as CSV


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

    def energy(self, config: str) -> dict[str, float | None]:
        """MODEL.md 9 of one configuration: P+ and |P| [W], cost of transport (None where it does not advance)."""
        i = self.config.index(config)
        cot = float(self.cost_of_transport[i])
        return {
            "power_w": float(self.power_w[i]),
            "abs_power_w": float(self.abs_power_w[i]),
            "cost_of_transport": cot if np.isfinite(cot) else None,
        }

    def velocities(self) -> dict[str, float]:
        return dict(zip(self.config, self.velocity_mps.tolist()))

    def scores(self, objective: Objective) -> np.ndarray:
        """Every row's score (R,) under ``objective`` (:mod:`wormopt.model.objective`, to maximise)."""
        return objective.score(self.velocity_mps, self.power_w, self.n_active, self.cost_of_transport)

    def best(self, objective: Objective) -> tuple[str, float, float]:
        """The best configuration under ``objective``, its velocity [m/s] and its score (ties: first in
        enumeration order)."""
        score = self.scores(objective)
        i = int(np.argmax(score))
        return self.config[i], float(self.velocity_mps[i]), float(score[i])

    def best_per_budget(self, objective: Objective | None = None) -> list[dict]:
        """The best configuration per number of active segments, with pattern words, by n_active: the fastest,
        or with ``objective`` the best by its score (the row then has ``score``, P+ [W] and COT too)."""
        rank = self.velocity_mps if objective is None else self.scores(objective)
        rows = []
        for k in np.unique(self.n_active):
            idx = np.flatnonzero(self.n_active == k)
            i = int(idx[np.argmax(rank[idx])])
            words = configuration.pattern(configuration.parse(self.config[i], len(self.config[i]))).words()
            rows.append(
                {
                    "n_active": int(k),
                    "config": self.config[i],
                    "velocity_mps": float(self.velocity_mps[i]),
                    "drift": float(self.drift[i]),
                    "pattern": words,
                    **({} if objective is None else {"score": float(rank[i]), **self.energy(self.config[i])}),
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
            for c, k, row in zip(self.config[lo:hi], self.n_active[lo:hi].tolist(), numbers):
                out.write(f"{c},{k}," + ",".join(f"{x:.9g}" for x in row) + "\n")  # NaN is written as nan
            yield out.getvalue()

    def to_csv(self) -> str:
        return "".join(self.csv_blocks())

    def to_frame(self):  # -> pandas.DataFrame
        import pandas as pd

        return pd.DataFrame({name: getattr(self, name) for name in COLUMNS}, columns=COLUMNS)


DEFAULT_LIMIT = 2**21  # configurations the oracle enumerates before it refuses
CHUNK_ROWS = 65536  # configurations simulated per batch: bounds memory for any N (about 100 MB of state at N = 40)


def count_configurations(constraint: Constraint) -> int:
    """How many configurations ``constraint`` allows, without enumerating them."""
    free = constraint.n_segments - len(constraint.masked)
    return 2**free if constraint.budget is None else math.comb(free, constraint.budget)


def check_count(constraint: Constraint, limit: int = DEFAULT_LIMIT) -> int:
    """The count of :func:`count_configurations`; a one-line ConfigError when it exceeds ``limit``."""
    count = count_configurations(constraint)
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
    total = count_configurations(constraint)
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
    """Simulate every configuration ``constraint`` allows (MODEL.md 4), streamed in chunks of ``chunk`` rows.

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
    """Rows lo..hi-1 of the enumeration, simulated chunk by chunk (MODEL.md 4)."""
    sim = Simulator(model, constraint.mask_vector())
    parts: list[OracleTable] = []
    done = 0
    for active in iter_configurations(constraint, lo, hi, chunk):
        steady = sim.steady_state(active)
        parts.append(
            OracleTable(
                [configuration.format(row) for row in active],
                active.sum(axis=1).astype(int),
                steady.velocity,
                steady.drift,
                steady.power_w,
                steady.abs_power_w,
                steady.cost_of_transport,
            )
        )
        done += len(active)
        if progress is not None:
            progress(done, hi - lo)
    return merge(parts) if parts else _empty()


def _empty() -> OracleTable:
    return OracleTable([], np.zeros(0, dtype=int), *(np.zeros(0) for _ in COLUMNS[2:]))


def merge(tables: Sequence[OracleTable]) -> OracleTable:
    """Concatenate tables in the given order: shards 0..n-1 of one enumeration give the unsharded table."""
    if not tables:
        return _empty()
    return OracleTable(
        [c for t in tables for c in t.config],
        np.concatenate([t.n_active for t in tables]),
        *(np.concatenate([getattr(t, name) for t in tables]) for name in COLUMNS[2:]),
    )
