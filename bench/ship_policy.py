"""Ship a finished pretraining run as the package's policy: its model.zip becomes
wormopt/design/policies/default.zip and its record's figures default.json.

default.json keeps what bench/bench_design.py and docs/design.md read: the command, the family's ranges as
pretrained (``problems``: the yaml may change later, and the benchmark re-samples the pool from these to assert
that no test problem was met in pretraining), the pool, the cost (evaluations, cycles, wall time), the inputs,
and ``v_full_mps``: the pool problems' full activations (the reward's scale), simulated again here in the run's
physics, which gives the bits pretraining simulated (the simulator is deterministic).

Usage: python bench/ship_policy.py RUN_DIR [--out wormopt/design/policies] [--name default]
The shipped policy before the present one is kept as bench/policies/v1.{zip,json}, and policies pretrained to be
compared but not shipped as bench/policies/NAME.{zip,json} (docs/design-benchmark.md).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

import numpy as np
from bench_design import family_ranges, pretraining_pool  # beside this script

from wormopt.atomic import atomic_path
from wormopt.config.compose import compose
from wormopt.env.family import Task
from wormopt.model.params import WormModel

ROOT = Path(__file__).resolve().parents[1]
KEPT = (
    "command", "family", "pool", "n_max", "features", "timesteps", "total_timesteps", "evaluations", "cycles",
    "problems_met", "wall_s", "mean_return_last", "seed", "versions", "git_commit", "started", "updated",
)  # fmt: skip


def shipped_record(run_dir: Path) -> dict:
    import yaml

    result = json.loads((run_dir / "result.json").read_text())
    assert result["command"] == "pretrain" and result["status"] == "done", f"{run_dir} is not a finished pretraining"
    overrides = yaml.safe_load((run_dir / ".hydra" / "overrides.yaml").read_text())
    record = {k: result[k] for k in KEPT if k in result}
    record["command"] = "wormopt pretrain " + " ".join(overrides)
    record["problems"] = family_ranges(result)
    base = WormModel.from_cfg(compose([o for o in overrides if not o.startswith("problems")]))
    full = []
    for p in pretraining_pool(result):
        task = Task.of(p, base)
        task.velocities(np.zeros((0, p.n_segments), dtype=bool))  # the first call simulates v_full, as pretraining
        full.append(float(task.full))
    record["v_full_mps"] = {
        "min": min(full), "median": float(np.median(full)), "max": max(full),
        "source": "each pool problem's full activation, simulated again in the run's physics (bench/ship_policy.py)",
    }  # fmt: skip
    return record


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--out", type=Path, default=ROOT / "wormopt" / "design" / "policies")
    parser.add_argument("--name", default="default", help="NAME.zip and NAME.json (bench/policies: one tried)")
    args = parser.parse_args(argv)
    record = shipped_record(args.run_dir)
    with atomic_path(args.out / f"{args.name}.zip") as tmp:
        shutil.copyfile(args.run_dir / "model.zip", tmp)
    with atomic_path(args.out / f"{args.name}.json") as tmp:
        tmp.write_text(json.dumps(record, indent=2) + "\n")
    cost = f"{record['evaluations']:,} evaluations, {record['wall_s']:.0f} s"
    print(f"shipped {args.run_dir}: {cost}: {record['command']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
