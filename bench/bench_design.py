"""Benchmark (issue 16 §5): the pretrained policy against the classical searches on held-out design problems.

Problems: ``--problems`` (default 40, even) from the ``test`` family (conf/problems/test.yaml), drawn from the stream
``problem_family.sample_many(test, .., BENCH_SEED)``: each draw's (N, budget, mask) is posed twice, at one and at
two waves per body (the family's two gaits), and no problem may be one of the policy's pretraining pool (its family,
pool size and seed read from the policy's record, the pool re-sampled and compared by content; asserted).

Methods (:data:`METHODS`): the policy, block, greedy, anneal, ga, tpe, ea (standard, fast), nevergrad
(DiscreteOnePlusOne, NGOpt, PortfolioDiscreteOnePlusOne), poss, random; ``--seeds`` seeds each (block and greedy
are deterministic: seed 0 only); one cap of ``--cap`` evaluations for every method and problem.

Truth per problem: the oracle where the constraint allows at most ``--oracle-limit`` configurations (through the
oracle store the CLI uses, ``oracle.store`` or ``<runs_root>/oracle-store``, so a rerun reads it); else the best
configuration any run found, the runs of :data:`TRUTH_METHODS` at ``--truth-factor`` times the cap included; the
csv's ``truth`` rows and the md's problem table say which run found it.

Cost: one velocity cache per problem is shared by every method and seed (a configuration is simulated once per
problem; each run still counts its own distinct evaluations, SearchProblem does). The wall column is honest: seed
0 of every method runs on a fresh cache of its own (its wall time includes every simulation it asked for), and its
values then join the shared cache; ``fresh_cache`` says which rows those are.

Resumable: one row per (problem, role, method, seed, cap), appended to ``--out`` (bench/design.csv) as one write of
one line; a rerun skips the rows present (a torn last line is dropped). Then bench/design.md and bench/design.png.

Usage: python bench/bench_design.py [--problems 40] [--seeds 5] [--cap 1000] [--methods policy,block,...]
       [--policy ZIP] [--oracle-limit 5000] [--truth-factor 20] [--out bench/design.csv] [--label TEXT]
       [--shard I/N] [OVERRIDES...]
Two cores: the same command twice, with --shard 0/2 and --shard 1/2 (each runs every second problem).
Quick: python bench/bench_design.py --problems 6 --seeds 2 --cap 100 --out /tmp/design.csv
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import json
import math
import os
import platform
import re
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wormopt.atomic import atomic_path
from wormopt.config import enumeration, problem_family
from wormopt.config.compose import compose
from wormopt.config.method import from_cfg
from wormopt.config.resolve import Problem
from wormopt.model import configuration
from wormopt.model.constraint import Constraint
from wormopt.model.gap import reached
from wormopt.search.problem import SearchProblem
from wormopt.search.result import SearchResult, search

HERE = Path(__file__).resolve().parent
BENCH_SEED = 2026  # the benchmark's stream of the test family
MAX_PROBLEMS = 40  # the benchmark's set (--problems takes its first P); a validation stream shares none of it
WAVES = (1.0, 2.0)  # the test family's two gaits, both posed for every draw
MARKS = (1, 10, 32, 100, 1000)  # evaluations at which the fraction within 1 % is read
# the policy was pretrained with the steady-state detector (its record's command): the benchmark poses every
# problem in the same physics, which is also 2.5 times cheaper per configuration (docs/benchmarks.md)
PHYSICS = ("sim.steady=detect",)
D = "method.design."
ORDERED = (f"{D}swap_order=policy", f"{D}pattern=false")  # the preset's descent until 2026-12-25 08:52 UTC
# the preset's descent since: named in full by the labels that vary it, so that a later preset leaves them as run
ADJACENT, PATTERN = f"{D}swap_order=adjacent", f"{D}pattern=true"
POLICY_VARIANTS: dict[str, tuple[str, ...]] = {  # label -> overrides of method=policy
    "policy": (),  # the preset: a beam of 8, the descent (adjacent swaps first, pattern moves), samples, fine-tune
    "policy-no-swap": (f"{D}local_search=false",),
    "policy-no-finetune": (f"{D}finetune_after=-1", f"{D}local_search=false"),
    # tried on the validation sets (docs/design-benchmark.md): the descent of the preset until 2026-12-25 08:52 UTC
    # (every swap in the policy's order, no pattern move) and, on it, other beams, greedy's descent (every swap),
    # reheat and other batches; then the run's-end swaps first and the pattern move, each alone and together
    "policy-ordered": ORDERED,
    "policy-b4": (*ORDERED, f"{D}beam=4"),
    "policy-b16": (*ORDERED, f"{D}beam=16"),
    "policy-b32": (*ORDERED, f"{D}beam=32"),
    "policy-b8-all": (f"{D}swap_order=all",),
    "policy-b16-all": (f"{D}beam=16", f"{D}swap_order=all"),
    "policy-b32-all": (f"{D}beam=32", f"{D}swap_order=all"),  # the preset until 2026-12-25 01:42 UTC
    "policy-b32-no-swap": (f"{D}beam=32", f"{D}local_search=false"),  # the preset until 2026-12-18
    "policy-reheat2": (*ORDERED, f"{D}reheat=2"),  # samples that repeat raise the sampling temperature
    **{f"policy-sb{b}": (*ORDERED, f"{D}swap_batch={b}") for b in (1, 2, 4)},  # the descent's batch
    "policy-adjacent": (ADJACENT, f"{D}pattern=false"),
    "policy-adjacent-sb4": (ADJACENT, f"{D}pattern=false", f"{D}swap_batch=4"),
    "policy-pattern": (f"{D}swap_order=policy", PATTERN),
    "policy-adjacent-pattern-sb4": (ADJACENT, PATTERN, f"{D}swap_batch=4"),
    "policy-adjacent-pattern-b4": (ADJACENT, PATTERN, f"{D}beam=4"),
}
# policies kept beside the shipped one (bench/policies/NAME), so that their rows can be rerun: v1, shipped until
# 2026-12-25 01:42 UTC, each label with the settings its rows were run with; v2, shipped from then to 07:14 UTC, under
# every setting above (policy-v2-ordered, policy-v2-no-swap, ...); and policies pretrained on 2026-12-25 to compare
# with the shipped one, under the preset's descent of then (policy-NAME, with ORDERED) and the present preset
# (policy-NAME-adjacent-pattern; docs/design-benchmark.md): the regulariser ending at 0.01 instead of 0 (on v2's pool,
# and on the shipped one's pool of 1,024: p1024e001); the shipped one's command with convolutions 9 or 15 wide, 3 deep;
# and that command at seed 1 (p1024s1: what a seed alone moves); under the present preset only, that command paid v over
# the best velocity met so far in each problem instead of v_full (pretrain.reward=best), at seeds 0 and 1
COMPARED = ("ent001", "k9d3", "k15d3", "p1024e001", "p1024s1")
COMPARED_NOW = ("rbest0", "rbest1")
OTHER_POLICIES: dict[str, Path] = {
    name: HERE / "policies" / f"{name}.zip" for name in ("v1", "v2", *COMPARED, *COMPARED_NOW)
}
V1, V2 = (f"method.policy={OTHER_POLICIES[v]}" for v in ("v1", "v2"))
OTHER_VARIANTS: dict[str, tuple[str, ...]] = {  # label -> overrides of method=policy
    "policy-v1": (V1, *POLICY_VARIANTS["policy-b32-all"]),
    "policy-v1-no-swap": (V1, *POLICY_VARIANTS["policy-b32-no-swap"]),
    "policy-v1-no-finetune": (V1, f"{D}beam=32", f"{D}finetune_after=-1", f"{D}local_search=false"),
    **{f"policy-v1-b{b}": (V1, f"{D}beam={b}", f"{D}swap_order=all") for b in (4, 8, 16)},
    **{"policy-v2" + label.removeprefix("policy"): (V2, *more) for label, more in POLICY_VARIANTS.items()},
    **{f"policy-{name}": (f"method.policy={OTHER_POLICIES[name]}", *ORDERED) for name in COMPARED},
    **{
        f"policy-{name}-adjacent-pattern": (f"method.policy={OTHER_POLICIES[name]}", ADJACENT, PATTERN)
        for name in (*COMPARED, *COMPARED_NOW)
    },
}
METHODS: dict[str, tuple[str, ...]] = {  # label -> method overrides
    **{label: ("method=policy", *more) for label, more in {**POLICY_VARIANTS, **OTHER_VARIANTS}.items()},
    "block": ("method=block",),
    "greedy": ("method=greedy",),
    "anneal": ("method=anneal",),
    "ga": ("method=ga",),
    "tpe": ("method=tpe",),
    "ea": ("method=ea", "method.ea.variant=standard"),
    "ea-fast": ("method=ea", "method.ea.variant=fast"),
    "ng-DiscreteOnePlusOne": ("method=nevergrad", "method.nevergrad.optimizer=DiscreteOnePlusOne"),
    "ng-NGOpt": ("method=nevergrad", "method.nevergrad.optimizer=NGOpt"),
    "ng-Portfolio": ("method=nevergrad", "method.nevergrad.optimizer=PortfolioDiscreteOnePlusOne"),
    "poss": ("method=poss",),
    "random": ("method=random",),
}
DETERMINISTIC = ("block", "greedy")
BENCHMARKED = ("policy", "policy-no-swap", "policy-no-finetune")  # the preset, and without its later stages
VALIDATION_ONLY = tuple(v for v in POLICY_VARIANTS if v not in BENCHMARKED)  # settings tried on the validation set


def is_policy(label: str) -> bool:
    """Whether a METHODS label is a variant of method=policy (a pretrained policy, not a classical search)."""
    return METHODS.get(label, ("",))[0] == "method=policy"


def names_a_policy(label: str) -> bool:
    """Whether a METHODS label runs a policy of its own (an earlier one) rather than the shipped or --policy one."""
    return any(o.startswith("method.policy=") for o in METHODS[label])


DEFAULT_METHODS = tuple(m for m in METHODS if m not in VALIDATION_ONLY and not names_a_policy(m))


TRUTH_METHODS = ("anneal", "ea-fast")  # the strongest searches at large caps (bench/methods.md), seed 0
COLUMNS = [
    "problem", "label", "overrides", "role", "method", "seed", "cap", "evaluations",
    "wall_s", "fresh_cache", "stop", "best_config", "best_velocity_mps", "curve",
]  # fmt: skip
SHIPPED_RECORD = Path(problem_family.__file__).resolve().parents[1] / "design" / "policies" / "default.json"


# --- problems -------------------------------------------------------------------------------------------------


def content(p: problem_family.DesignProblem) -> tuple:
    """What poses the problem (its own seed= is not physics)."""
    return (p.n_segments, p.budget, p.masked, p.waves, p.f, p.a, p.mu, p.beta)


def test_problems(
    count: int, pretraining: Iterable[problem_family.DesignProblem], stream: int = BENCH_SEED
) -> list[problem_family.DesignProblem]:
    """The first ``count`` (even) problems of the benchmark's fixed set, none in ``pretraining`` (asserted); another
    ``stream``: a validation set of the same family for choosing settings, none of it in the benchmark's set of
    ``MAX_PROBLEMS`` either (asserted)."""
    test = problem_family.from_cfg(compose(["problems=test"]))
    draws = problem_family.sample_many(test, (count + 1) // 2, stream)
    problems = [dataclasses.replace(p, waves=w) for p in draws for w in WAVES][:count]
    met = {content(p) for p in pretraining}
    if stream != BENCH_SEED:
        met |= {content(p) for p in test_problems(MAX_PROBLEMS, pretraining)}
    overlap = [p.label for p in problems if content(p) in met]
    assert not overlap, f"problems met in pretraining or in the benchmark: {overlap}"
    return problems


def pretraining_record(policy: str | None) -> dict:
    """The policy's pretraining record: the shipped default.json, or a run's result.json beside its model.zip."""
    if policy is None:
        path = SHIPPED_RECORD
    else:
        path = Path(policy) / "result.json" if Path(policy).is_dir() else Path(policy).with_name("result.json")
    return json.loads(path.read_text())


def other_record(name: str) -> dict:
    """The pretraining record of a policy kept beside the shipped one (OTHER_POLICIES), beside its zip."""
    return json.loads(OTHER_POLICIES[name].with_suffix(".json").read_text())


def family_ranges(record: dict) -> dict:
    """The family's ranges as pretrained: a shipped record's ``problems``, else a run's ``setting``."""
    return record.get("problems") or {
        k.split(".", 1)[1]: v for k, v in record.get("setting", {}).items() if k.startswith("problems.")
    }


