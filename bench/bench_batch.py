"""Benchmark: what one configuration costs alone, in a small batch and in a large one (issue 16 §6).

At each N, ``Simulator.steady_state`` (docs/model.md defaults: the fixed 6 + 4 cycle window) times batches of 1, 8
and 256 seeded random configurations with round(N / 3) active segments, along two paths side by side in every round:
``batched``, every batch through ``kernels.advance_batch`` (the path before the small-batch kernel:
``engine.SMALL_BATCH = 0``), and ``auto``, the simulator's own choice (batches below ``engine.SMALL_BATCH`` laid out
along the body by ``body_kernel.advance_body``). A batch of 256 takes the batched kernel on both paths, so it is timed
once per round. Per round and path: wall time per configuration (the batch of 1 is the mean of ``--lone`` lone
calls); the ratio to the same round's share of 256 is taken per round, and every figure is the median over rounds.
CPU time is recorded too, for the ratios an idle machine would give (see ``markdown``).

Optionally (``--search ROUNDS``) it also times ``wormopt search method=anneal dynamics.n_segments=30 budget=10
method.max_evaluations=400`` and ``method=greedy`` on both paths, each a fresh process (start-up included), and
(``--compile``) what each kernel's first compile and cached load cost.

Usage: python bench/bench_batch.py [--rounds 5] [--lone 8] [--search ROUNDS] [--compile] [--out bench/batch]
Writes OUT.csv (one row per N, batch and path) and OUT.md.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
import pandas as pd

from wormopt.model.params import WormModel
from wormopt.simulator import engine, kernels
from wormopt.simulator.engine import Simulator

SEGMENTS = (11, 20, 30, 40)
BATCHES = (1, 8, 256)
PATHS = {"batched": 0, "auto": engine.SMALL_BATCH}  # engine.SMALL_BATCH for each path
SEARCH = ["dynamics.n_segments=30", "budget=10", "method.max_evaluations=400"]
THREADS = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]  # the simulator's default: every core


def configurations(n: int, count: int, seed: int) -> np.ndarray:
    """count configurations of n segments, round(n / 3) of them active, seeded."""
    rng = np.random.default_rng(seed)
    out = np.zeros((count, n), dtype=bool)
    for row in out:
        row[rng.choice(n, max(1, round(n / 3)), replace=False)] = True
    return out


def per_configuration(sim: Simulator, configs: np.ndarray, batch: int, path: str) -> tuple[float, float]:
    """Wall and CPU seconds (all threads) per configuration of steady_state on batches of `batch` rows along `path`."""
    engine.SMALL_BATCH = PATHS[path]
    calls = [configs[i : i + batch] for i in range(0, len(configs), batch)]
    start, cpu = time.perf_counter(), time.process_time()
    for rows in calls:
        sim.steady_state(rows)
    return (time.perf_counter() - start) / len(configs), (time.process_time() - cpu) / len(configs)


def width(batch: int, path: str) -> int:
    """Threads a batch keeps busy: chunks of kernels.CHUNK on the batched kernel, one part per row on the body one."""
    parts = batch if batch < PATHS[path] else -(-batch // kernels.CHUNK)
    return min(THREADS, parts)


def time_batches(rounds: int, lone: int) -> pd.DataFrame:
    rows = []
    for n in SEGMENTS:
        sim = Simulator(WormModel().with_(dynamics={"n_segments": n}))
        configs = configurations(n, 256, seed=n)
        for path in PATHS:  # compile or load every kernel variant before timing
            per_configuration(sim, configs[:1], 1, path)
        for r in range(rounds):
            share, share_cpu = per_configuration(sim, configs, 256, "auto")
            idle_share = share_cpu / width(256, "auto")
            rows.append(dict(n=n, batch=256, path="both", round=r, ms=1e3 * share, ratio=1.0, cpu_ratio=1.0))
            for path in PATHS:
                for batch in BATCHES[:-1]:
                    count = lone if batch == 1 else batch
                    t, cpu = per_configuration(sim, configs[:count], batch, path)
                    cpu_ratio = cpu / width(batch, path) / idle_share
                    rows.append(
                        dict(n=n, batch=batch, path=path, round=r, ms=1e3 * t, ratio=t / share, cpu_ratio=cpu_ratio)
                    )
            print(f"N={n} round {r + 1}/{rounds} done", flush=True)
    engine.SMALL_BATCH = PATHS["auto"]
    return pd.DataFrame(rows)


def time_search(rounds: int) -> pd.DataFrame:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(rounds):
            for path in PATHS:
                for method in ("anneal", "greedy"):
                    code = (
                        f"import sys; from wormopt.simulator import engine; engine.SMALL_BATCH = {PATHS[path]}; "
                        "from wormopt.cli.main import main; sys.argv[0] = 'wormopt'; main()"
                    )
                    run_dir = Path(tmp) / f"{path}-{method}-{r}"
                    argv = ["search", f"method={method}", *SEARCH, f"hydra.run.dir={run_dir}", f"runs_root={tmp}"]
                    start = time.perf_counter()
                    subprocess.run([sys.executable, "-c", code, *argv], check=True, capture_output=True)
                    rows.append(dict(method=method, path=path, round=r, s=time.perf_counter() - start))
            print(f"search round {r + 1}/{rounds} done", flush=True)
    return pd.DataFrame(rows)


COMPILE = """
import time, numpy as np, numba
from wormopt.model.params import WormModel
from wormopt.simulator import engine
from wormopt.simulator.engine import Simulator
numba.njit(lambda x: x + 1)(1)  # numba's own start-up out of the figures
sim = Simulator(WormModel().with_(dynamics={"n_segments": 5}, sim={"warmup_cycles": 1, "measure_cycles": 1}))
for small in (engine.SMALL_BATCH, 0):
    engine.SMALL_BATCH = small
    start = time.process_time()
    sim.steady_state(np.ones((1, 5), bool))
    print(time.process_time() - start)
