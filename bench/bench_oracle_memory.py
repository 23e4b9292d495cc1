"""Benchmark: peak memory of a streamed oracle run for N = 20 without a budget (1,048,576 configurations).

Runs shards of the enumeration in one process (by default 1 of 16: 65,536 configurations, one full chunk) with short
gait windows (memory does not depend on the number of cycles), then what ``wormopt oracle`` does with the table:
stores it (``.npz``) and streams ``oracle.csv`` into a temporary directory; prints the peak resident set size after
start-up, after the enumeration and after the output.

Usage: python bench/bench_oracle_memory.py [--shards 1] [--of 16] [--cycles 1]

The whole command, measured once (about 10 CPU minutes with one-cycle windows):
``/usr/bin/time -v wormopt oracle dynamics.n_segments=20 sim.warmup_cycles=1 sim.measure_cycles=1``
("Maximum resident set size").
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

from wormopt.model.constraint import Constraint
from wormopt.model.params import WormModel
from wormopt.runs import oracle_task
from wormopt.simulator import oracle
from wormopt.simulator.store import OracleStore


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux reports KiB


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shards", type=int, default=1, help="how many shards to run")
    parser.add_argument("--of", type=int, default=16, help="shards the enumeration is split into")
    parser.add_argument("--cycles", type=int, default=1, help="warm-up and measured cycles each")
    args = parser.parse_args()
    n = 20
    model = WormModel().with_(
        dynamics={"n_segments": n}, sim={"warmup_cycles": args.cycles, "measure_cycles": args.cycles}
    )
    constraint = Constraint(n)
    oracle.enumerate_velocities(model, Constraint(n, budget=1))  # compile or load the cache
    before = peak_mb()
    start = time.perf_counter()
    tables = [oracle.enumerate_velocities(model, constraint, shard=(i, args.of)) for i in range(args.shards)]
    merged = oracle.merge(tables)
    rows = len(merged)
    enumerated = peak_mb()
    with tempfile.TemporaryDirectory() as out:
        OracleStore(Path(out) / "store").save(merged, model, constraint)
        oracle_task.write_csv(merged, Path(out) / "oracle.csv")
    print(
        f"N={n}: {rows:,} of {oracle.count_configurations(constraint):,} configurations in {args.shards}/{args.of} "
        f"shards, chunk {oracle.CHUNK_ROWS:,}: {time.perf_counter() - start:.1f} s wall; peak RSS {before:.0f} MB "
        f"after start-up, {enumerated:.0f} MB after the enumeration, {peak_mb():.0f} MB after storing it and "
        "writing oracle.csv"
    )


if __name__ == "__main__":
    main()
