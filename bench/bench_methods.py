"""Benchmark: PPO and the classical searches on the same problems, under the same cap of evaluations.

Runs the real commands: one ``wormopt sweep`` per problem (``hydra.sweep.dir=OUT/<problem>``, seeds 0..S-1,
every method of the problem), then ``wormopt report`` over the problem folders into ``OUT/report`` (its
``methods.{csv,md,png}``); copies those to ``bench/methods.{csv,md,png}`` (``--table-dir``) with the wall time
of every sweep and of the whole benchmark appended to ``methods.md``. ``runs_root=OUT``: the runs, their index
and the oracle store (``OUT/oracle-store``) stay together. Run it again with the same ``--out`` and every done
job is skipped: an interrupted benchmark goes on where it stopped; the report covers every problem folder
under ``--out``, and ``OUT/times.json`` keeps each problem's wall time across invocations.

One cap per problem (``method.max_evaluations``), charged equally to every method, PPO included
(wormopt/training/budget.py: distinct configurations simulated for rewards):

- N = 11, budgets 3, 5, 8: the constraint's count (165, 462, 165). The whole space is affordable, so the
  question is how soon a method gets there, not whether (random and exhaustive always do).
- N = 16, budget 5, two waves per body (``gait.dphi = 4 pi / 16``): 1000 of 4368 (23 %). Twelve local optima
  under swaps (bench/local_optima.py), the global one isolated (the second best is 61 % slower): a trap for
  swap moves; at this cap random search missed it in 4 of 5 seeds.
- N = 20, budgets 5 and 10: 2000 of 15,504 (13 %) and of 184,756 (1.1 %). The oracle is the truth, enumerated
  once into OUT's store by ``wormopt oracle`` before the sweep (every job then reads it).
- N = 30, budgets 10 and 15: 1000 of 30 and 155 million. No oracle: the truth is the best configuration any
  method found, and the table says so.

2000 rather than more at N = 20, 1000 at N = 30: Optuna's TPE spends a time per trial that grows with the trials
so far (a 2000-trial run at N = 20, budget 10 took 512 s against PPO's 125 s and greedy's 3 s; a 4000-trial run
at N = 30 had not finished after 4 minutes on a loaded machine), and the whole benchmark has to fit in about
an hour and a half on two shared cores.

PPO (``method=ppo``) uses the study's settings with ``ppo.total_timesteps`` per problem (:data:`PROBLEMS`),
bounded so that one run takes a few minutes at most. The cap was meant to end it, but PPO converges and stops
meeting new configurations first (N = 20, budget 5: about 1,650 of 2000 evaluations in 100,000 timesteps), so
its runs stop on their timesteps; the ``stops`` column says so. At N = 30 training has no answer key (over
``oracle.limit``): its watch simulates the policy's picks itself. Exhaustive runs where the cap covers the space.

Usage: python bench/bench_methods.py [--out bench-out] [--problems n11_b3,n20_b5] [--seeds 5] [--quick]
``--quick``: one tiny problem (N = 8, budget 3, short gait cycles, a few PPO updates), 2 seeds, every method, and
the report's tables without its figures: what the test runs, in well under a minute; it writes only into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SEARCHES = ("ga", "anneal", "greedy", "random", "tpe")
TIMES = "times.json"  # in --out: {problem: [wall time [s], exit code]}


@dataclass(frozen=True)
class BenchProblem:
    name: str
    overrides: tuple[str, ...]
    max_evaluations: int  # the cap every method is charged against
    ppo_timesteps: int | None  # None: PPO not run (its oracle answer key cannot be enumerated)
    exhaustive: bool  # the cap covers every configuration: the oracle as a method too
    answer_key: bool = False  # enumerate the oracle into the store first, so the jobs share one answer key

    def methods(self) -> list[str]:
        return [*(["ppo"] if self.ppo_timesteps else []), *SEARCHES, *(["exhaustive"] if self.exhaustive else [])]


def two_waves(n: int) -> str:
    return f"gait.dphi={4 * math.pi / n!r}"


PROBLEMS = [  # in the order they run: if time is short, the first ones are done
    BenchProblem("n11_b3", ("budget=3",), 165, 40_000, True),
    BenchProblem("n11_b5", ("budget=5",), 462, 40_000, True),
    BenchProblem("n11_b8", ("budget=8",), 165, 40_000, True),
    BenchProblem("n16_b5_two_waves", ("dynamics.n_segments=16", "budget=5", two_waves(16)), 1000, 60_000, False),
    BenchProblem("n20_b5", ("dynamics.n_segments=20", "budget=5"), 2000, 100_000, False, answer_key=True),
    BenchProblem("n20_b10", ("dynamics.n_segments=20", "budget=10"), 2000, 100_000, False, answer_key=True),
    BenchProblem("n30_b10", ("dynamics.n_segments=30", "budget=10"), 1000, 40_000, False),
    BenchProblem("n30_b15", ("dynamics.n_segments=30", "budget=15"), 1000, 40_000, False),
]
SHORT = ("sim.warmup_cycles=1", "sim.measure_cycles=1")
TINY_PPO = ("env.n_envs=4", "ppo.n_steps=8", "ppo.batch_size=16", "ppo.n_epochs=2")
# the jobs one after another in the sweep's own process: the test's, with no workers to start (the real runs: joblib)
QUICK = BenchProblem(
    "n8_b3", ("dynamics.n_segments=8", "budget=3", *SHORT, *TINY_PPO, "hydra/launcher=basic"), 56, 96, True
)


def wormopt(*args: str) -> int:
    """Run a wormopt command as its own process with this repository's package; returns the exit code."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]).rstrip(":")}
    code = "from wormopt.cli.main import main; main()"
    return subprocess.run([sys.executable, "-c", code, *args], env=env, check=False).returncode