def pretraining_pool(record: dict) -> list[problem_family.DesignProblem]:
    """The pool the record's policy was pretrained on, from the family's ranges as recorded (the family's yaml
    may have changed since)."""
    conf = problem_family.from_cfg(problem_family.ProblemFamilyConf(**family_ranges(record)))
    return problem_family.sample_many(conf, int(record["pool"]), int(record["seed"]))


# --- the csv: resumable, one line per run ----------------------------------------------------------------------


def read_rows(path: Path) -> list[dict]:
    """The rows written so far; a torn last line (a kill mid-write) is dropped from the file."""
    if not path.is_file():
        return []
    text = path.read_text()
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
        with atomic_path(path) as tmp:
            tmp.write_text(text)
    return list(csv.DictReader(io.StringIO(text)))


def append_row(path: Path, row: dict) -> None:
    """One row, as one write of one whole line (a reader, or a resume, never sees half a row)."""
    if not path.is_file():
        with atomic_path(path) as tmp:
            tmp.write_text(",".join(COLUMNS) + "\n")
    out = io.StringIO()
    csv.DictWriter(out, COLUMNS, lineterminator="\n").writerow(row)
    fd = os.open(path, os.O_WRONLY | os.O_APPEND)
    try:
        os.write(fd, out.getvalue().encode())
        os.fsync(fd)
    finally:
        os.close(fd)


