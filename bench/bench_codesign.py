"""Benchmark: the co-design methods per budget and objective at N = 11, against a reference; and the fault table.

``codesign`` (default): for each budget and objective, ``nested``, ``joint``, ``ga`` and ``fixed`` (each a fresh run
in a temporary directory, one core each), then writes per method: its design and score, evaluations and cycles, wall
time, and the evaluations after which its best so far was first within 1 % of the reference (points.csv read back).
The reference is the refined truth grid (``--truth SIZES``, e.g. ``16 8 8``: the grid through the store, then a
nested refinement one grid step around the budget's best cell), else the best score any method found.

``faults``: per budget, the fastest configuration, its worst single failure and the share of speed it loses, and the
most fault-tolerant configuration (report.fault_table, the oracle's tables of the default model through the store).

``map``: the grid over (dphi, f) (``--truth`` sizes, default 8 8; ``a`` at the config's value) for the first of
``--budgets`` under the first of ``--objectives``, and which placement is best in each cell: bench/placement_map.png
and bench/placement_map.csv.

``recovery``: per budget (``--budgets``), the fastest configuration with its worst actuator failed (the ``faults``
part's), its gait re-tuned with the placement fixed (nested over ``--free`` keys, default dphi and f with f at most
the intact gait's 1.335 Hz): how much of the lost velocity it wins back. bench/recovery.{csv,md}.

``grid``: shard ``--shard I N`` of the truth grid (``--truth`` sizes) into the store, so N processes (or cluster
jobs sharing ``oracle.store``) compute it in parallel; ``codesign --truth`` then reads it back.

``merge``: bench/codesign.{csv,md} from the codesign parts run side by side (``--parts``, by default
codesign_speed and codesign_speed_minus_power): per objective and method, the budgets within 1 % and the
evaluations to 1 %, then every row.

Outputs bench/NAME.{csv,md}, bench/faults.{csv,md}, bench/recovery.{csv,md} or bench/placement_map.{png,csv}.

Usage: python bench/bench_codesign.py [codesign|faults|map] [--budgets 5] [--objectives speed speed_minus_power]
       [--truth 16 8 8] [-- OVERRIDES...]
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import pandas as pd  # noqa: E402

from wormopt.model.gap import score_gap  # noqa: E402

HERE = Path(__file__).parent
METHODS = ("nested", "joint", "ga", "fixed")
# speed_minus_power at lambda = LAMBDA m/s per W, not the energy preset's 0.22: with the gait free, 0.22 makes standing
# still the best design at every budget (docs/codesign.md), a question with a trivial answer
LAMBDA = 0.05
OBJECTIVE = {"speed": ["reward=speed"], "speed_minus_power": ["reward=energy", f"reward.weight={LAMBDA}"]}


def within(score: float, reference: float) -> bool:
    """Within 1 % of the reference score (of |reference|): the score gap's reached rule."""
    return bool(score_gap(score, reference)["reached_optimum"])


def evaluations_to(points_csv: Path, reference: float) -> int | None:
    """Evaluations after which a run's best so far was first within 1 % of ``reference`` (None: never)."""
    best = -math.inf
    for row in csv.DictReader(open(points_csv)):
        best = max(best, float(row["score"]))
        if within(best, reference):
            return int(row["evaluations"])
    return None


def run_method(overrides: list[str], method: str) -> tuple[dict, Path, tempfile.TemporaryDirectory]:
    from wormopt.codesign.outcome import codesign
    from wormopt.config.compose import compose
    from wormopt.runs.parts import codesign_job

    tmp = tempfile.TemporaryDirectory()
    start = time.perf_counter()
    out = codesign(codesign_job(compose([*overrides, f"codesign.method={method}", "sim.threads=1"])), Path(tmp.name))
    out["wall_s"] = time.perf_counter() - start
    return out, Path(tmp.name) / "points.csv", tmp


def refined_truths(overrides: list[str], sizes: list[int], budgets: list[int]) -> dict[int, dict[str, float]]:
    """Per budget, the grid's best score and its refinement's (a nested run one grid step around the best cell).
    The grid is read once: its cells' tables through the store (computed first where missing)."""
    from wormopt.codesign import grid
    from wormopt.codesign.outcome import codesign
    from wormopt.config.compose import compose
    from wormopt.runs.parts import codesign_job

    cfg = compose([*overrides, "budget=null", "sim.threads=1"])
    job = codesign_job(cfg)
    rows = grid.truth(job.design, job.objective, sizes, job.answer_keys.store)
    out = {}
    for budget in budgets:
        cell = grid.best_cell(rows, budget)
        with tempfile.TemporaryDirectory() as tmp:
            refined = codesign(grid.refine(job, sizes, cell, budget, gaits=40), Path(tmp))
        out[budget] = {"grid_score": cell["score"], "refined_score": refined["score"]}
    return out


