"""The truth at small N: a grid over the free keys times every configuration, cell by cell through the oracle's
store, then refined locally around a budget's best cell.

Each cell is one physics, so its table of every configuration (no budget: one table serves every budget) is one
store entry: the grid's shards are slices of its cells (shard i of n computes cells ``shard_range``), and a merge
reads every cell's table back from the store without simulating. At N = 11 the issue's grid (16 dphi x 8 f x 8 a,
1,024 cells x 2,048 configurations) is 2.1 M simulations.
"""

from __future__ import annotations

import csv
import io
import itertools
from dataclasses import replace
from pathlib import Path
from typing import Any, Optional

import numpy as np

from wormopt.calibrate.parameters import model_at
from wormopt.config.codesign import CodesignMethod
from wormopt.config.enumeration import DEFAULT_LIMIT
from wormopt.config.resolve import Problem
from wormopt.errors import PhysicsError
from wormopt.model.constraint import Constraint
from wormopt.model.objective import Objective
from wormopt.record.files import write_atomic
from wormopt.simulator.answer import answer_key
from wormopt.simulator.faults import failure_source
from wormopt.simulator.oracle import shard_range
from wormopt.simulator.store import OracleStore

from .space import CodesignJob, Design, build

GRID_COLUMNS = ["cell", "n_active", "config", "velocity_mps", "score"]


def cells(design: Design, sizes: list[int]) -> list[dict[str, float]]:
    """The grid's points: ``sizes[i]`` evenly spaced values of free key i over its box, both ends included (a size
    of 1: the box's middle), in the product's order (the last key fastest)."""
    space = design.space
    if len(sizes) != len(space.params) or any(int(s) < 1 for s in sizes):
        raise ValueError(f"one size >= 1 per free key {list(space.params)}, got {sizes}")
    axes = [
        np.linspace(lo, hi, int(s)) if int(s) > 1 else np.array([(lo + hi) / 2])
        for (lo, hi), s in zip(space.bounds, sizes)
    ]
    return [dict(zip(space.params, map(float, values))) for values in itertools.product(*axes)]


def truth(
    design: Design,
    objective: Objective,
    sizes: list[int],
    store: OracleStore,
    shard: Optional[tuple[int, int]] = None,
    limit: int = DEFAULT_LIMIT,
    budget: Optional[int] = None,
) -> list[dict[str, Any]]:
    """Per cell of shard ``shard`` (None: every cell) and per number of active actuators, the best configuration by
    ``objective`` (GRID_COLUMNS). Every configuration the mask allows (of ``budget`` actuators only, if given) is
    enumerated once per cell, through ``store``."""
    points = cells(design, sizes)
    lo, hi = shard_range(len(points), shard)
    constraint = Constraint(design.problem.constraint.n_segments, budget, design.problem.constraint.masked)
    rows = []
    for i in range(lo, hi):
        model = model_at(design.problem.model, points[i])
        for part, table in _tables(model, constraint, store, limit):
            failed = failure_source(model, part, table, store, limit) if objective.needs_failures else None
            for row in table.best_per_budget(None if objective.ranks_velocity else objective, failed):
                score = row["velocity_mps"] if objective.ranks_velocity else row["score"]
                if objective.name == "study":  # ranked by velocity within a budget; the score is alpha v + beta n
                    score = objective.alpha * row["velocity_mps"] + objective.beta * row["n_active"]
                rows.append({"cell": i, **points[i], **{k: row[k] for k in GRID_COLUMNS[1:4]}, "score": score})
    return rows


def _tables(model: Any, constraint: Constraint, store: OracleStore, limit: int) -> list[tuple[Constraint, Any]]:
    """The cell's table of ``constraint``; where a configuration collapses at this gait (a = 0.6 and f = 4 Hz do it
    to some), one table per number of actuators instead, and none for the numbers whose configurations collapse:
    a cell is not physical for a budget exactly when nested's point of that budget is not (codesign.designer)."""
    try:
        table = answer_key(model, constraint, store, limit)
    except PhysicsError:
        if constraint.budget is not None:
            return []
        parts = []
        for k in range(1, constraint.free + 1):
            part = Constraint(constraint.n_segments, k, constraint.masked)
            try:
                parts.append((part, answer_key(model, part, store, limit)))
            except PhysicsError:
                continue
        return parts
    if table is None:
        raise ValueError(f"{constraint.label} at N={constraint.n_segments} is over the oracle's limit")
    return [(constraint, table)]


def best_cell(rows: list[dict[str, Any]], budget: Optional[int]) -> dict[str, Any]:
    """The grid's best row of ``budget`` actuators, of any number where None (ties: the first cell)."""
    return max((r for r in rows if budget is None or r["n_active"] == budget), key=lambda r: r["score"])