def key(row: dict) -> tuple:
    return (int(row["problem"]), row["role"], row["method"], int(row["seed"]), int(row["cap"]))


def curve_text(rows: Sequence) -> str:
    """The anytime curve where the best improved: ``evaluations:velocity`` joined by ``;``."""
    out, best = [], -math.inf
    for r in rows:
        if not math.isnan(r.best_velocity_mps) and r.best_velocity_mps > best:
            best = r.best_velocity_mps
            out.append(f"{r.evaluations}:{best:.9g}")
    return ";".join(out)


def parse_curve(text: str) -> list[tuple[int, float]]:
    return [(int(e), float(v)) for e, v in (p.split(":") for p in text.split(";") if p)]


# --- running --------------------------------------------------------------------------------------------------


def runner(label: str, cfg: Any) -> Callable[[Constraint, Any, int], SearchResult]:
    """``run(constraint, velocities, seed)`` of method ``label`` composed in ``cfg`` (the policy loaded once)."""
    conf = from_cfg(cfg)
    cycles = cfg.sim.warmup_cycles + cfg.sim.measure_cycles
    method: Any = search
    if is_policy(label):
        from wormopt.runs.parts import searcher

        method = searcher(cfg)

    def run(constraint: Constraint, velocities: Any, seed: int) -> SearchResult:
        return method(SearchProblem(constraint, velocities, conf.max_evaluations, cycles), conf, seed)

    return run


