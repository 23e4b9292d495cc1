"""Benchmark: does default training reach the oracle optimum, and how fast are the envs and PPO?

1. Step rates on one core: the paper env alone, the placement env alone, the batched paper VecEnv,
   and PPO training (timesteps/s of a default run).
2. Every Table 3/4 constraint (full actuation, masks center2/3/5, budgets 1..10) x 3 seeds with the
   default settings, two runs at a time (one core each): learned vs oracle, gap, timesteps at which the
   deterministic policy first reached the optimum, wall time.

Usage: python bench/bench_training.py [--seeds 3] [--jobs 2] [--only budget=6,budget=8] [OVERRIDES...]
e.g.   python bench/bench_training.py --seeds 10 --only budget=8 ppo.regularizer=entropy
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

CONSTRAINTS = [
    ["mask=none"],
    ["mask=center2"],
    ["mask=center3"],
    ["mask=center5"],
    *[[f"budget={k}"] for k in range(1, 11)],
]
ONE_CORE = ["sim.threads=1", "ppo.torch_threads=1"]


def one_run(overrides: list[str]) -> dict:
    from wormopt.config.compose import compose
    from wormopt.runs import train_task

    with tempfile.TemporaryDirectory() as tmp:
        r = train_task.run(compose([*overrides, *ONE_CORE]), Path(tmp), progress=False).to_json()
    return {
        "overrides": " ".join(overrides),
        "constraint": r["constraint"],
        "seed": r["seed"],
        "config": r["config"],
        "velocity_mps": r["velocity_mps"],
        "oracle_config": r["oracle_config"],
        "oracle_velocity_mps": r["oracle_velocity_mps"],
        "gap": r["gap"],
        "gap_mps": r["gap_mps"],
        "reached": r["reached_optimum"],
        "timesteps_to_optimum": r["timesteps_to_optimum"],
        "timesteps": r["timesteps"],
        "wall_s": r["wall_s"],
    }


def rate(fn, n: int) -> float:
    start = time.perf_counter()
    fn(n)
    return n / (time.perf_counter() - start)


def step_rates() -> None:
    import wormopt.env  # noqa: F401
    from wormopt.config.compose import compose
    from wormopt.config.resolve import EnvSpec, Problem
    from wormopt.env.factory import make_single_env, make_vec_env

    for label, overrides in (("paper env alone", []), ("placement env alone", ["budget=5"])):
        cfg = compose([*overrides, *ONE_CORE])
        env = make_single_env(EnvSpec.from_cfg(cfg), Problem.from_cfg(cfg))
        env.reset(seed=0)
        rng = np.random.default_rng(0)

        def steps(n: int, env=env, rng=rng) -> None:
            for _ in range(n):
                mask = env.unwrapped.action_masks()
                a = rng.choice(np.flatnonzero(mask)) if mask.size == 11 else mask.reshape(11, 2)[:, 1] * 1
                if env.step(a)[2:4] != (False, False):
                    env.reset()

        steps(5)
        print(f"  {label:28s} {rate(steps, 400):10,.0f} steps/s")
    cfg = compose(ONE_CORE)
    vec = make_vec_env(EnvSpec.from_cfg(cfg), Problem.from_cfg(cfg))
    vec.reset()
    ones = np.ones((vec.num_envs, 11), int)
    vec.step(ones)
    vec_rate = rate(lambda n: [vec.step(ones) for _ in range(n)], 40) * vec.num_envs
    print(f"  paper VecEnv ({vec.num_envs} copies)      {vec_rate:10,.0f} steps/s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("runs/bench_training.csv"))
    parser.add_argument("--only", default=None, help="comma-separated constraints, e.g. budget=6,mask=center2")
    parser.add_argument("overrides", nargs="*", help="extra overrides for every run")
    args = parser.parse_args()
    constraints = CONSTRAINTS if args.only is None else [[c] for c in args.only.split(",")]
    if args.only is None and not args.overrides:
        print("step rates, one core:")
        step_rates()
    jobs = [[*c, f"seed={s}", *args.overrides] for c in constraints for s in range(args.seeds)]
    start = time.perf_counter()
    # spawn, not fork: numba's OpenMP threading layer does not survive a fork
    with ProcessPoolExecutor(args.jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        rows = list(pool.map(one_run, jobs))
    wall = time.perf_counter() - start
    table = pd.DataFrame(rows)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out, index=False)
    table["timesteps_per_s"] = table["timesteps"] / table["wall_s"]
    print(f"  PPO training (default run)   {table['timesteps_per_s'].median():10,.0f} timesteps/s (median over runs)")
    print(
        table[
            [
                "constraint",
                "seed",
                "config",
                "velocity_mps",
                "oracle_velocity_mps",
                "gap_mps",
                "reached",
                "timesteps_to_optimum",
                "wall_s",
            ]
        ].to_string(index=False, float_format=lambda v: f"{v:.4f}")
    )
    print(
        f"reached the optimum: {int(table['reached'].sum())} of {len(table)} runs; "
        f"wall per run median {table['wall_s'].median():.1f} s, max {table['wall_s'].max():.1f} s; "
        f"{len(table)} runs in {wall:.0f} s on {args.jobs} cores"
    )


if __name__ == "__main__":
    main()
