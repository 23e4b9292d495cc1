"""Benchmark: where the warm ``wormopt oracle`` (N = 11, 2048 configurations) spends its wall time.

Each round starts fresh processes (numba's cache warm, as a user's second command):
- ``interpreter``: ``python -c pass``;
- stages inside one process, each timed after the previous one: ``import cli`` (wormopt.cli.main),
  ``compose`` (conf/ with Hydra, as the launcher does once per run), ``import simulator`` (numba),
  ``scipy.linalg`` (which numba imports for its BLAS check when it loads any cached function),
  ``numba cache load`` (the rest of the first call: 11 configurations), ``kernel, 2048`` (the full
  enumeration), ``teardown`` (the process's wall time minus everything before its exit, after
  ``gc.freeze()`` as the CLI does);
- ``wormopt oracle`` itself, end to end, with ``sim.steady=fixed`` (the reference window) and
  ``sim.steady=detect`` (the steady-state detector, opt-in), each with a fresh oracle store, then the
  detect command again, answered from its store.
Prints the median over rounds of each, in seconds (absolute: this machine, now).
Usage: python bench/bench_startup.py [--rounds 5]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

STAGES = r"""
import json, sys, time
t = [time.perf_counter()]
import wormopt.cli.main
t.append(time.perf_counter())
from wormopt.config.compose import compose
cfg = compose([], with_hydra=True)
t.append(time.perf_counter())
from wormopt.config.resolve import Problem
from wormopt.model.constraint import Constraint
from wormopt.simulator import oracle
from wormopt.simulator.engine import Simulator
t.append(time.perf_counter())
import scipy.linalg
t.append(time.perf_counter())
model = Problem.from_cfg(cfg).model
oracle.enumerate_velocities(model, Constraint(model.n, budget=1))
t.append(time.perf_counter())
oracle.enumerate_velocities(model, Constraint(model.n))
t.append(time.perf_counter())
print(json.dumps([b - a for a, b in zip(t, t[1:])]))
import gc
gc.freeze()
"""
NAMES = ["import cli", "compose", "import simulator", "scipy.linalg", "numba cache load", "kernel, 2048"]


def _wall(cmd: list[str], cwd: str) -> tuple[float, str]:
    start = time.perf_counter()
    out = subprocess.run(cmd, cwd=cwd, check=True, capture_output=True, text=True).stdout
    return time.perf_counter() - start, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    py = sys.executable
    wormopt = str(Path(py).with_name("wormopt"))
    rows: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        env_cwd = tmp
        _wall([wormopt, "oracle", "budget=1", f"hydra.run.dir={tmp}/warm"], env_cwd)  # numba's cache, the index
        for r in range(args.rounds):
            rows.setdefault("interpreter", []).append(_wall([py, "-c", "pass"], env_cwd)[0])
            wall, out = _wall([py, "-c", STAGES], env_cwd)
            stages = json.loads(out.strip().splitlines()[-1])
            for name, seconds in zip(NAMES, stages):
                rows.setdefault(name, []).append(seconds)
            rows.setdefault("teardown (wall - interpreter - stages)", []).append(
                wall - rows["interpreter"][-1] - sum(stages)
            )
            for steady in ("fixed", "detect"):
                run = os.path.join(tmp, f"r{r}-{steady}")
                # a fresh store each time: the enumeration is simulated, not read back
                cmd = [wormopt, "oracle", f"sim.steady={steady}", f"hydra.run.dir={run}", f"oracle.store={run}-store"]
                rows.setdefault(f"wormopt oracle, sim.steady={steady}", []).append(_wall(cmd, env_cwd)[0])
            again = [*cmd[:-2], f"hydra.run.dir={run}-again", cmd[-1]]  # the detect run's store holds the table
            rows.setdefault("wormopt oracle, from the store", []).append(_wall(again, env_cwd)[0])
    width = max(map(len, rows))
    print(f"median of {args.rounds} rounds [s]")
    for name, values in rows.items():
        print(f"{name:<{width}}  {statistics.median(values):7.3f}  (min {min(values):.3f}, max {max(values):.3f})")


if __name__ == "__main__":
    main()