def warm_up() -> None:
    """Load numba's compiled kernels (both small-batch and batched paths) before the first timed run."""
    from wormopt.model.params import WormModel
    from wormopt.simulator.engine import Simulator

    model = WormModel().with_(sim={"warmup_cycles": 1, "measure_cycles": 1, "steady": "detect"})
    for rows in (1, 32):
        Simulator(model).steady_state(np.ones((rows, model.n), dtype=bool))


def run_problem(index: int, p: problem_family.DesignProblem, args: Any, done: set, out: Path) -> None:
    """Every missing row of problem ``index``: the oracle (or, without it, the truth runs) and every method's runs."""
    from wormopt.simulator.answer import answer_key
    from wormopt.simulator.cache import VelocityCache
    from wormopt.simulator.engine import Simulator
    from wormopt.simulator.store import OracleStore

    base = [*PHYSICS, *p.overrides(), *args.overrides]
    cfg0 = compose(base)
    posed = Problem.from_cfg(cfg0)
    model, constraint = posed.model, posed.constraint
    row0 = {"problem": index, "label": p.label, "overrides": " ".join(p.overrides()), "fresh_cache": 0, "curve": ""}

    def new_cache() -> VelocityCache:
        return VelocityCache(Simulator(model, constraint.mask_vector()))

    shared = new_cache()
    count = constraint.count
    if count <= args.oracle_limit:
        store = OracleStore(enumeration.store_root(cfg0))
        start = time.perf_counter()
        table = answer_key(model, constraint, store, args.oracle_limit)
        assert table is not None
        shared.values.update(table.velocities())
        config, v = table.optimum()
        row = {**row0, "role": "oracle", "method": "oracle", "seed": 0, "cap": count, "evaluations": count}
        row.update(wall_s=round(time.perf_counter() - start, 3), stop="complete", best_config=config)
        row.update(best_velocity_mps=f"{v:.9g}")
        if key(row) not in done:
            append_row(out, row)
    plan = [("run", m, s, args.cap) for m in args.methods for s in (range(1) if m in DETERMINISTIC else args.seeds)]
    if count > args.oracle_limit:
        plan += [("truth", m, 0, args.cap * args.truth_factor) for m in TRUTH_METHODS]
    composed: dict[tuple[str, int], Callable[[Constraint, Any, int], SearchResult]] = {}
    for role, label, seed, cap in plan:
        row = {**row0, "role": role, "method": label, "seed": seed, "cap": cap}
        if key(row) in done:
            continue
        if (label, cap) not in composed:
            given = is_policy(label) and args.policy and not names_a_policy(label)
            extra = [f"method.policy={args.policy}"] if given else []
            composed[label, cap] = runner(
                label, compose([*base, *METHODS[label], f"method.max_evaluations={cap}", *extra])
            )
        fresh = role == "run" and seed == 0
        cache = new_cache() if fresh else shared
        result = composed[label, cap](constraint, cache.velocities, seed)
        if fresh:
            shared.values.update(cache.values)
        row.update(evaluations=result.evaluations, wall_s=round(result.wall_s, 3), fresh_cache=int(fresh))
        row.update(stop=result.stop, best_config=result.best_config, curve=curve_text(result.rows))
        row.update(best_velocity_mps="" if math.isnan(result.best_velocity_mps) else f"{result.best_velocity_mps:.9g}")
        append_row(out, row)
        print(
            f"{p.label} {role} {label} seed {seed}: {result.evaluations} evaluations, {result.wall_s:.1f} s", flush=True
        )


