"""Probe: the pretrained policy (method=policy) on held-out problems of the test family, against the oracle.

A handful of problems from ``conf/problems/test.yaml`` (stream ``PROBE_SEED``, none in pretraining's pool:
another family and another stream, checked) whose constraint the oracle enumerates (N <= ``--max-n``), at the
model's defaults. Per problem: the oracle's optimum (stored under ``OUT/oracle-store``, not charged), then
``method=policy`` and ``method=block`` under a cap of 32 evaluations; for each, whether the best configuration
after 1, 10 and 32 evaluations is within 1 % of the optimum (wormopt.model.gap.velocity_gap). Writes
``bench/design_probe.csv`` (``--table``) and prints the counts. The full benchmark (bench_design.py) is another.

Usage: python bench/bench_design_probe.py [--policy RUN_DIR_OR_ZIP] [--problems 8] [--max-n 14] [--out bench-out]
"""

from __future__ import annotations

import argparse
import csv
import math
import time
from pathlib import Path

from bench_design import pretraining_pool, pretraining_record  # beside this script

from wormopt.config import problem_family
from wormopt.config.compose import compose
from wormopt.model.gap import velocity_gap
from wormopt.runs.parts import searcher
from wormopt.runs.search_task import search_from_cfg

PROBE_SEED = 7  # the probe's stream of the test family
CAP = 32
AFTER = (1, 10, 32)


def problems(count: int, max_n: int, policy: str | None) -> list[problem_family.DesignProblem]:
    test = problem_family.from_cfg(compose(["problems=test"]))
    pool = set(pretraining_pool(pretraining_record(policy)))  # as the benchmark re-samples it
    drawn = [p for p in problem_family.sample_many(test, 50 * count, PROBE_SEED) if p.n_segments <= max_n]
    assert not set(drawn) & pool
    return drawn[:count]


def best_after(rows: list, n: int) -> float:
    kept = [r for r in rows if r.evaluations <= n and not math.isnan(r.best_velocity_mps)]
    return kept[-1].best_velocity_mps if kept else math.nan


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default=None, help="a pretraining run directory or model.zip (default: shipped)")
    parser.add_argument("--problems", type=int, default=8)
    parser.add_argument("--max-n", type=int, default=14)
    parser.add_argument("--out", type=Path, default=Path("bench-out"))
    parser.add_argument("--table", type=Path, default=Path(__file__).parent / "design_probe.csv")
    args = parser.parse_args()
    rows = []
    for p in problems(args.problems, args.max_n, args.policy):
        base = [*p.overrides(), f"runs_root={args.out}", f"method.max_evaluations={CAP}"]
        for method in ("policy", "block"):
            extra = [f"method.policy={args.policy}"] if method == "policy" and args.policy else []
            cfg = compose([*base, f"method={method}", f"method.max_evaluations={CAP}", *extra])
            start = time.perf_counter()
            result, fields = search_from_cfg(cfg, searcher(cfg) if method == "policy" else None)
            optimum = fields["oracle_velocity_mps"]
            row = {"problem": p.label, "method": method, "oracle_velocity_mps": optimum, "wall_s": 0.0}
            for n in AFTER:
                v = best_after(result.rows, n)
                row[f"within_1pct_after_{n}"] = velocity_gap(v, optimum)["reached_optimum"]
                row[f"gap_after_{n}"] = velocity_gap(v, optimum)["gap"]
            row["wall_s"] = round(time.perf_counter() - start, 2)
            rows.append(row)
            print({k: (round(v, 4) if isinstance(v, float) else v) for k, v in row.items()}, flush=True)
    with open(args.table, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    for method in ("policy", "block"):
        mine = [r for r in rows if r["method"] == method]
        counts = ", ".join(f"{sum(r[f'within_1pct_after_{n}'] for r in mine)}/{len(mine)} after {n}" for n in AFTER)
        print(f"{method}: within 1 % of the oracle {counts}")


if __name__ == "__main__":
    main()
