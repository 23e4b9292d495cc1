"""``wormopt oracle``: enumerate every allowed configuration, write ``oracle.csv``, rank per budget.

Backed by the oracle's disk store (:mod:`wormopt.simulator.store`): a physics and constraint enumerated once
(by this command, a training run, a search or a report) is read back, and the record says ``from_store``.
Three forms, by ``oracle.shards`` and ``oracle.shard``:

- ``shards=1``: the whole table, enumerated in chunks (a progress bar on a terminal) within ``oracle.limit``;
- ``shards=n, shard=i``: shard i of n only (a sweep job, ``method=exhaustive``): stored, no ``oracle.csv``;
- ``shards=n``, no shard: the n stored shards merged, in order, into the whole table, which is stored as the
  unsharded entry (so training, search and report reuse it) and written as ``oracle.csv``.

``oracle.limit`` applies per shard: a 4-shard N = 22 enumeration runs when each shard is within it.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from wormopt.atomic import write_with
from wormopt.config import enumeration
from wormopt.config.resolve import Problem
from wormopt.config.schema import WormoptConf
from wormopt.errors import ConfigError
from wormopt.model.constraint import Constraint
from wormopt.model.objective import FailedVelocities, Objective
from wormopt.model.params import WormModel
from wormopt.record import record as records
from wormopt.record.index import RunIndex
from wormopt.record.life import RunLife
from wormopt.record.record import RunRecord
from wormopt.simulator import oracle
from wormopt.simulator.answer import progress_bar
from wormopt.simulator.faults import failure_source
from wormopt.simulator.oracle import OracleTable
from wormopt.simulator.store import OracleStore

CSV = "oracle.csv"


def _store(cfg: WormoptConf) -> OracleStore:
    return OracleStore(enumeration.store_root(cfg))


def missing_shards(store: OracleStore, model: WormModel, constraint: Constraint, shards: int) -> list[int]:
    """Indices of the ``shards`` shards of ``constraint``'s enumeration that ``store`` does not hold."""
    return [i for i in range(shards) if not store.path(model, constraint, (i, shards)).is_file()]


def check(cfg: WormoptConf) -> None:
    """Refuse bad input before a run directory exists (one line): the problem, the oracle settings, a count
    over ``oracle.limit`` (per shard) with nothing stored, shards missing from the store for a merge."""
    problem = Problem.from_cfg(cfg)
    Objective.from_conf(cfg.reward)  # what best_per_budget ranks by
    conf = enumeration.from_cfg(cfg)
    model, constraint, store = problem.model, problem.constraint, _store(cfg)
    if store.path(model, constraint).is_file():
        return  # stored whole: read back whatever its size
    if enumeration.is_sharded(conf):
        assert conf.shard is not None
        if not store.path(model, constraint, (conf.shard, conf.shards)).is_file():
            oracle.check_shard(constraint, conf.limit, (conf.shard, conf.shards))
    elif conf.shards > 1:
        missing = missing_shards(store, model, constraint, conf.shards)
        if missing:
            raise ConfigError(
                f"oracle.shards={conf.shards}: the store {store.root} lacks shard(s) {', '.join(map(str, missing))} "
                f"of {constraint.label} with n_segments={constraint.n_segments}: run them first "
                f"(wormopt sweep method=exhaustive oracle.shards={conf.shards} oracle.shard=0..{conf.shards - 1})"
            )
    else:
        oracle.check_count(constraint, conf.limit)


def write_csv(table: OracleTable, path: Path) -> Path:
    """``table`` as CSV at ``path``, atomically (readers never see half a file) and streamed in blocks (a million
    rows never sit in memory as one string)."""

    def blocks(f: IO[bytes]) -> None:
        for block in table.csv_blocks():
            f.write(block.encode())

    return write_with(path, blocks)


def _shards(store: OracleStore, model: WormModel, constraint: Constraint, shards: int) -> Iterator[OracleTable]:
    """The stored shards 0..shards-1 of ``constraint``'s enumeration, loaded one at a time (a merge into a table
    allocated once then holds one shard beside it); a one-line ConfigError for a shard that left the store."""
    for i in range(shards):
        table = store.load(model, constraint, (i, shards))
        if table is None:
            raise ConfigError(f"oracle.shards={shards}: shard {i} left the store")
        yield table