# --- reading the rows -----------------------------------------------------------------------------------------


def truths(rows: list[dict]) -> dict[int, dict]:
    """Per problem: the truth's velocity and configuration, its source, and whether it is a contiguous block."""
    out: dict[int, dict] = {}
    for index in sorted({int(r["problem"]) for r in rows}):
        mine = [r for r in rows if int(r["problem"]) == index and r["best_velocity_mps"]]
        oracle = [r for r in mine if r["role"] == "oracle"]
        best = oracle[0] if oracle else max(mine, key=lambda r: float(r["best_velocity_mps"]))
        source = "oracle" if oracle else f"best found ({best['method']} seed {best['seed']}, cap {best['cap']})"
        active = configuration.parse(best["best_config"], len(best["best_config"]))
        out[index] = {
            "velocity": float(best["best_velocity_mps"]),
            "config": best["best_config"],
            "source": source,
            "block": configuration.pattern(active).clusters == 1,
            "label": best["label"],
        }
    return out


def to_within(curve: list[tuple[int, float]], truth: float) -> float:
    """Evaluations until the best so far was first within 1 % of ``truth`` (the project's rule); inf if never."""
    return next((float(e) for e, v in curve if reached(v, truth)), math.inf)


def nearest_rank(values: Sequence[float], q: float) -> float:
    """The smallest value with at least a fraction ``q`` of ``values`` at or below it (inf: not reached)."""
    ordered = sorted(values)
    return ordered[max(math.ceil(q * len(ordered)) - 1, 0)]


def method_runs(rows: list[dict], truth: dict[int, dict], cap: int, problems: set[int] | None = None) -> dict:
    """Per method label: evaluations to 1 % of every (problem, seed) run at ``cap`` (inf: not reached)."""
    out: dict[str, list[float]] = {}
    for r in rows:
        if r["role"] == "run" and int(r["cap"]) == cap and (problems is None or int(r["problem"]) in problems):
            t = truth[int(r["problem"])]["velocity"]
            out.setdefault(r["method"], []).append(to_within(parse_curve(r["curve"]), t))
    return out


def ecdf(needed: Sequence[float], marks: Iterable[int]) -> list[tuple[int, int, int]]:
    """(n, runs within 1 % after n evaluations, runs) per mark."""
    return [(n, sum(e <= n for e in needed), len(needed)) for n in marks]