def refine(job: CodesignJob, sizes: list[int], cell: dict[str, Any], budget: int, gaits: int) -> CodesignJob:
    """A codesign job that refines ``cell`` of budget ``budget``: nested, started at the cell (the base model at its
    values), within one grid step of it on every free key (inside the box)."""
    design = job.design
    bounds: dict[str, dict[str, list[float]]] = {}
    start: dict[str, float] = {}
    for key, (lo, hi), size in zip(design.space.params, design.space.bounds, sizes):
        step = (hi - lo) / max(int(size) - 1, 1)
        section, name = key.split(".")
        bounds.setdefault(section, {})[name] = [max(lo, cell[key] - step), min(hi, cell[key] + step)]
        start[key] = cell[key]
    c = design.problem.constraint
    problem = Problem(model_at(design.problem.model, start), Constraint(c.n_segments, budget, c.masked))
    # a local search: a short scan of the small box, CMA-ES from the best of it and the cell
    conf = replace(
        job.conf, bounds=bounds, method=CodesignMethod.nested, gaits=int(gaits), scan=min(8, int(gaits) // 4)
    )
    return replace(job, design=build(problem, conf, job.inner, job.answer_keys.limit), conf=conf)


def grid_run(job: CodesignJob, run_dir: Path) -> tuple[dict[str, Any], Any]:
    """``codesign.method=grid``: the truth as a run. Every cell of ``codesign.grid`` (sizes per free key) through the
    store, one table of every configuration per cell (every budget at once); ``oracle.shards`` / ``oracle.shard``
    split the cells as they split an enumeration (a shard job stores its cells; the run without a shard reads them
    back). Writes ``grid.csv`` (every cell's best per number of actuators). With a budget and no shard, the best cell
    is refined: nested, one grid step around it (``codesign.gaits`` points), in ``run_dir/refined``.

    Returns the bill and the best point (``Point``-like: the run's budget, else the best of any) for the result."""
    from wormopt.codesign.designer import Point
    from wormopt.simulator.engine import sim_cycles

    from .outcome import codesign

    design, sizes, shard = job.design, [int(s) for s in job.conf.grid], job.shard
    store, limit = job.answer_keys.store, job.answer_keys.limit
    rows = truth(design, job.objective, sizes, store, shard, limit)
    write_atomic(Path(run_dir) / "grid.csv", _rows_csv(rows, list(design.space.params)))
    constraint = Constraint(design.problem.constraint.n_segments, None, design.problem.constraint.masked)
    lo, hi = shard_range(len(cells(design, sizes)), shard)
    model = design.problem.model
    bill: dict[str, Any] = {
        "evaluations": (hi - lo) * constraint.count,
        "cycles": (hi - lo) * constraint.count * sim_cycles(model),
        "points": hi - lo,
        "cells": hi - lo,
        "simulated": store.simulated,
        "grid": sizes,
        "shard": list(shard) if shard else None,
    }
    budget = design.problem.constraint.budget
    cell = best_cell(rows, budget)
    values = {k: float(cell[k]) for k in design.space.params}
    table = answer_key(model_at(design.problem.model, values), constraint, store, limit)
    assert table is not None  # stored by truth() above
    energy = table.energy(cell["config"])
    cot = energy["cost_of_transport"]
    best = Point(
        values,
        cell["config"],
        float(cell["velocity_mps"]),
        float(energy["power_w"] or 0.0),
        float("nan") if cot is None else float(cot),
        float(cell["score"]),
        bill["evaluations"],
        bill["cycles"],
    )
    bill.update(grid_config=best.config, grid_score=best.score, grid_design=dict(values))
    if budget is not None and shard is None:
        refined = codesign(refine(job, sizes, cell, budget, job.conf.gaits), run_dir / "refined")
        bill["evaluations"] += refined["evaluations"]
        bill["cycles"] += refined["cycles"]
        bill["refined_score"] = refined["score"]
        if refined["score"] > best.score:
            best = Point(
                dict(refined["design"]),
                refined["config"],
                refined["velocity_mps"],
                refined["power_w"],
                float("nan") if refined["cost_of_transport"] is None else refined["cost_of_transport"],
                refined["score"],
                0,
                0,
            )
    return bill, best


def _rows_csv(rows: list[dict[str, Any]], keys: list[str]) -> str:
    """``rows`` as CSV, floats by repr (they read back to the same numbers), as points.csv writes its points."""
    columns = ["cell", *keys, *GRID_COLUMNS[1:]]
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(columns)
    writer.writerows([repr(r[c]) if isinstance(r[c], float) else r[c] for c in columns] for r in rows)
    return buf.getvalue()
