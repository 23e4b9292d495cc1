"""``codesign(job, run_dir)``: run a co-design method, compare it with the fixed gait, write design.yaml and
points.csv, and return the fields of result.json."""

from __future__ import annotations

import csv
import io
import math
import time
from pathlib import Path
from typing import Any, Optional

from wormopt.calibrate.outputs import config_yaml
from wormopt.calibrate.parameters import start_point
from wormopt.model.objective import Objective
from wormopt.record.files import write_atomic

from .designer import Designer, Point
from .grid import grid_run
from .methods import METHODS
from .space import CodesignJob

AT_BOUND = 1e-3  # a free key within this share of its box's width of an end counts as at that bound
POINT_COLUMNS = ["point", "evaluations", "cycles", "config", "velocity_mps", "power_w", "cost_of_transport", "score"]


def codesign(job: CodesignJob, run_dir: Path) -> dict[str, Any]:
    """Run ``codesign.method``; writes ``design.yaml`` and ``points.csv`` into ``run_dir`` and returns the
    result (module docstring of :mod:`wormopt.codesign.designer` for the costs)."""
    wall = time.perf_counter()
    design, objective = job.design, job.objective
    conf, seed, space = job.conf, job.seed, design.space
    x0 = start_point(design.problem.model, space)
    if str(conf.method) == "grid":  # the truth: every cell's table through the store, then refined
        bill, best = grid_run(job, Path(run_dir))
        points: list[Point] = []
    else:
        designer = Designer(job)
        METHODS[str(conf.method)](designer, space, x0, conf, seed)
        best = max(designer.points, key=lambda p: p.score)  # ties: the first asked for
        bill, points = {"evaluations": designer.evaluations, "cycles": designer.cycles}, designer.points
        bill["points"] = len(points)
    # the answer key at the config's own gait (docs/model.md §3's by default), not charged, through the store
    key = Designer(job, job.answer_keys.store)
    fixed = key.best_at({})
    out: dict[str, Any] = {
        "method": str(conf.method),
        "objective": objective.name,
        **bill,
        **_fields(best, "", objective),
        "design": dict(best.values),
        "at_bound": at_bound(best, space),
        **_fields(fixed, "fixed_", objective),
        **gain(best, fixed),
    }
    if design.failed is not None:  # recovery: how much of the speed the failure took the re-tuned gait wins back
        assert design.placement is not None
        intact = key.pair({}, design.placement)
        out.update(placement=design.placement, failed=design.failed, intact_velocity_mps=intact.velocity_mps)
        out["recovered"] = recovered(intact.velocity_mps, fixed.velocity_mps, best.velocity_mps)
    title = f"wormopt codesign method={conf.method} objective={objective.name}: score {best.score:.6g} {objective.unit}"
    write_atomic(Path(run_dir) / "design.yaml", config_yaml({"config": best.config, **best.values}, title))
    write_atomic(Path(run_dir) / "points.csv", points_csv(points, list(space.params)))
    out["wall_s"] = time.perf_counter() - wall
    return out


def _fields(point: Point, prefix: str, objective: Objective) -> dict[str, Any]:
    def num(x: float) -> Optional[float]:
        return None if math.isnan(x) else x

    return {
        f"{prefix}config": point.config,
        f"{prefix}velocity_mps": num(point.velocity_mps),
        f"{prefix}power_w": num(point.power_w),
        f"{prefix}cost_of_transport": num(point.cost_of_transport),
        f"{prefix}score": point.score,
        **({"error": point.error} if point.error and not prefix else {}),
    }


def gain(best: Point, fixed: Point) -> dict[str, Optional[float]]:
    """The design's gain over the fixed gait's optimum: in the score's units, relative to |fixed score| (None
    where it is 0), and in velocity [m/s]."""
    score = best.score - fixed.score
    return {
        "gain_score": score,
        "gain": score / abs(fixed.score) if fixed.score != 0 else None,
        "gain_mps": best.velocity_mps - fixed.velocity_mps,
    }


def recovered(intact: float, failed: float, retuned: float) -> Optional[float]:
    """Share of the velocity a failure took that re-tuning wins back: (v_retuned - v_failed) / (v_intact -
    v_failed); None where the failure took nothing."""
    lost = intact - failed
    return (retuned - failed) / lost if lost > 0 else None


def at_bound(point: Point, space: Any) -> dict[str, str]:
    """The free keys that end at a bound of their box: key -> 'low' or 'high'."""
    out = {}
    for key, (lo, hi) in zip(space.params, space.bounds):
        u = (point.values[key] - lo) / (hi - lo) if key in point.values else 0.5
        if u <= AT_BOUND or u >= 1 - AT_BOUND:
            out[key] = "low" if u <= AT_BOUND else "high"
    return out


def points_csv(points: list[Point], keys: list[str]) -> str:
    """Every point in the order the method asked, with the bill so far (cumulative evaluations and cycles)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow([*POINT_COLUMNS[:3], *keys, *POINT_COLUMNS[3:]])
    evaluations = cycles = 0
    for i, p in enumerate(points):
        evaluations, cycles = evaluations + p.evaluations, cycles + p.cycles
        numbers = [p.velocity_mps, p.power_w, p.cost_of_transport, p.score]
        writer.writerow([i, evaluations, cycles, *(repr(p.values[k]) for k in keys), p.config, *map(repr, numbers)])
    return buf.getvalue()


def summary(result: dict[str, Any]) -> str:
    """What the command prints: the design, its score beside the fixed gait's, the bill and the run directory."""
    design = " ".join(f"{k}={v:.4g}" for k, v in result["design"].items())
    bounds = ", ".join(f"{k} {side}" for k, side in result["at_bound"].items())
    v = result["velocity_mps"]
    lines = [
        f"{result['method']} ({result['objective']}): {result['config']} {design}  v={v:.4f} m/s  "
        f"score {result['score']:.5g} (fixed gait {result['fixed_config']}: {result['fixed_score']:.5g})",
        f"evaluations {result['evaluations']:,} ({result['cycles']:,} cycles), {result['points']} points"
        + (f"; at a bound: {bounds}" if bounds else ""),
    ]
    if result.get("recovered") is not None:
        lines.append(f"recovered {result['recovered']:.1%} of the velocity segment {result['failed']}'s failure took")
    lines.append(f"run: {result['run_dir']}")
    return "\n".join(lines)
