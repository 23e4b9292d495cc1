"""Count the local optima under swaps of one problem (wormopt.report.local_optima), from its oracle table.

A local optimum: no swap of one active and one idle free segment is faster. One optimum means a swap climb
from anywhere ends at the answer; several are traps for annealing, greedy's local search and a GA's repair.
Prints the count and every local optimum (configuration, velocity, gap to the global optimum), fastest first.

Usage: python bench/local_optima.py [OVERRIDES...]
e.g.   python bench/local_optima.py budget=5 gait.dphi=1.1423973285781066        # two waves per body, N = 11
       python bench/local_optima.py budget=8 dynamics.n_segments=16 gait.dphi=0.7853981633974483
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from wormopt.config.compose import compose
from wormopt.config.resolve import Problem
from wormopt.report.local_optima import local_optima
from wormopt.simulator import oracle


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--show", type=int, default=10, help="local optima listed (fastest first)")
    parser.add_argument("overrides", nargs="*", default=["budget=5"])
    args = parser.parse_args()
    problem = Problem.from_cfg(compose(args.overrides))
    start = time.perf_counter()
    table = oracle.enumerate_velocities(problem.model, problem.constraint)
    wall = time.perf_counter() - start
    optima = np.flatnonzero(local_optima(table.config, table.velocity_mps))
    best = float(np.max(table.velocity_mps))
    print(
        f"N={problem.model.n} {problem.constraint.label} dphi={problem.model.gait.phase_step(problem.model.n):.6f}: "
        f"{len(table)} configurations ({wall:.1f} s), {len(optima)} local optima under swaps"
    )
    for i in sorted(optima, key=lambda i: -table.velocity_mps[i])[: args.show]:
        v = float(table.velocity_mps[i])
        print(f"  {table.config[i]}  {v:.5f} m/s  gap {1 - v / best:.2%}")


if __name__ == "__main__":
    main()
