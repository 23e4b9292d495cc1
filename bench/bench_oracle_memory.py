"""Benchmark: peak memory of the oracle, streamed (``enumerate``) and merged from stored shards (``merge``).

``enumerate`` (the default): runs shards of the N = 20 enumeration without a budget (1,048,576 configurations) in
one process (by default 1 of 16: 65,536 configurations, one full chunk) with short gait windows (memory does not
depend on the number of cycles), then what ``wormopt oracle`` does with the table: stores it (``.npz``) and streams
``oracle.csv`` into a temporary directory; prints the peak resident set size after start-up, after the enumeration
and after the output.

``merge``: for each case N:SHARDS (default 20:4 and 24:8) fabricates the stored shards of the N-segment enumeration
without a budget (the real configuration order, seeded random numbers in every other column) under a temporary store,
keyed as ``wormopt sweep method=exhaustive dynamics.n_segments=N oracle.shards=SHARDS oracle.shard=i`` stores them,
then runs the real merge, ``wormopt oracle dynamics.n_segments=N oracle.shards=SHARDS``, in a subprocess under
``/usr/bin/time -v`` and prints its maximum resident set size and wall time. It measures whichever ``wormopt`` is
imported (set PYTHONPATH to measure another checkout: one whose tables hold configurations as strings is
fabricated with strings).

Usage: python bench/bench_oracle_memory.py [--shards 1] [--of 16] [--cycles 1]
       python bench/bench_oracle_memory.py merge [--cases 20:4,24:8] [--seed 0] [--out DIR]

The whole enumerating command, measured once (about 10 CPU minutes with one-cycle windows):
``/usr/bin/time -v wormopt oracle dynamics.n_segments=20 sim.warmup_cycles=1 sim.measure_cycles=1``
("Maximum resident set size").
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import wormopt
from wormopt.model.constraint import Constraint
from wormopt.model.params import WormModel
from wormopt.runs import oracle_task
from wormopt.simulator import oracle
from wormopt.simulator.oracle import OracleTable
from wormopt.simulator.store import OracleStore


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux reports KiB


def enumerate_main(args: argparse.Namespace) -> None:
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
        f"N={n}: {rows:,} of {constraint.count:,} configurations in {args.shards}/{args.of} "
        f"shards, chunk {oracle.CHUNK_ROWS:,}: {time.perf_counter() - start:.1f} s wall; peak RSS {before:.0f} MB "
        f"after start-up, {enumerated:.0f} MB after the enumeration, {peak_mb():.0f} MB after storing it and "
        "writing oracle.csv"
    )


# -- merge: fabricated shards, the real command ------------------------------------------------------------------


def ordered_codes(n: int) -> np.ndarray:
    """Every configuration of n <= 32 segments in the oracle's order (by number of active segments, then the
    chosen segments' tuples lexicographically), as uint32 codes with segment 1 in the highest of the n bits.
    Within one count, lexicographic order of the tuples is descending order of these codes: the first segment
    where two sets differ is the highest differing bit, and the set holding it comes first."""
    codes = np.arange(2**n, dtype=np.uint32)
    count = np.bitwise_count(codes)
    return np.concatenate([codes[count == k][::-1] for k in range(n + 1)])


def packed(codes: np.ndarray, n: int) -> np.ndarray:
    """uint8 (R, ceil(n/8)): the codes' configurations as ``np.packbits`` packs them (segment 1 first, padded)."""
    width = (n + 7) // 8
    shifted = (codes.astype(np.uint32) << np.uint32(8 * width - n)).astype(">u4")
    return shifted.view(np.uint8).reshape(-1, 4)[:, 4 - width :].copy()


def check_order() -> None:
    """The fabricated order is the oracle's (:func:`oracle.iter_configurations`), on small N of 1 and 2 bytes."""
    for n in (5, 8, 11):
        c = Constraint(n)
        rows = np.concatenate(list(oracle.iter_configurations(c, 0, c.count)))
        assert np.array_equal(packed(ordered_codes(n), n), np.packbits(rows, axis=1)), n


def column(bits: np.ndarray, n: int):
    """The configuration column the imported code holds: packed, or (a checkout before it) a list of strings."""
    try:
        from wormopt.simulator.configs import Configurations
    except ImportError:
        chars = np.where(np.unpackbits(bits, axis=1, count=n).astype(bool), ord("X"), ord(".")).astype(np.uint8)
        return chars.view(f"S{n}")[:, 0].astype(f"U{n}").tolist()
    return Configurations(bits, n)


