"""Where the shipped policy misses: how far its greedy choice is from the truth on the benchmark's problems that no
run of the preset gets within 1 % of after 32 evaluations.

    python bench/design_far.py [--csv bench/design.csv] [--mark 32]   # -> bench/design_far.md

Per problem: the segments in which the greedy choice and the truth differ, and the policy's log-probability of
each (the sum over its picks in increasing order, as the fine-tune computes it). A truth many segments away and
far less probable than the greedy choice is one that neither the beam nor a swap descent in the policy's order
reaches in a few evaluations.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import bench_design as bench
import numpy as np

from wormopt.atomic import atomic_path
from wormopt.config.compose import compose
from wormopt.config.resolve import Problem
from wormopt.design import policy_search
from wormopt.model import configuration


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--csv", type=Path, default=bench.HERE / "design.csv")
    parser.add_argument("--mark", type=int, default=32)
    parser.add_argument("--out", type=Path, default=bench.HERE / "design_far.md")
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    rows = bench.read_rows(args.csv)
    truth = bench.truths(rows)
    runs: dict[int, list[float]] = {}
    overrides: dict[int, str] = {}
    for r in rows:
        if r["role"] == "run" and r["method"] == "policy":
            p = int(r["problem"])
            runs.setdefault(p, []).append(bench.to_within(bench.parse_curve(r["curve"]), truth[p]["velocity"]))
            overrides[p] = r["overrides"]
    missed = [p for p in sorted(runs) if min(runs[p]) > args.mark]
    policy = policy_search.load_policy(policy_search.SHIPPED)
    lines = [
        f"# Where the shipped policy misses ({args.csv.name}, no run of `policy` within 1 % after {args.mark})",
        "",
        f"Command: `python bench/design_far.py --csv {args.csv.name} --mark {args.mark}`",
        "",
        "| problem | label | truth | greedy choice | segments that differ | log pi truth | log pi greedy |",
        "|---|---|---|---|---|---|---|",
    ]
    for p in missed:
        problem = Problem.from_cfg(compose([*bench.PHYSICS, *overrides[p].split()]))
        designer = policy_search.Designer(policy, policy_search.design_problem(problem), problem.model)
        greedy = designer.beam(1)[0]
        best = configuration.parse(truth[p]["config"], problem.constraint.n_segments)
        lp_greedy, lp_truth = designer.log_prob(np.array([greedy, best])).numpy()
        differ = int((greedy != best).sum())
        lines.append(
            f"| {p} | {truth[p]['label']} | `{truth[p]['config']}` | `{configuration.format(greedy)}` | {differ} "
            f"| {lp_truth:.1f} | {lp_greedy:.1f} |"
        )
    lines += ["", f"{len(missed)} of {len(runs)} problems."]
    with atomic_path(args.out) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