def sweep(problem: BenchProblem, out: Path, seeds: int) -> tuple[float, int]:
    """One problem's sweep (every method, seeds 0..seeds-1), after its answer key where it has one to store;
    returns (wall time [s], exit code: the sweep's, or the oracle's if that failed)."""
    start = time.perf_counter()
    if problem.answer_key:  # one enumeration into OUT's store, not one per job (two at once at the start)
        code = wormopt(
            "oracle", *problem.overrides, f"hydra.run.dir={out / 'oracle' / problem.name}", f"runs_root={out}"
        )
        if code != 0:
            return time.perf_counter() - start, code
    args = [
        "sweep",
        f"method={','.join(problem.methods())}",
        f"seed=0..{seeds - 1}",
        f"method.max_evaluations={problem.max_evaluations}",
        *([f"ppo.total_timesteps={problem.ppo_timesteps}"] if problem.ppo_timesteps else []),
        *problem.overrides,
        f"hydra.sweep.dir={out / problem.name}",
        f"runs_root={out}",
    ]
    code = wormopt(*args)
    return time.perf_counter() - start, code


def timing_lines(times: dict[str, tuple[float, int]], report_s: float, seeds: int) -> list[str]:
    """The wall time of every problem (its answer key and sweep) and of the whole benchmark, as Markdown."""
    lines = ["", "## Benchmark wall time", "", "| problem | wall time [s] | exit code |", "|---|---|---|"]
    lines += [f"| {name} | {wall:.0f} | {code} |" for name, (wall, code) in times.items()]
    total = sum(wall for wall, _ in times.values()) + report_s
    lines += [
        "",
        f"Report {report_s:.0f} s. Whole benchmark {total:.0f} s ({total / 60:.1f} min) for {len(times)} "
        f"problems x {seeds} seeds, two sweep jobs at a time (one core each): "
        f"`python bench/bench_methods.py --problems {','.join(times)} --seeds {seeds}`.",
    ]
    return lines


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("bench-out"), help="runs root: sweeps, runs, report")
    parser.add_argument("--problems", default=None, help=f"subset of {','.join(p.name for p in PROBLEMS)}")
    parser.add_argument("--seeds", type=int, default=None, help="seeds 0..S-1 (default 5; --quick 2)")
    parser.add_argument("--quick", action="store_true", help="one tiny problem, 2 seeds (the test)")
    parser.add_argument("--report-only", action="store_true", help="no sweeps: the report of what --out holds")
    parser.add_argument("--table-dir", type=Path, default=None, help="where methods.* go (default bench/, not --quick)")
    args = parser.parse_args(argv)
    if args.quick:
        problems, seeds, table_dir = [QUICK], args.seeds or 2, args.table_dir
    else:
        known = {p.name: p for p in PROBLEMS}
        wanted = args.problems.split(",") if args.problems else list(known)
        unknown = [w for w in wanted if w not in known]
        if unknown:
            parser.error(f"--problems {','.join(unknown)}: unknown; choose from {','.join(known)}")
        problems, seeds, table_dir = [known[w] for w in wanted], args.seeds or 5, args.table_dir or REPO / "bench"
    out = args.out.absolute()
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    ledger = out / TIMES  # the sweeps' wall times, kept across invocations on one --out
    times = {k: tuple(v) for k, v in json.loads(ledger.read_text()).items()} if ledger.is_file() else {}
    for problem in [] if args.report_only else problems:
        times[problem.name] = sweep(problem, out, seeds)
        ledger.write_text(json.dumps(times, indent=1))
        print(f"{problem.name}: {times[problem.name][0]:.0f} s (exit {times[problem.name][1]})", flush=True)
    # the report over every problem folder under --out: those of earlier invocations too
    folders = [out / p.name for p in [QUICK, *PROBLEMS] if (out / p.name).is_dir()]
    t_report = time.perf_counter()
    # --quick: the tables alone (the test reads them; the report's figures have tests of their own)
    code = wormopt(
        "report", *map(str, folders), "--out", str(out / "report"), *(["--no-figures"] if args.quick else [])
    )
    report_s, total_s = time.perf_counter() - t_report, time.perf_counter() - start
    shown = {f.name: times[f.name] for f in folders if f.name in times}
    md = (out / "report" / "methods.md").read_text() + "\n".join(timing_lines(shown, report_s, seeds)) + "\n"
    (out / "report" / "methods.md").write_text(md)
    print(f"report exit {code}; this invocation {total_s:.0f} s", flush=True)
    if table_dir is not None:
        table_dir.mkdir(parents=True, exist_ok=True)
        for name in ("methods.csv", "methods.md", "methods.png"):
            shutil.copyfile(out / "report" / name, table_dir / name)
    return {"times": times, "report_code": code, "total_s": total_s, "report": out / "report"}


if __name__ == "__main__":
    main()
