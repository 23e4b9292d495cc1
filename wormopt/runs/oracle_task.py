"""``wormopt oracle``: enumerate every allowed configuration, write ``oracle.csv``, rank per budget."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from wormopt.config.problem import Problem
from wormopt.runs.files import provenance, write_atomic, write_json
from wormopt.simulator import oracle


def run(cfg: Any, run_dir: Path) -> dict:
    """Writes ``oracle.csv`` (config, n_active, velocity_mps, drift) and ``result.json``; returns the
    best configuration per number of active segments as records."""
    problem = Problem.from_cfg(cfg)
    start = time.perf_counter()
    table = oracle.enumerate_velocities(problem.model, problem.constraint)
    wall = time.perf_counter() - start
    write_atomic(run_dir / "oracle.csv", table.to_csv())
    config, velocity = table.optimum()
    result = {
        "status": "done",
        "command": "oracle",
        "constraint": problem.constraint.label,
        "n_configs": len(table),
        "oracle_config": config,
        "oracle_velocity_mps": velocity,
        "best_per_budget": table.best_per_budget(),
        "wall_s": wall,
        **provenance(),
    }
    write_json(run_dir / "result.json", result)
    return result