"""


def time_compile() -> pd.DataFrame:
    """CPU seconds of the first steady_state call on each path in a fresh process: with an empty numba cache
    (compiling the energy variant of each kernel), then again with the cache that run wrote."""
    rows = []
    with tempfile.TemporaryDirectory() as cache:
        for state in ("cold", "cached"):
            got = subprocess.run(
                [sys.executable, "-c", COMPILE],
                check=True,
                capture_output=True,
                text=True,
                env={**os.environ, "NUMBA_CACHE_DIR": cache},
            ).stdout.split()
            rows += [dict(cache=state, kernel=k, s=float(t)) for k, t in zip(("body", "batched"), got)]
    return pd.DataFrame(rows)


def markdown(batches: pd.DataFrame, searches: pd.DataFrame | None, command: str) -> str:
    med = batches.groupby(["n", "batch", "path"])[["ms", "ratio", "cpu_ratio"]].median()
    lines = [
        "# A lone evaluation against its share of a batch",
        "",
        f"Measured by `{command}`: `Simulator.steady_state`, docs/model.md defaults (fixed 6 + 4 cycle window),",
        f"round(N / 3) active segments, {THREADS} threads, medians of {batches['round'].nunique()} rounds.",
        "`batched`: every batch through `kernels.advance_batch` (the path before the small-batch kernel);",
        f"`auto`: batches below `engine.SMALL_BATCH` = {PATHS['auto']} laid out along the body (`body_kernel`), split",
        "over the threads. Ratio: time per configuration over the same round's share of a batch of 256 (target: at",
        "most 2). The milliseconds are absolute wall times on a machine shared with other work (noisy); the ratios are",
        "taken side by side in each round.",
        "",
        "| N | share of 256 [ms] | batch 1, batched [ms] (ratio) | batch 1, auto [ms] (ratio) "
        "| batch 8, batched [ms] (ratio) | batch 8, auto [ms] (ratio) |",
        "|---|---|---|---|---|---|",
    ]
    for n in SEGMENTS:
        cells = [f"{med.loc[(n, 256, 'both'), 'ms']:.2f}"]
        for batch in BATCHES[:-1]:
            for path in PATHS:
                ms, ratio = med.loc[(n, batch, path), ["ms", "ratio"]]
                cells.append(f"{ms:.2f} ({ratio:.2f}x)")
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "The same ratios from CPU time, as an idle machine would give them: CPU seconds per configuration divided by",
        "the threads a batch keeps busy (1 for a lone configuration; 1 for the batched kernel's single chunk of a",
        "batch of 8, whose CPU time includes the idle thread's spinning; 2 otherwise), over the share of 256 computed",
        "the same way.",
        "",
        "| N | batch 1, batched | batch 1, auto | batch 8, batched | batch 8, auto |",
        "|---|---|---|---|---|",
    ]
    for n in SEGMENTS:
        cells = [f"{med.loc[(n, batch, path), 'cpu_ratio']:.2f}x" for batch in BATCHES[:-1] for path in PATHS]
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    if searches is not None:
        lines += [
            "",
            f"`wormopt search {' '.join(SEARCH)}`, a fresh process each (start-up included), medians of "
            f"{searches['round'].nunique()} rounds [s]:",
            "",
            "| method | batched | auto | auto / batched |",
            "|---|---|---|---|",
        ]
        s = searches.groupby(["method", "path"])["s"].median()
        for method in ("anneal", "greedy"):
            b, a = s.loc[(method, "batched")], s.loc[(method, "auto")]
            lines.append(f"| {method} | {b:.2f} | {a:.2f} | {a / b:.2f} |")
        an = searches[searches.method == "anneal"].set_index(["path", "round"])["s"]
        gr = searches[searches.method == "greedy"].set_index(["path", "round"])["s"]
        ratio = (an / gr).groupby("path").median()
        lines += ["", f"anneal / greedy, per round: batched {ratio['batched']:.2f}, auto {ratio['auto']:.2f}."]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--lone", type=int, default=8, help="lone calls timed per round (their mean)")
    parser.add_argument("--search", type=int, default=0, metavar="ROUNDS", help="also time wormopt search (rounds)")
    parser.add_argument("--compile", action="store_true", help="also time both kernels' first compile and load")
    parser.add_argument("--out", default="bench/batch", help="writes OUT.csv and OUT.md")
    args = parser.parse_args()
    command = "python bench/bench_batch.py " + " ".join(sys.argv[1:])
    batches = time_batches(args.rounds, args.lone)
    searches = time_search(args.search) if args.search else None
    table = batches.assign(kind="steady_state")
    if searches is not None:
        table = pd.concat([table, searches.assign(kind="search")], ignore_index=True)
    text = markdown(batches, searches, command.strip())
    if args.compile:
        compiled = time_compile()
        table = pd.concat([table, compiled.assign(kind="compile")], ignore_index=True)
        c = compiled.set_index(["cache", "kernel"])["s"]
        text += (
            "\nFirst `steady_state` call in a fresh process, CPU seconds (energy variant of each kernel): empty numba "
            f"cache: body kernel {c['cold', 'body']:.1f}, batched kernel {c['cold', 'batched']:.1f}; cached: "
            f"{c['cached', 'body']:.2f} and {c['cached', 'batched']:.2f}.\n"
        )
    table.to_csv(f"{args.out}.csv", index=False)
    Path(f"{args.out}.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