def bench_codesign(args: argparse.Namespace) -> None:
    """Every method at every budget first, then the references (the grid may still be filling the store)."""
    runs = {
        (objective, budget): {
            m: run_method([*OBJECTIVE[objective], f"budget={budget}", *args.overrides], m) for m in METHODS
        }
        for objective in args.objectives
        for budget in args.budgets
    }
    truths = {
        objective: refined_truths([*OBJECTIVE[objective], *args.overrides], args.truth, args.budgets)
        if args.truth
        else {}
        for objective in args.objectives
    }
    rows = []
    for (objective, budget), done in runs.items():
        truth = truths[objective].get(budget, {})
        reference = max([r[0]["score"] for r in done.values()] + list(truth.values()))
        source = "refined grid or better" if truth else "best found"
        for method, (out, points, tmp) in done.items():
            rows.append(
                {
                    "objective": objective,
                    "budget": budget,
                    "method": method,
                    "config": out["config"],
                    **{k: out["design"].get(k) for k in ("gait.dphi", "gait.f", "gait.a")},
                    "velocity_mps": out["velocity_mps"],
                    "score": out["score"],
                    "reference": reference,
                    "reference_from": source,
                    "grid_score": truth.get("grid_score"),
                    "refined_score": truth.get("refined_score"),
                    "within_1pct": within(out["score"], reference),
                    "evaluations": out["evaluations"],
                    "cycles": out["cycles"],
                    "evaluations_to_1pct": evaluations_to(points, reference),
                    "wall_s": out["wall_s"],
                    "at_bound": " ".join(f"{k}:{s}" for k, s in out["at_bound"].items()),
                    "fixed_score": out["fixed_score"],
                    "gain": out["gain"],
                }
            )
            tmp.cleanup()
    write(pd.DataFrame(rows), args.name, "Co-design at N = 11: each method against the reference")


def bench_merge(args: argparse.Namespace) -> None:
    """bench/NAME.{csv,md} from the codesign parts' files ``--parts`` (one per objective, run side by side): per
    objective and method, the settings within 1 % of the reference and the evaluations to 1 %, then every row."""
    frame = pd.concat([pd.read_csv(HERE / f"{part}.csv") for part in args.parts], ignore_index=True)
    frame.to_csv(HERE / f"{args.name}.csv", index=False)
    summary = [
        {
            "objective": objective,
            "method": method,
            "within 1 %": f"{int(rows['within_1pct'].sum())} of {len(rows)}",
            "evaluations to 1 %, median": rows["evaluations_to_1pct"].median(),
            "evaluations to 1 %, max": rows["evaluations_to_1pct"].max(),
            "evaluations, median": rows["evaluations"].median(),
            "wall s, median": rows["wall_s"].median(),
            "wall s, max": rows["wall_s"].max(),
        }
        for (objective, method), rows in frame.groupby(["objective", "method"], sort=False)
    ]
    title = "Co-design at N = 11, budgets 1-10: each method against the refined truth grid"
    note = f"From {', '.join(f'bench/{p}.csv' for p in args.parts)}; evaluations to 1 %: over the budgets it reached."
    text = f"### {title}\n\n{note}\n\n{_table(pd.DataFrame(summary))}\n\n### Every row\n\n{_table(frame)}\n"
    (HERE / f"{args.name}.md").write_text(text)
    print(pd.DataFrame(summary).to_string(index=False))


def bench_faults(args: argparse.Namespace) -> None:
    from wormopt.config import enumeration
    from wormopt.config.compose import compose
    from wormopt.config.resolve import Problem
    from wormopt.model.constraint import Constraint
    from wormopt.report.fault_table import fault_cells
    from wormopt.simulator.answer import answer_key
    from wormopt.simulator.faults import table_failures
    from wormopt.simulator.store import OracleStore

    cfg = compose(args.overrides)
    model, store = Problem.from_cfg(cfg).model, OracleStore(enumeration.store_root(cfg))
    full = answer_key(model, Constraint(model.n), store)
    assert full is not None
    source = table_failures(full)  # the default model's failures are idle: rows of the whole table
    rows = []
    for k in range(1, model.n + 1):
        table = full.take(full.n_active == k)
        rows.append({"budget": k, "fastest": table.optimum()[0], "velocity_mps": table.optimum()[1]})
        rows[-1].update(fault_cells(table, rows[-1]["fastest"], source, k))
    write(
        pd.DataFrame(rows),
        "faults",
        "Faults at N = 11: the fastest configuration's worst failure, and the most tolerant",
    )


