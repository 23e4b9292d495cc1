"""Benchmark: the full N = 11 oracle (2048 configurations, 10 gait cycles each) with the defaults.

Times, in one run on this machine:
  * the batched kernel (``Simulator.steady_state`` on all 2048 configurations), warm, median of 5;
  * a straightforward numba loop of the reference scheme (``kernels.reference_run``, docs/model.md's
    formulas, one configuration at a time, one thread), on a random sample, as configurations/s;
  * the whole warm command ``wormopt oracle`` (start-up, Hydra, the run directory, the CSV), median of 3.

Usage: python bench/bench_oracle.py [--sample 96] [--repeat 5] [--kernel-only]
(``--kernel-only`` times the batched kernel alone, for before/after comparisons of the fast path: ``steady_state``
with the energy sums, ``advance`` without; ``--cpu`` with ``NUMBA_NUM_THREADS=1`` measures process time, which other
jobs on a shared machine disturb less than wall time.)
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from wormopt.model.configuration import enumerate_configs
from wormopt.model.params import WormModel
from wormopt.simulator.engine import Simulator

CLOCK = time.perf_counter  # wall time; --cpu switches to process time (steadier on a shared machine, one thread)


def timed(fn, repeat: int) -> list[float]:
    out = []
    for _ in range(repeat):
        start = CLOCK()
        fn()
        out.append(CLOCK() - start)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sample", type=int, default=96, help="configurations for the reference loop")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--kernel-only", action="store_true", help="time only the batched kernel")
    parser.add_argument("--cpu", action="store_true", help="process time instead of wall time (use with 1 thread)")
    args = parser.parse_args()
    global CLOCK
    if args.cpu:
        CLOCK = time.process_time

    model = WormModel()
    sim = Simulator(model)
    configs = enumerate_configs(model.n)
    n_steps = sim.measurement_marks()[2]
    mass_steps = len(configs) * n_steps * (model.n + 1)
    sim.steady_state(configs[:2])  # compile or load the cache
    fast = timed(lambda: sim.steady_state(configs), args.repeat)
    fast_med = statistics.median(fast)
    if args.kernel_only:
        # the same steps through Simulator.advance, which sums no energy: the kernel's bare cost
        def bare() -> None:
            x, v = sim.initial_state(len(configs))
            sim.advance(x, v, configs, 0, n_steps, sim._marks())

        plain = timed(bare, args.repeat)
        for name, times in (("steady_state", fast), ("advance, no energy", plain)):
            print(
                f"oracle N={model.n}: {name:18s} median {statistics.median(times):.3f} s of {args.repeat} "
                f"(min {min(times):.3f}, max {max(times):.3f})"
            )
        return

    sample = configs[np.random.default_rng(0).choice(len(configs), args.sample, replace=False)]
    x0, v0 = sim.initial_state(1)
    sim.reference(x0[0].copy(), v0[0].copy(), sample[0], 0, 10)  # compile

    def reference_loop() -> None:
        for active in sample:
            sim.reference(x0[0].copy(), v0[0].copy(), active, 0, n_steps)

    ref = timed(reference_loop, 1)[0]
    ref_per_config = ref / len(sample)

    with tempfile.TemporaryDirectory() as tmp:
        cmd = [str(Path(sys.executable).with_name("wormopt")), "oracle", f"hydra.run.dir={tmp}/run"]
        subprocess.run(cmd, check=True, capture_output=True)  # warm
        command = timed(lambda: subprocess.run(cmd, check=True, capture_output=True), 3)

    print(f"oracle N={model.n}: {len(configs)} configurations x {n_steps} steps x {model.n + 1} masses")
    print(
        f"  batched kernel      median {fast_med:.3f} s of {args.repeat} (min {min(fast):.3f}, max {max(fast):.3f})"
        f"  {len(configs) / fast_med:,.0f} configurations/s  {mass_steps / fast_med:.3g} mass-steps/s"
    )
    print(
        f"  reference loop      {ref_per_config * 1e3:.1f} ms/configuration over {len(sample)} "
        f"({1 / ref_per_config:,.1f} configurations/s; full oracle would take {ref_per_config * len(configs):.0f} s)"
    )
    print(f"  speed-up            {ref_per_config * len(configs) / fast_med:.1f}x")
    print(
        f"  wormopt oracle      median {statistics.median(command):.2f} s wall of 3 "
        f"(min {min(command):.2f}, max {max(command):.2f}), warm numba cache"
    )


if __name__ == "__main__":
    main()
