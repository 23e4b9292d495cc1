"""Benchmark: one placement policy for budgets 1..10 (``env.budgets``) against ten single-budget runs.

For each seed: one multi-budget run, and the ten default runs ``budget=k`` (k = 1..10), each run on
one core. Per budget: how many seeds reached the oracle optimum, and the median gap [m/s]; in total:
distinct configurations simulated in training (the velocity cache's ``simulated``, summed over the ten
single runs), training timesteps and wall time (each run's, oracle enumeration included).

Usage: python bench/bench_multibudget.py [--seeds 3] [--jobs 2] [--multi OVERRIDES]... [OVERRIDES...]
e.g.   python bench/bench_multibudget.py --multi "" --multi "ppo.total_timesteps=200000 ppo.shared_layers=[128]"
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import pandas as pd  # noqa: E402

BUDGETS = list(range(1, 11))
ONE_CORE = ["sim.threads=1", "ppo.torch_threads=1"]


def one_run(job: tuple[str, list[str]]) -> list[dict]:
    """One training run (kind label, overrides); one row per budget it answers (ten for a multi-budget run)."""
    kind, overrides = job
    from wormopt.config.compose import compose
    from wormopt.runs import train_task

    with tempfile.TemporaryDirectory() as tmp:
        r = train_task.run(compose([*overrides, *ONE_CORE]), Path(tmp), progress=False).to_json()
    rows = r.get("per_budget") or [r]
    run = {
        "run": " ".join(overrides),
        "kind": kind,
        "seed": r["seed"],
        "simulated": r["evaluations"],
        "timesteps": r["timesteps"],
        "wall_s": r["wall_s"],
    }
    keys = ("budget", "config", "oracle_config", "gap_mps", "reached_optimum", "timesteps_to_optimum")
    return [{**run, **{k: row[k] for k in keys}} for row in rows]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument(
        "--multi",
        action="append",
        help='space-separated overrides of one multi-budget variant (repeatable; default: "" = default settings)',
    )
    parser.add_argument("--out", type=Path, default=Path("runs/bench_multibudget.csv"))
    parser.add_argument("overrides", nargs="*", help="extra overrides for every run")
    args = parser.parse_args()
    budgets = "env.budgets=[" + ",".join(map(str, BUDGETS)) + "]"
    seeds = range(args.seeds)
    variants = args.multi or [""]
    multi = [
        (f"multi {v}".strip(), [budgets, f"seed={s}", *v.split(), *args.overrides]) for v in variants for s in seeds
    ]
    single = [("single", [f"budget={k}", f"seed={s}", *args.overrides]) for s in seeds for k in BUDGETS]
    start = time.perf_counter()
    # spawn, not fork: numba's OpenMP threading layer does not survive a fork
    with ProcessPoolExecutor(args.jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        rows = [row for run in pool.map(one_run, [*multi, *single]) for row in run]
    wall = time.perf_counter() - start
    table = pd.DataFrame(rows)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out, index=False)

    per_budget = table.groupby(["budget", "kind"]).agg(
        at_optimum=("reached_optimum", "sum"), seeds=("seed", "nunique"), median_gap_mps=("gap_mps", "median")
    )
    print(per_budget.unstack("kind").to_string(float_format=lambda v: f"{v:.4f}"))
    runs = table.drop_duplicates("run")  # a multi-budget run has one row per budget
    per_seed = runs.groupby(["kind", "seed"]).agg(
        simulated=("simulated", "sum"), timesteps=("timesteps", "sum"), wall_s=("wall_s", "sum")
    )
    print(per_seed.to_string(float_format=lambda v: f"{v:.1f}"))
    for kind, group in per_seed.groupby("kind"):
        hits = int(table[table["kind"] == kind]["reached_optimum"].sum())
        print(
            f"{kind}: at optimum {hits} of {len(BUDGETS) * args.seeds} (budget, seed) pairs; per seed median "
            f"{group['simulated'].median():.0f} configurations simulated, {group['timesteps'].median():,.0f} "
            f"timesteps, {group['wall_s'].median():.0f} s wall (sum over its runs, one core each)"
        )
    print(f"{len(multi) + len(single)} runs in {wall:.0f} s on {args.jobs} cores")


if __name__ == "__main__":
    main()