def fabricate(n: int, shards: int, overrides: list[str], seed: int) -> int:
    """Store the ``shards`` shards of the N-segment enumeration as the command keys them; returns the rows."""
    from wormopt.config import enumeration
    from wormopt.config.compose import compose
    from wormopt.config.resolve import Problem

    cfg = compose(overrides)
    problem = Problem.from_cfg(cfg)
    store = OracleStore(enumeration.store_root(cfg))
    codes = ordered_codes(n)
    for i in range(shards):
        lo, hi = oracle.shard_range(len(codes), (i, shards))
        rng = np.random.default_rng([seed, n, i])
        part = codes[lo:hi]
        v = rng.normal(0.05, 0.03, hi - lo)
        p = rng.uniform(0.1, 2.0, hi - lo)
        cot = np.where(v > 0, p / (problem.model.n + 1) / 0.07 / 9.8 / np.where(v > 0, v, 1.0), np.nan)
        table = OracleTable(
            column(packed(part, n), n),
            np.bitwise_count(part).astype(int),
            v,
            rng.uniform(0.0, 1e-4, hi - lo),
            p,
            1.4 * p,
            cot,
        )
        store.save(table, problem.model, problem.constraint, (i, shards))
        del table
    return len(codes)


def measure(command: list[str], env: dict[str, str]) -> tuple[float, str, int]:
    """``command`` under ``/usr/bin/time -v``: its maximum resident set [MB], wall time (as time prints it) and
    exit code."""
    done = subprocess.run(["/usr/bin/time", "-v", *command], env=env, capture_output=True, text=True)
    rss = re.search(r"Maximum resident set size \(kbytes\): (\d+)", done.stderr)
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (\S+)", done.stderr)
    if rss is None or wall is None:
        raise RuntimeError(done.stderr[-2000:])
    return int(rss.group(1)) / 1024, wall.group(1), done.returncode


def merge_main(args: argparse.Namespace) -> None:
    check_order()
    root = Path(wormopt.__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": str(root)}
    print(f"wormopt from {root}")
    for case in args.cases.split(","):
        n, shards = (int(x) for x in case.split(":"))
        with tempfile.TemporaryDirectory() as tmp:
            base = [f"dynamics.n_segments={n}", f"oracle.store={tmp}/store", f"runs_root={tmp}/runs"]
            start = time.perf_counter()
            rows = fabricate(n, shards, base, args.seed)
            made = time.perf_counter() - start
            run_dir = Path(tmp) / "run"
            command = [sys.executable, "-m", "wormopt.cli.main", "oracle", *base, f"oracle.shards={shards}"]
            rss, wall, code = measure([*command, f"hydra.run.dir={run_dir}"], env)
            result = json.loads((run_dir / "result.json").read_text()) if code == 0 else {}
            csv = run_dir / oracle_task.CSV
            print(
                f"N={n}, {shards} shards, {rows:,} rows (fabricated in {made:.0f} s): exit {code}, "
                f"max RSS {rss:.0f} MB, wall {wall}; n_configs {result.get('n_configs')}, "
                f"oracle.csv {csv.stat().st_size / 1e6 if csv.exists() else 0:.0f} MB"
            )
            if args.out is not None and csv.exists():  # to compare two checkouts' files byte for byte
                Path(args.out).mkdir(parents=True, exist_ok=True)
                os.replace(csv, Path(args.out) / f"oracle-n{n}-shards{shards}.csv")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mode", nargs="?", choices=["enumerate", "merge"], default="enumerate")
    parser.add_argument("--shards", type=int, default=1, help="enumerate: how many shards to run")
    parser.add_argument("--of", type=int, default=16, help="enumerate: shards the enumeration is split into")
    parser.add_argument("--cycles", type=int, default=1, help="enumerate: warm-up and measured cycles each")
    parser.add_argument("--cases", default="20:4,24:8", help="merge: N:SHARDS, comma-separated")
    parser.add_argument("--seed", type=int, default=0, help="merge: seed of the fabricated numbers")
    parser.add_argument("--out", default=None, help="merge: keep each oracle.csv in this directory")
    args = parser.parse_args()
    merge_main(args) if args.mode == "merge" else enumerate_main(args)


if __name__ == "__main__":
    main()
