"""Compile every variant of the simulator's kernels into numba's on-disk cache ahead of use:
``python -m wormopt.simulator.precompile``.

A process that finds a kernel variant uncompiled spends seconds to half a minute compiling it (every variant, 79 s
of CPU in one process; docs/simulator-speed.md), and processes started together (a sweep's
workers, the test suite's) each compile their own. Run once beforehand, every later process loads the variants
from the cache. ``make test`` runs it beside lint. The variants are split over two processes of about equal
compile time; numba's cache takes entries from several processes, as parallel workers fill it anyway.
"""

from __future__ import annotations

import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import numpy as np

from wormopt.model.params import Gait, Phase, WormModel
from wormopt.simulator import engine, kernels

# (gait.phase, batch size, energy sums): batches below engine.SMALL_BATCH take the body kernel, the rest the batched
# kernel; the body kernel has one variant, the batched one a variant per (shared or ranked drive, energy or not).
# Two groups of about equal compile time (measured, CPU seconds: 40 and 39).
BODY = engine.SMALL_BATCH - 1
BATCH = engine.SMALL_BATCH
GROUPS: tuple[tuple[tuple[Phase, int, bool], ...], ...] = (
    ((Phase.index, BATCH, False), (Phase.rank, BATCH, True)),
    ((Phase.index, BODY, True), (Phase.index, BATCH, True), (Phase.rank, BATCH, False)),
)


def compile_variant(phase: Phase, batch: int, energy: bool) -> None:
    """Run the kernel variant that ``Simulator.advance`` takes for this batch for a few steps (numba compiles and
    caches it on its first call)."""
    sim = engine.Simulator(WormModel(gait=Gait(phase=phase)))
    x, v = sim.initial_state(batch)
    sums = np.zeros((batch, kernels.N_ENERGY)) if energy else None
    sim.advance(x, v, np.ones((batch, sim.model.n), dtype=bool), 0, 2, np.array([2]), sums, 0 if energy else None)


def compile_group(index: int) -> float:
    """Compile group ``index`` of :data:`GROUPS` (the second also the reference kernel); its wall seconds."""
    start = time.perf_counter()
    for variant in GROUPS[index]:
        compile_variant(*variant)
    if index == 1:
        sim = engine.Simulator(WormModel())
        x, v = sim.initial_state(1)
        sim.reference(x[0], v[0], np.ones(sim.model.n, dtype=bool), 0, 2, np.array([2]))
    return time.perf_counter() - start


def main() -> int:
    # spawned, not forked: numba's threading layer is not safe to fork
    with ProcessPoolExecutor(len(GROUPS), mp_context=get_context("spawn")) as pool:
        walls = list(pool.map(compile_group, range(len(GROUPS))))
    print(f"simulator kernels compiled or loaded from numba's cache in {max(walls):.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