def break_even(pretraining: float, policy: float, classical: float) -> int | None:
    """The smallest P with pretraining + P policy < P classical (per-problem evaluations); None: never."""
    if not policy < classical:
        return None
    if math.isinf(classical):
        return 1  # the classical method never gets there; the policy does on the median problem
    return math.floor(pretraining / (classical - policy)) + 1


# --- writing --------------------------------------------------------------------------------------------------


def fmt(x: float) -> str:
    return "not reached" if math.isinf(x) else f"{int(x):,}"


def method_table(runs: dict[str, list[float]], walls: dict[str, float], cap: int) -> list[str]:
    marks = [m for m in MARKS if m <= cap]
    head = ["method", "runs", "to 1 %, median", "to 1 %, 90th pct", *(f"within 1 % after {m}" for m in marks)]
    lines = ["| " + " | ".join([*head, "wall per problem, median (s)"]) + " |", "|" + "---|" * (len(head) + 1)]

    def rank(kv: tuple[str, list[float]]) -> tuple:  # by the median, then by the share within 1 % at the cap
        return (nearest_rank(kv[1], 0.5), -sum(e <= cap for e in kv[1]) / len(kv[1]), kv[0])

    for label, needed in sorted(runs.items(), key=rank):
        cells = [label, str(len(needed)), fmt(nearest_rank(needed, 0.5)), fmt(nearest_rank(needed, 0.9))]
        cells += [f"{k} of {n}" for _, k, n in ecdf(needed, marks)]
        wall = walls.get(label)
        lines.append("| " + " | ".join([*cells, "-" if wall is None else f"{wall:.2f}"]) + " |")
    return lines


def fresh_walls(rows: list[dict], cap: int, problems: set[int]) -> dict[str, float]:
    """Per method: the median over ``problems`` of seed 0's wall time on a fresh cache."""
    walls: dict[str, list[float]] = {}
    for r in rows:
        if r["role"] == "run" and int(r["cap"]) == cap and r["fresh_cache"] == "1" and int(r["problem"]) in problems:
            walls.setdefault(r["method"], []).append(float(r["wall_s"]))
    return {m: float(np.median(w)) for m, w in walls.items()}


def figure(runs_by_split: dict[str, dict[str, list[float]]], cap: int, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(runs_by_split), figsize=(5 * len(runs_by_split), 4.2), sharey=True)
    grid = np.unique(np.geomspace(1, cap, 200).astype(int))
    for ax, (title, runs) in zip(np.atleast_1d(axes), runs_by_split.items()):
        for label, needed in sorted(runs.items()):
            style = {"color": plt.get_cmap("tab20")(list(METHODS).index(label) % 20), "linewidth": 1.2}
            style.update({"color": "black", "linewidth": 2.5} if label == "policy" else {})
            style.update(
                {"color": "black", "linestyle": ":", "linewidth": 2.0} if label == "policy-no-finetune" else {}
            )
            style.update({"linestyle": "--", "linewidth": 2.0} if label == "block" else {})
            ax.step(grid, [k / n for _, k, n in ecdf(needed, grid)], where="post", label=label, **style)
        ax.set_xscale("log")
        ax.set_xlabel("evaluations (distinct configurations simulated)")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].set_ylabel("fraction of (problem, seed) runs within 1 % of the truth")
    if any(runs_by_split.values()):
        next(ax for ax, runs in zip(np.atleast_1d(axes), runs_by_split.values()) if runs).legend(fontsize=7)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120)
    plt.close(fig)


