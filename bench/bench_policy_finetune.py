"""Does method=policy's fine-tune help? Held-out problems of the test family (stream ``STREAM``, N in [--min-n,
--max-n], budget 3 to 5, more than 200 and at most 5000 configurations), ``method.max_evaluations=100``, seeds
0 to 2, each with the fine-tune off and with the settings given; the gap of the best velocity to the oracle's
optimum (stored under ``--out``, not charged) and the evaluations spent.

Usage: nice -n 10 python bench/bench_policy_finetune.py [--problems 3] [--seeds 3] [--min-n 12] [--max-n 20]
[--beam 32] [--settings off 0:0.001 0:0.01] [--out bench-out] (a setting is finetune_after:lr, or off)
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from wormopt.config import problem_family
from wormopt.config.compose import compose
from wormopt.model.gap import velocity_gap
from wormopt.runs.parts import searcher
from wormopt.runs.search_task import search_from_cfg

STREAM = 11  # not bench_design_probe's 7
CAP = 100


def problems(count: int, low: int, high: int) -> list[problem_family.DesignProblem]:
    test = problem_family.from_cfg(compose(["problems=test"]))
    drawn = problem_family.sample_many(test, 200 * count, STREAM)
    fit = [
        p for p in drawn if low <= p.n_segments <= high and 3 <= p.budget <= 5 and 200 < p.constraint().count <= 5000
    ]
    return fit[:count]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", type=int, default=3)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--min-n", type=int, default=12)
    parser.add_argument("--max-n", type=int, default=20)
    parser.add_argument("--beam", type=int, default=32)
    parser.add_argument("--settings", nargs="+", default=["off", "0:0.001", "0:0.01"])
    parser.add_argument("--out", type=Path, default=Path("bench-out"))
    args = parser.parse_args()
    gaps: dict[str, list[float]] = {s: [] for s in args.settings}
    evaluations: dict[str, list[int]] = {s: [] for s in args.settings}
    for p in problems(args.problems, args.min_n, args.max_n):
        for setting in args.settings:
            after, lr = setting.split(":") if setting != "off" else ("-1", "0.001")
            for seed in range(args.seeds):
                over = [
                    *p.overrides(),
                    "method=policy",
                    f"method.max_evaluations={CAP}",
                    f"seed={seed}",
                    f"method.design.beam={args.beam}",
                ]
                over += [f"method.design.finetune_after={after}", f"method.design.lr={lr}", f"runs_root={args.out}"]
                cfg = compose(over)
                start = time.perf_counter()
                result, fields = search_from_cfg(cfg, searcher(cfg))
                gap = velocity_gap(result.best_velocity_mps, fields["oracle_velocity_mps"])["gap"]
                gaps[setting].append(gap)
                evaluations[setting].append(result.evaluations)
                steps, tuned = result.notes["finetune_steps"], result.notes["sampled_finetuned"]
                print(
                    f"{p.label} count={p.constraint().count} {setting} seed={seed} gap={gap:.4f} "
                    f"evals={result.evaluations} steps={steps} tuned={tuned} stop={result.stop} "
                    f"wall={time.perf_counter() - start:.1f}s",
                    flush=True,
                )
    for setting, g in gaps.items():
        hits = sum(x <= 0.01 for x in g)
        spent = statistics.mean(evaluations[setting])
        print(
            f"beam {args.beam}, {setting}: mean gap {statistics.mean(g):.4f}, max {max(g):.4f}, "
            f"within 1 % {hits}/{len(g)}, mean evaluations {spent:.1f}"
        )


if __name__ == "__main__":
    main()
