"""``wormopt oracle``: enumerate every allowed configuration, write ``oracle.csv``, rank per budget."""

from __future__ import annotations

import time
from pathlib import Path

from wormopt.config.problem import Problem
from wormopt.config.schema import WormoptConf
from wormopt.record import record as records
from wormopt.record.files import write_atomic
from wormopt.record.index import RunIndex
from wormopt.record.life import RunLife
from wormopt.simulator import oracle


def run(cfg: WormoptConf, run_dir: Path, index: RunIndex | None = None) -> dict:
    """Writes ``oracle.csv`` (config, n_active, velocity_mps, drift, power_w, abs_power_w, cost_of_transport)
    and ``result.json``; returns the
    record, with the best configuration per number of active segments."""
    problem = Problem.from_cfg(cfg)
    with RunLife(records.for_run("oracle", cfg, run_dir, problem.constraint), index) as life:
        start = time.perf_counter()
        table = oracle.enumerate_velocities(problem.model, problem.constraint)
        wall = time.perf_counter() - start
        write_atomic(run_dir / "oracle.csv", table.to_csv())
        config, velocity = table.optimum()
        return life.finish(
            n_configs=len(table),
            oracle_config=config,
            oracle_velocity_mps=velocity,
            best_per_budget=table.best_per_budget(),
            wall_s=wall,
        ).to_json()