def report(rows: list[dict], record: dict, args: Any, command: str, started: str, load: str) -> str:
    cap = args.cap
    truth = truths(rows)
    block = {i for i, t in truth.items() if t["block"]}
    subsets = {
        f"all {len(truth)} problems": set(truth),
        f"optimum a contiguous block ({len(block)})": block,
        f"optimum not a block ({len(truth) - len(block)})": set(truth) - block,
    }
    split = {title: method_runs(rows, truth, cap, problems) for title, problems in subsets.items()}
    figure(split, cap, args.report.with_suffix(".png"))
    lines = [
        "# Design benchmark: the pretrained policy against the classical searches (issue 16 §5)",
        "",
        *([f"**{args.label}**", ""] if args.label else []),
        f"Command: `{command}`  ",
        f"Date: {started} UTC. Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores shared "
        f"with other work (load average {load}).",
        "",
        f"{len(truth)} problems of the `test` family (stream {args.stream}, each draw at 1 and 2 waves per body), "
        f"physics {' '.join(PHYSICS)}; cap {cap:,} evaluations per run; seeds {len(args.seeds)} "
        f"(block, greedy: 1). None of them is in the policy's pretraining pool (family `{record['family']}`, "
        f"pool {record['pool']}, seed {record['seed']}, re-sampled and compared by content: asserted).",
        "",
        "## Problems and their truth",
        "",
        "| # | problem | configurations | truth | velocity (m/s) | configuration | block |",
        "|---|---|---|---|---|---|---|",
    ]
    for i, t in truth.items():
        p = Problem.from_cfg(compose([*PHYSICS, *next(r for r in rows if int(r["problem"]) == i)["overrides"].split()]))
        n = p.constraint.count
        lines.append(
            f"| {i} | {t['label']} | {n:,} | {t['source']} | {t['velocity']:.4f} | `{t['config']}` | "
            f"{'yes' if t['block'] else 'no'} |"
        )
    for title, runs in split.items():
        lines += ["", f"## Per method: {title}", "", *method_table(runs, fresh_walls(rows, cap, subsets[title]), cap)]
    lines += [
        "",
        "To 1 %: evaluations until the run's best so far was first within 1 % of the truth (nearest-rank median "
        "and 90th percentile over (problem, seed) runs; a run that never got there counts as not reached). Wall: "
        "seed 0 of each method on a fresh velocity cache of its own (every simulation it asked for included), "
        "median over problems; the other seeds share the problem's cache.",
        "",
        f"![fraction of runs within 1 % against evaluations]({args.report.with_suffix('.png').name})",
        "",
        *full_cost(rows),
        *policy_section(split[f"all {len(truth)} problems"], record),
    ]
    return "\n".join(lines) + "\n"


def full_cost(
    rows: list[dict], problems: int = MAX_PROBLEMS, seeds: int = 5, cap: int = 1000, factor: int = 20
) -> list[str]:
    """The full benchmark's time, estimated as this run's measured rates x its size."""
    rate: dict[str, list[float]] = {}
    for r in rows:
        if r["role"] == "truth" or r["fresh_cache"] == "1":
            name = "truth runs" if r["role"] == "truth" else r["method"]
            rate.setdefault(name, [0.0, 0.0])
            rate[name][0] += float(r["wall_s"])
            rate[name][1] += int(r["evaluations"])
    per = {m: w / e for m, (w, e) in rate.items() if e}
    if not per:
        return []
    no_oracle = 1 - len({r["problem"] for r in rows if r["role"] == "oracle"}) / len({r["problem"] for r in rows})
    runs = sum((1 if m in DETERMINISTIC else seeds) * cap * s for m, s in per.items() if m != "truth runs")
    total = problems * (runs + no_oracle * len(TRUTH_METHODS) * factor * cap * per.get("truth runs", 0.0))
    rates = ", ".join(f"{m} {1000 * s:.1f}" for m, s in sorted(per.items(), key=lambda kv: kv[1]))
    return [
        "## The full benchmark's cost, estimated",
        "",
        f"Wall time per evaluation in this run (ms; seed 0's fresh-cache runs, and the truth runs): {rates}. Times "
        f"the full size ({problems} problems x (every method x {seeds} seeds, block and greedy 1) x {cap:,} "
        f"evaluations, and {len(TRUTH_METHODS)} x {factor * cap:,} for the {no_oracle:.0%} of problems here "
        f"without an oracle): about {total / 3600:.0f} hours on this machine (more where TPE's time per trial grows "
        "with its trials).",
        "",
    ]