def _whole(cfg: WormoptConf, problem: Problem, store: OracleStore, progress: bool) -> tuple[OracleTable, bool]:
    """The whole table and whether it came from the store (merged from shards when ``oracle.shards > 1``)."""
    conf = enumeration.from_cfg(cfg)
    model, constraint = problem.model, problem.constraint
    stored = store.load(model, constraint)
    if stored is not None:
        return stored, True
    if conf.shards > 1:
        missing = missing_shards(store, model, constraint, conf.shards)
        if missing:  # check() saw them; another process removed them since
            raise ConfigError(f"oracle.shards={conf.shards}: shard(s) {', '.join(map(str, missing))} left the store")
        merged = oracle.merge(_shards(store, model, constraint, conf.shards), constraint.count)
        store.save(merged, model, constraint)
        return merged, True
    with progress_bar(f"oracle {constraint.label}", progress) as bar:
        table = oracle.enumerate_velocities(model, constraint, limit=conf.limit, progress=bar, store=store)
    return table, False


def _failed(
    objective: Objective, problem: Problem, table: OracleTable | None, store: OracleStore, limit: int
) -> FailedVelocities | None:
    """Where fault_tolerant reads its failed configurations' velocities (None under other objectives)."""
    if not objective.needs_failures:
        return None
    return failure_source(problem.model, problem.constraint, table, store, limit)


def run(cfg: WormoptConf, run_dir: Path, index: RunIndex | None = None, progress: bool = True) -> RunRecord:
    """Writes ``oracle.csv`` (config, n_active, velocity_mps, drift, power_w, abs_power_w, cost_of_transport)
    and ``result.json``; returns the record, with the best configuration per number of active segments (by
    ``reward.objective``'s score; ``objective_*`` the best of all by it, ``oracle_*`` the fastest),
    ``from_store`` (nothing simulated) and ``stored`` (the store's file). One shard writes no oracle.csv and
    records ``shard``, ``shards`` and its own best (``shard_best_config``, ``shard_best_velocity_mps``)."""
    problem = Problem.from_cfg(cfg)
    objective = Objective.from_conf(cfg.reward)  # study and speed rank a budget by velocity, as ever
    conf = enumeration.from_cfg(cfg)
    store = _store(cfg)
    with RunLife(records.for_run("oracle", cfg, run_dir, problem.constraint), index) as life:
        start = time.perf_counter()
        if not enumeration.is_sharded(conf):
            table, from_store = _whole(cfg, problem, store, progress)
            write_csv(table, Path(run_dir) / CSV)
            config, velocity = table.optimum()
            fields: dict[str, Any] = {"oracle_config": config, "oracle_velocity_mps": velocity, "csv": CSV}
            failed = _failed(objective, problem, table, store, conf.limit)
            best_config, best_velocity, best_score = table.best(objective, failed)  # oracle_* stays the fastest
            fields.update(
                objective_config=best_config, objective_velocity_mps=best_velocity, objective_score=best_score
            )
            stored = store.path(problem.model, problem.constraint)
        else:  # one shard: its best is not the oracle's, so it is not called so
            assert conf.shard is not None
            shard = (conf.shard, conf.shards)
            from_store = store.path(problem.model, problem.constraint, shard).is_file()
            with progress_bar(f"oracle {problem.constraint.label} shard {shard[0]}/{shard[1]}", progress) as bar:
                table = oracle.enumerate_velocities(
                    problem.model, problem.constraint, limit=conf.limit, shard=shard, progress=bar, store=store
                )
            failed = _failed(objective, problem, None, store, conf.limit)
            best = table.optimum() if len(table) else None  # a shard may be empty (more shards than rows)
            fields = {"shard": shard[0], "shards": shard[1], "shard_best_config": best and best[0]}
            fields["shard_best_velocity_mps"] = best and best[1]
            stored = store.path(problem.model, problem.constraint, shard)
        return life.finish(
            n_configs=len(table),
            best_per_budget=table.best_per_budget(None if objective.ranks_velocity else objective, failed),
            objective=objective.name,
            from_store=from_store,
            stored=str(stored),
            wall_s=time.perf_counter() - start,
            **fields,
        )