def bench_map(args: argparse.Namespace) -> None:
    from wormopt.codesign import grid
    from wormopt.codesign.placement_map import placement_map
    from wormopt.config.compose import compose
    from wormopt.runs.parts import codesign_job

    budget, sizes = args.budgets[0], args.truth or [8, 8]
    free = "codesign.free=[gait.dphi,gait.f]"
    cfg = compose([*OBJECTIVE[args.objectives[0]], free, "sim.threads=1", *args.overrides])
    job = codesign_job(cfg)
    design, store = job.design, job.answer_keys.store
    start = time.perf_counter()
    rows = grid.truth(design, job.objective, sizes, store, budget=budget)
    print(f"{len(rows)} cells of budget {budget}: {time.perf_counter() - start:.1f} s")
    placement_map(rows, ("gait.dphi", "gait.f"), budget, HERE / "placement_map.png")
    pd.DataFrame(rows).to_csv(HERE / "placement_map.csv", index=False)


def bench_recovery(args: argparse.Namespace) -> None:
    from wormopt.codesign.outcome import codesign
    from wormopt.config.compose import compose
    from wormopt.runs.parts import codesign_job

    faults = pd.read_csv(HERE / "faults.csv", dtype={"fastest": str})
    rows = []
    for k in args.budgets:
        row = faults[faults["budget"] == k].iloc[0]
        if k == 1 or not row["velocity_mps"] > 0:
            continue  # nothing to recover: no design advances, or none survives
        overrides = [
            *OBJECTIVE[args.objectives[0]],
            f"budget={k}",
            f"codesign.placement={row['fastest']}",
            f"codesign.failed={int(row['oracle_worst_segment'])}",
            "codesign.free=[gait.dphi,gait.f]",
            "codesign.bounds.gait.f=[0.3,1.335]",
            "sim.threads=1",
            *args.overrides,
        ]
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            out = codesign(codesign_job(compose(overrides)), Path(tmp))
        keys = ("placement", "failed", "intact_velocity_mps", "fixed_velocity_mps", "velocity_mps", "recovered")
        rows.append({"budget": k, **{key: out[key] for key in keys}, **out["design"]})
        rows[-1].update(evaluations=out["evaluations"], wall_s=time.perf_counter() - start)
    write(pd.DataFrame(rows), "recovery", "Recovery at N = 11: the fastest configuration's worst failure, re-tuned")


def bench_grid(args: argparse.Namespace) -> None:
    from wormopt.codesign import grid
    from wormopt.config import enumeration
    from wormopt.config.compose import compose
    from wormopt.runs.parts import codesign_job
    from wormopt.simulator.store import OracleStore

    cfg = compose([*OBJECTIVE[args.objectives[0]], "budget=null", "sim.threads=1", *args.overrides])
    store = OracleStore(enumeration.store_root(cfg))
    start = time.perf_counter()
    job = codesign_job(cfg)
    rows = grid.truth(job.design, job.objective, args.truth, store, tuple(args.shard))
    print(
        f"shard {args.shard[0]} of {args.shard[1]}: {len(rows)} rows, {store.simulated:,} simulated, "
        f"{time.perf_counter() - start:.1f} s"
    )


def write(frame: pd.DataFrame, name: str, title: str) -> None:
    frame.to_csv(HERE / f"{name}.csv", index=False)
    (HERE / f"{name}.md").write_text(f"### {title}\n\n{_table(frame)}\n")
    print(frame.to_string(index=False))


def _table(frame: pd.DataFrame) -> str:
    def cell(x: object) -> str:
        return (
            ""
            if x is None or (isinstance(x, float) and math.isnan(x))
            else f"{x:.4g}"
            if isinstance(x, float)
            else str(x)
        )

    lines = ["| " + " | ".join(frame.columns) + " |", "|" + "---|" * len(frame.columns)]
    lines += ["| " + " | ".join(cell(x) for x in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parts = {
        "codesign": bench_codesign,
        "faults": bench_faults,
        "map": bench_map,
        "grid": bench_grid,
        "recovery": bench_recovery,
        "merge": bench_merge,
    }
    parser.add_argument("part", nargs="?", default="codesign", choices=list(parts))
    parser.add_argument("--shard", type=int, nargs=2, default=[0, 1], metavar=("I", "N"), help="grid: shard I of N")
    parser.add_argument("--budgets", type=int, nargs="+", default=list(range(1, 11)))
    parser.add_argument("--objectives", nargs="+", default=list(OBJECTIVE), choices=list(OBJECTIVE))
    parser.add_argument("--truth", type=int, nargs="*", default=None, help="grid sizes per free key, e.g. 16 8 8")
    parser.add_argument("--name", default="codesign", help="codesign, merge: write bench/NAME.{csv,md}")
    parser.add_argument("--parts", nargs="+", default=["codesign_speed", "codesign_speed_minus_power"], help="merge")
    parser.add_argument("overrides", nargs="*")
    args, extra = parser.parse_known_args()  # overrides may follow the options (after --)
    args.overrides = [*args.overrides, *(e for e in extra if e != "--")]
    parts[args.part](args)


if __name__ == "__main__":
    main()