def policy_section(runs: dict[str, list[float]], record: dict) -> list[str]:
    lines = [
        "## The policy's cost, and when it pays",
        "",
        f"Pretraining (its record): {record['evaluations']:,} evaluations over {record['pool']} problems, "
        f"{record['cycles']:,.0f} gait cycles, {record['wall_s']:,.0f} s.",
        "",
    ]
    if "policy" not in runs:
        return [*lines, "The policy was not run."]
    classical = {m: nearest_rank(v, 0.5) for m, v in runs.items() if not is_policy(m)}
    if not classical:  # a run of policy variants alone (a validation set)
        return [*lines, "No classical method was run: no break-even."]
    best = min(classical, key=lambda m: (classical[m], m))
    others = [(f"policy-{name}", other_record(name)) for name in OTHER_POLICIES]
    for label, pretrained in [("policy", record), *((m, r) for m, r in others if m in runs)]:
        mine = nearest_rank(runs[label], 0.5)
        p = break_even(float(pretrained["evaluations"]), mine, classical[best])
        lines += [
            f"Per problem (median evaluations to 1 %): {label} {fmt(mine)}"
            + ("" if label == "policy" else f" ({pretrained['evaluations']:,} evaluations of pretraining)")
            + f", the best classical method ({best}) {fmt(classical[best])}. "
            + (
                "It never breaks even: it does not get within 1 % more cheaply per problem."
                if p is None
                else f"Break-even after {p:,} problems: {pretrained['evaluations']:,} + P x {fmt(mine)} < P x "
                f"{fmt(classical[best])} from P = {p:,}."
            ),
            "",
        ]
    return lines[:-1]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", type=int, default=MAX_PROBLEMS)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--cap", type=int, default=1000)
    parser.add_argument("--methods", default=",".join(DEFAULT_METHODS), help="default: all but the beam sizes")
    parser.add_argument("--policy", default=None, help="a pretraining run dir or model.zip (default: the shipped one)")
    parser.add_argument("--oracle-limit", type=int, default=5000)
    parser.add_argument("--truth-factor", type=int, default=20)
    parser.add_argument("--out", type=Path, default=HERE / "design.csv")
    parser.add_argument("--label", default="", help="a line at the top of the md (e.g. a reduced run)")
    parser.add_argument("--report-only", action="store_true", help="write the md and png from the csv")
    parser.add_argument("--report", type=Path, default=None, help="the md (and its png beside it); default: --out's")
    parser.add_argument(
        "--stream", type=int, default=BENCH_SEED, help="another stream: a validation set (docs/design-benchmark.md)"
    )
    parser.add_argument("--shard", default="0/1", help="I/N: only the problems whose index is I mod N")
    parser.add_argument("overrides", nargs="*", default=[])
    args = parser.parse_args(argv)
    args.methods = args.methods.split(",")
    unknown = [m for m in args.methods if m not in METHODS]
    shard, shards = (int(x) for x in args.shard.split("/")) if re.fullmatch(r"\d+/\d+", args.shard) else (0, 0)
    if unknown or args.problems < 1 or args.cap < 1 or not 0 <= shard < shards:
        print(
            f"bench_design: bad --methods {unknown} (choose {', '.join(METHODS)}), --problems, --cap or --shard",
            file=sys.stderr,
        )
        return 2
    args.seeds = list(range(args.seeds))
    args.report = args.report or args.out.with_suffix(".md")
    started = time.strftime("%Y-%m-%d %H:%M", time.gmtime())
    load_before = os.getloadavg()[0]
    record = pretraining_record(args.policy)
    pools = [pretraining_pool(r) for r in (record, *map(other_record, OTHER_POLICIES))]
    problems = test_problems(args.problems, [p for pool in pools for p in pool], args.stream)
    if not args.report_only:
        import torch

        # the policy's convolutions are tiny (a few segments x 21 channels): on 2 loaded cores torch's second
        # thread made each forward pass 18 times slower (3.4 ms against 0.19 ms for one conv1d); the numbers are
        # the same on any number of threads (wormopt pins torch's kernels), so the policy's wall time is one thread's
        torch.set_num_threads(1)
        warm_up()
        for index, p in enumerate(problems):
            if index % shards == shard:  # shards append to one csv: each row is one write of one line
                run_problem(index, p, args, {key(r) for r in read_rows(args.out)}, args.out)
    rows = [  # the problems and seeds asked for (a larger earlier run's rows stay in the csv)
        r for r in read_rows(args.out) if int(r["problem"]) < len(problems) and int(r["seed"]) < len(args.seeds)
    ]
    load = f"{load_before:.1f} at the start, {os.getloadavg()[0]:.1f} at the end"
    command = "python bench/bench_design.py " + " ".join(sys.argv[1:] if argv is None else argv)
    text = report(rows, record, args, command, started, load)
    with atomic_path(args.report) as tmp:
        tmp.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
