"""Benchmark: how many evaluations each search method needs to reach the oracle optimum.

The oracle simulates every configuration of the constraint once (default: N = 11, budget 5, the full
model: 462 configurations, 10 gait cycles each); each method then runs for seeds 0..S-1 with
``max_evaluations`` = the number of configurations (so only the method itself decides when to stop;
``--max-evaluations`` sets another cap), its velocities looked up in the oracle's table (greedy's partial
configurations are simulated): exact, since the simulator is deterministic, and the cost is still
counted per distinct configuration the method asked for. ``wall_s`` is therefore the method's own
overhead; add evaluations x (oracle time / configurations) for the simulation.

Prints one row per (method, seed) and the median per method; writes them to --out (CSV).
Usage: python bench/bench_search.py [--seeds 5] [--methods random,greedy,...] [--max-evaluations M] [--out FILE]
       [OVERRIDES...]
e.g.   python bench/bench_search.py budget=3 mask=center2
"""

from __future__ import annotations

import argparse
import statistics
import time

import pandas as pd

from wormopt.config.compose import compose
from wormopt.config.method import SEARCH_METHODS, from_cfg
from wormopt.config.resolve import Problem
from wormopt.search.problem import SearchProblem
from wormopt.search.result import search, summary
from wormopt.simulator import oracle
from wormopt.simulator.cache import VelocityCache
from wormopt.simulator.engine import Simulator


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--methods", default=",".join(SEARCH_METHODS))
    parser.add_argument("--max-evaluations", type=int, default=None, help="default: every configuration")
    parser.add_argument("--out", default=None, help="CSV of the rows (default: print only)")
    parser.add_argument("overrides", nargs="*", default=["budget=5"])
    args = parser.parse_args()

    cfg = compose(args.overrides)
    problem_def = Problem.from_cfg(cfg)
    model, constraint = problem_def.model, problem_def.constraint
    start = time.perf_counter()
    table = oracle.enumerate_velocities(model, constraint)
    oracle_s = time.perf_counter() - start
    velocities = table.velocities()
    best, v_best = table.optimum()
    cycles = model.sim.warmup_cycles + model.sim.measure_cycles
    print(f"{constraint.label}: {len(table)} configurations, optimum {best} {v_best:.5f} m/s, oracle {oracle_s:.2f} s")

    # the oracle's velocities, and the simulator for what it lacks (greedy's partial configurations)
    cache = VelocityCache(Simulator(model, constraint.mask_vector()))
    cache.values.update(velocities)
    lookup = cache.velocities

    cap = args.max_evaluations or len(table)
    rows = []
    for name in args.methods.split(","):
        for seed in range(args.seeds):
            conf = from_cfg(compose([*args.overrides, f"method={name}", f"method.max_evaluations={cap}"]))
            result = search(SearchProblem(constraint, lookup, cap, cycles), conf, seed)
            s = summary(result, (best, v_best))
            rows.append(
                {
                    "method": name,
                    "seed": seed,
                    "evaluations_to_optimum": s["evaluations_to_optimum"],
                    "evaluations": s["evaluations"],
                    "stop": s["stop"],
                    "config": s["config"],
                    "gap": s["gap"],
                    "wall_s": round(s["wall_s"], 3),
                }
            )
            print(rows[-1])
    frame = pd.DataFrame(rows).astype({"evaluations_to_optimum": "Int64"})  # integers, <NA> if never
    print("\nmedian per method (a run that never held the optimum counts as infinitely many evaluations)")
    for name, group in frame.groupby("method", sort=False):
        needed = [float("inf") if pd.isna(e) else int(e) for e in group["evaluations_to_optimum"]]
        reached = sum(e != float("inf") for e in needed)
        print(
            f"  {name:10s} reached {reached}/{len(group)}; evaluations to optimum: median {statistics.median(needed)}, "
            f"all {needed}; evaluations spent: median {statistics.median(group['evaluations'])}; "
            f"method wall time: median {statistics.median(group['wall_s'])} s"
        )
    if args.out:
        frame.to_csv(args.out, index=False)


if __name__ == "__main__":
    main()
