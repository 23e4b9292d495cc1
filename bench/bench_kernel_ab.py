"""Benchmark: the batched kernel of another commit against this tree's, in one process, side by side.

A kernel change that keeps every number bitwise may still change its speed by a few per cent, less than this
machine drifts between two runs a minute apart; timed in separate processes the difference hides. Here both
versions of ``wormopt/simulator/kernels.py`` (this tree's and ``--rev``'s, loaded from ``git show`` under another
module name) advance the same N = 11 configurations (all 2,048) for ``--steps`` steps through ``Simulator.advance``,
in pairs whose order alternates, the plain variant and the one with energy sums; per pair the CPU time of this
tree's over ``--rev``'s, and their median. Every pair's final states are asserted bitwise equal.

Usage: python bench/bench_kernel_ab.py --rev REV [--pairs 6] [--steps 20000]
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType

import numpy as np

from wormopt.model.configuration import enumerate_configs
from wormopt.model.params import WormModel
from wormopt.simulator import engine, kernels

REPO = Path(__file__).resolve().parent.parent


def kernels_at(rev: str, folder: Path) -> ModuleType:
    """``wormopt/simulator/kernels.py`` as of ``rev``, imported as a module of its own (its numba cache beside it)."""
    source = subprocess.run(
        ["git", "show", f"{rev}:wormopt/simulator/kernels.py"], cwd=REPO, capture_output=True, text=True, check=True
    ).stdout
    path = folder / "kernels_rev.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location("kernels_rev", path)
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    sys.modules["kernels_rev"] = module  # numba's cache and its namedtuples look the module up
    spec.loader.exec_module(module)
    return module


def advance(sim: engine.Simulator, module: ModuleType, steps: int, energy: bool) -> tuple[float, bytes]:
    """CPU seconds (all threads) of one ``Simulator.advance`` of every configuration through ``module``'s
    advance_batch, and the final positions' bytes."""
    configs = enumerate_configs(sim.model.n)
    x, v = sim.initial_state(len(configs))
    sums = np.zeros((len(configs), kernels.N_ENERGY)) if energy else None
    original = engine.kernels.advance_batch
    engine.kernels.advance_batch = module.advance_batch
    try:
        start = time.process_time()
        sim.advance(x, v, configs, 0, steps, np.array([steps]), sums, 0 if energy else None)
        return time.process_time() - start, x.tobytes()
    finally:
        engine.kernels.advance_batch = original


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rev", required=True, help="the commit whose kernels.py is compared with this tree's")
    parser.add_argument("--pairs", type=int, default=6)
    parser.add_argument("--steps", type=int, default=20000)
    args = parser.parse_args()
    sim = engine.Simulator(WormModel())
    with tempfile.TemporaryDirectory() as folder:
        other = kernels_at(args.rev, Path(folder))
        for energy in (False, True):
            for module in (kernels, other):  # compile or load both variants before timing
                advance(sim, module, 10, energy)
            ratios = []
            for i in range(args.pairs):
                order = (kernels, other) if i % 2 == 0 else (other, kernels)
                timed = {id(m): advance(sim, m, args.steps, energy) for m in order}
                (mine, x_mine), (theirs, x_theirs) = timed[id(kernels)], timed[id(other)]
                assert x_mine == x_theirs, "the two kernels computed different states"
                ratios.append(mine / theirs)
            variant = "energy sums" if energy else "plain"
            shown = ", ".join(f"{r:.3f}" for r in ratios)
            print(f"{variant}: this tree / {args.rev}, CPU per pair: {shown}; median {np.median(ratios):.3f}")


if __name__ == "__main__":
    main()
