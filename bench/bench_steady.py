"""Benchmark: the steady-state detector (``sim.steady=detect``) against the fixed 6 + 4 window.

For all 2,048 N = 11 configurations and a seeded random sample of N = 20 ones: simulated gait cycles per configuration
(median, mean) and the largest deviation of the detector's velocity from the fixed window's, with the target
"within 0.1 % or 1e-6 m/s". Wall times are of one run each on this machine (shared cores: indicative only).

Usage: python bench/bench_steady.py [--sample 512] [--seed 0]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from wormopt.model.configuration import enumerate_configs
from wormopt.model.params import WormModel
from wormopt.simulator.engine import Simulator


def compare(model: WormModel, configs: np.ndarray, label: str) -> bool:
    start = time.perf_counter()
    fixed = Simulator(model).steady_state(configs)
    t_fixed = time.perf_counter() - start
    start = time.perf_counter()
    detected = Simulator(model.with_(sim={"steady": "detect"})).steady_state(configs)
    t_detect = time.perf_counter() - start
    err = np.abs(detected.velocity - fixed.velocity)
    ok = (err <= 1e-3 * np.abs(fixed.velocity)) | (err <= 1e-6)
    moving = np.abs(fixed.velocity) > 1e-3
    cycles = detected.cycles
    print(
        f"{label}: {len(configs)} configurations; cycles median {np.median(cycles):g} mean {cycles.mean():.2f} "
        f"(fixed {fixed.cycles[0]:g}: {fixed.cycles[0] / np.median(cycles):.2f}x fewer on the median, "
        f"{fixed.cycles.sum() / cycles.sum():.2f}x in total); {int((cycles == fixed.cycles[0]).sum())} fell back "
        f"to the fixed window"
    )
    print(
        f"  within 0.1 % or 1e-6 m/s: {int(ok.sum())}/{len(configs)}; max |dv| {err.max():.2e} m/s; "
        f"max relative (|v| > 1e-3) {np.max(err[moving] / np.abs(fixed.velocity[moving])):.2e}; "
        f"wall fixed {t_fixed:.2f} s, detect {t_detect:.2f} s"
    )
    return bool(ok.all())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sample", type=int, default=512, help="N = 20 configurations")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    model = WormModel()
    Simulator(model).steady_state(enumerate_configs(11)[:2])  # compile or load the cache
    ok = compare(model, enumerate_configs(11), "N=11 all")
    rng = np.random.default_rng(args.seed)
    sample = rng.random((args.sample, 20)) < rng.random((args.sample, 1))  # activation densities spread over 0..1
    ok &= compare(model.with_(dynamics={"n_segments": 20}), sample, f"N=20 sample (seed {args.seed})")
    print("targets met" if ok else "targets NOT met")


if __name__ == "__main__":
    main()
