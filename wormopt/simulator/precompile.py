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
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from functools import partial
from multiprocessing import get_context

import numpy as np

from wormopt.model.params import Gait, Phase, WormModel
from wormopt.simulator import engine, kernels

BODY = engine.SMALL_BATCH - 1
BATCH = engine.SMALL_BATCH


def compile_variant(phase: Phase, batch: int, energy: bool) -> None:
    """Run the kernel variant that ``Simulator.advance`` takes for this batch for a few steps (numba compiles and
    caches it on its first call): batches below engine.SMALL_BATCH take the body kernel (one variant), the rest
    the batched kernel (a variant per shared or ranked drive, energy sums or not)."""
    sim = engine.Simulator(WormModel(gait=Gait(phase=phase)))
    x, v = sim.initial_state(batch)
    sums = np.zeros((batch, kernels.N_ENERGY)) if energy else None
    sim.advance(x, v, np.ones((batch, sim.model.n), dtype=bool), 0, 2, np.array([2]), sums, 0 if energy else None)


def compile_reference() -> None:
    """Run the reference kernel for a few steps."""
    sim = engine.Simulator(WormModel())
    x, v = sim.initial_state(1)
    sim.reference(x[0], v[0], np.ones(sim.model.n, dtype=bool), 0, 2, np.array([2]))


# Two groups of about equal compile time (measured, CPU seconds: 40 and 39), one per process
GROUPS: tuple[tuple[Callable[[], None], ...], ...] = (
    (partial(compile_variant, Phase.index, BATCH, False), partial(compile_variant, Phase.rank, BATCH, True)),
    (
        partial(compile_variant, Phase.index, BODY, True),
        partial(compile_variant, Phase.index, BATCH, True),
        partial(compile_variant, Phase.rank, BATCH, False),
        compile_reference,
    ),
)


def compile_group(index: int) -> float:
    """Compile group ``index`` of :data:`GROUPS`; its wall seconds."""
    start = time.perf_counter()
    for compile_one in GROUPS[index]:
        compile_one()
    return time.perf_counter() - start


def main() -> int:
    # spawned, not forked: numba's threading layer is not safe to fork
    with ProcessPoolExecutor(len(GROUPS), mp_context=get_context("spawn")) as pool:
        walls = list(pool.map(compile_group, range(len(GROUPS))))
    print(f"simulator kernels compiled or loaded from numba's cache in {max(walls):.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
