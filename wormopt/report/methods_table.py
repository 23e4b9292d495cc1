"""The methods comparison: every finished run with a ``method`` (searches, and PPO training) per problem.

A *problem* is what decides the velocity of every configuration: the number of segments, the constraint and
every setting key in which the runs differ outside the methods' own sections (:data:`METHOD_SECTIONS`: how a
method searches, not what a configuration's velocity is) and the seed. Its *truth* is the oracle's optimum
where any run's record has it (``truth = oracle``), otherwise the fastest configuration any run of the problem
found (``truth = best_found``: a lower bound of the optimum, so gaps are at least as small as the true ones).

Per (problem, method), over runs (seeds): the median final gap ``1 - v / v_truth``, the fraction within 1 %
(the rule of :func:`wormopt.model.gap.reached`: 0.0005 m/s where the truth is near zero) and on the
truth's very configuration, and from each run's anytime curve (``anytime.csv``) the evaluations and wall time
until its best first came within 1 %: median and max when every seed got there, otherwise ``n/a (r/n reached)``.

PPO answers with its deterministic policy's choice (``anytime.csv``: the best it chose at its per-update checks).
Read as a search is read, it has also *found* every configuration it simulated for a reward: a PPO run with
``anytime_simulated.csv`` appears a second time as ``ppo (best simulated)``, its answer the best configuration it
simulated and its curve that one's, so PPO is compared on both readings, the second the more generous.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np
import pandas as pd

from wormopt.model.gap import reached, relative_gap, velocity_gap
from wormopt.record.curves import ANYTIME_COLUMNS, ANYTIME_FILE, SIMULATED_FILE
from wormopt.record.files import write_atomic
from wormopt.report.grouping import differing_keys, label
from wormopt.simulator.store import OracleStore

METHOD_SECTIONS = ("method", "ppo", "env", "reward")  # a method's own settings: no velocity depends on them
OBJECTIVE_KEYS = ("reward.objective", "reward.weight")  # but what every method maximises is the problem's
TRAINING_SECTIONS = ("ppo", "env", "reward")  # what else a training method's result depends on
SIMULATED_LABEL = " (best simulated)"
COLUMNS = [
    "problem",
    "n_segments",
    "constraint",
    "truth",
    "truth_config",
    "truth_velocity_mps",
    "local_optima",
    "method",
    "n_runs",
    "n_seeds",
    "median_gap",
    "frac_within_1pct",
    "frac_at_truth_config",
    "reached_1pct",
    "evaluations_to_1pct_median",
    "evaluations_to_1pct_max",
    "wall_to_1pct_median_s",
    "wall_to_1pct_max_s",
    "median_evaluations",
    "median_cycles",
    "median_wall_s",
    "max_evaluations",
    "stops",
]
Tables = Callable[[pd.DataFrame], Optional[int]]  # the runs of one problem -> its local optima count, or None


def _own(key: str, sections: tuple[str, ...]) -> bool:
    return any(key == s or key.startswith(s + ".") for s in sections)


def method_runs(everything: pd.DataFrame) -> pd.DataFrame:
    """The finished runs with a ``method`` and one answer (a multi-budget training run has none), with
    ``n_segments`` filled from the configuration where the record lacks it."""
    if "method" not in everything or "config" not in everything:
        return everything.iloc[0:0]
    done = everything["status"].eq("done") & everything["method"].notna() & everything["config"].notna()
    runs = everything[done & everything["command"].isin(["search", "train"])].copy()
    if "n_segments" not in runs:
        runs["n_segments"] = None
    runs["n_segments"] = [
        int(n) if n is not None and not pd.isna(n) else int((o or {}).get("dynamics.n_segments", 11))
        for n, o in zip(runs["n_segments"], runs["options"])
    ]
    return runs.reset_index(drop=True)


def problem_keys(runs: pd.DataFrame) -> list[str]:
    """Setting keys in which the runs differ, outside the methods' sections (except the objective, which decides
    the best configuration) and the segment count."""
    keys = differing_keys(runs["setting"])
    return [k for k in keys if (_own(k, OBJECTIVE_KEYS) or not _own(k, METHOD_SECTIONS)) and k != "dynamics.n_segments"]


def _method_label(name: str, setting: dict[str, Any], keys: list[str]) -> str:
    return name if not keys else f"{name} {label(setting, keys)}"


def _problem_label(n_segments: int, constraint: str, setting: dict[str, Any], keys: list[str]) -> str:
    """``N=16 budget=5 gait.dphi=0.785...``: the keys set away from their default (null says nothing)."""
    mine = [k for k in keys if setting.get(k) is not None]
    return " ".join([f"N={n_segments}", str(constraint), *([label(setting, mine)] if mine else [])])


def label_runs(runs: pd.DataFrame) -> pd.DataFrame:
    """``problem`` (``N=11 budget=5`` and the differing problem keys) and ``method_label`` (the method name and
    the keys of its own settings in which its runs of the problem differ) for every run."""
    keys = problem_keys(runs)
    runs = runs.copy()
    runs["problem"] = [
        _problem_label(n, c, s, keys) for n, c, s in zip(runs["n_segments"], runs["constraint"], runs["setting"])
    ]
    labels = []
    for _, run in runs.iterrows():
        same = runs[(runs["problem"] == run["problem"]) & (runs["method"] == run["method"])]
        # the keys that can tell two variants of this method apart: its cap and its own section
        own = (
            "method.max_evaluations",
            *(TRAINING_SECTIONS if run["method"] == "ppo" else (f"method.{run['method']}",)),
        )
        variant = [k for k in differing_keys(same["setting"]) if _own(k, own)]
        labels.append(_method_label(str(run["method"]), run["setting"], variant))
    runs["method_label"] = labels
    return runs


def truth(runs: pd.DataFrame, curves: dict[str, pd.DataFrame]) -> tuple[str, str | None, float]:
    """(``oracle`` or ``best_found``, configuration, velocity [m/s]) of one problem's runs."""
    oracle = runs[runs["oracle_velocity_mps"].notna()] if "oracle_velocity_mps" in runs else runs.iloc[0:0]
    if len(oracle):
        best = oracle.loc[oracle["oracle_velocity_mps"].astype(float).idxmax()]
        return "oracle", best["oracle_config"], float(best["oracle_velocity_mps"])
    found = [(float(v), c) for v, c in zip(runs["velocity_mps"], runs["config"]) if v is not None]
    for curve in curves.values():
        if len(curve):
            last = curve.iloc[int(curve["best_velocity_mps"].astype(float).fillna(-np.inf).argmax())]
            found.append((float(last["best_velocity_mps"]), str(last["best_config"])))
    if not found:
        return "best_found", None, math.nan
    v, c = max(found, key=lambda p: p[0])
    return "best_found", c, v


def with_simulated(runs: pd.DataFrame) -> pd.DataFrame:
    """Labelled runs, each with the path of its curve (``curve``), then every PPO run with a simulated curve once
    more as ``<label> (best simulated)``: its answer (``config``, ``velocity_mps``) the curve's last row."""
    runs = runs.assign(curve=[str(Path(d) / ANYTIME_FILE) for d in runs["run_dir"]])
    found = []
    for _, run in runs[runs["method"] == "ppo"].iterrows():
        path = Path(run["run_dir"]) / SIMULATED_FILE
        curve = read_curve(str(path))
        if len(curve):
            last = curve.iloc[-1]
            answer = {"config": str(last["best_config"]), "velocity_mps": float(last["best_velocity_mps"])}
            found.append(
                {**run.to_dict(), **answer, "curve": str(path), "method_label": run["method_label"] + SIMULATED_LABEL}
            )
    return pd.concat([runs, pd.DataFrame(found)], ignore_index=True) if found else runs


def read_curve(path: str) -> pd.DataFrame:
    """An anytime curve file (columns ANYTIME_COLUMNS, a search's best_score after them); empty if there is
    none."""
    if not Path(path).is_file():
        return pd.DataFrame(columns=ANYTIME_COLUMNS)
    return pd.read_csv(path, dtype={"best_config": str})


def first_within(curve: pd.DataFrame, v_truth: float) -> tuple[float, float] | None:
    """(evaluations, wall time [s]) of the first anytime row within 1 % of ``v_truth``, or None."""
    for e, w, v in zip(curve["evaluations"], curve["wall_s"], curve["best_velocity_mps"]):
        if not pd.isna(v) and reached(float(v), v_truth):
            return float(e), float(w)
    return None


CURVE_DIGITS = 5e-9  # anytime curves keep 9 significant digits: a gap this small is the truth, rounded


def _gap(v: Any, v_truth: float) -> float:
    gap = None if v is None or pd.isna(v) else relative_gap(float(v), v_truth)
    if gap is None:
        return math.nan
    return 0.0 if abs(gap) < CURVE_DIGITS else gap


def _median(values: list[float]) -> float:
    """Median of the finite values; NaN when there are none (no relative gap where the truth is <= 0)."""
    finite = [v for v in values if not math.isnan(v)]
    return float(np.median(finite)) if finite else math.nan


def _spread(values: list[float], n: int) -> tuple[Any, Any]:
    """Median and max when every run got there, else the same text twice: ``n/a (3/5 reached)``."""
    if len(values) < n:
        plain = f"n/a ({len(values)}/{n} reached)"
        return plain, plain
    return float(np.median(values)), float(np.max(values))


def summarize(runs: pd.DataFrame, local_optima: Tables | None = None) -> tuple[pd.DataFrame, dict]:
    """The methods table (:data:`COLUMNS`, one row per problem and method, problems by N and constraint) and the
    curves for the figure: ``{problem: {method: [(evaluations (R,), gap (R,)) per run]}}``."""
    runs = with_simulated(label_runs(runs))
    rows: list[dict[str, Any]] = []
    figure: dict[str, dict[str, list[tuple[np.ndarray, np.ndarray]]]] = {}
    for problem, group in runs.groupby("problem", sort=False):
        curves = {c: read_curve(c) for c in group["curve"]}
        kind, t_config, t_v = truth(group, curves)
        optima = local_optima(group) if local_optima is not None else None
        figure[problem] = {}
        for method, mine in group.groupby("method_label", sort=True):
            n = len(mine)
            verdicts = [velocity_gap(math.nan if v is None else float(v), t_v) for v in mine["velocity_mps"]]
            reached = [first_within(curves[c], t_v) for c in mine["curve"]]
            got = [r for r in reached if r is not None]
            e_med, e_max = _spread([r[0] for r in got], n)
            w_med, w_max = _spread([r[1] for r in got], n)
            stops = pd.Series([str(s) for s in mine.get("stop", pd.Series([None] * n))]).value_counts()
            rows.append(
                {
                    "problem": problem,
                    "n_segments": int(mine["n_segments"].iloc[0]),
                    "constraint": mine["constraint"].iloc[0],
                    "truth": kind,
                    "truth_config": t_config,
                    "truth_velocity_mps": t_v,
                    "local_optima": optima,
                    "method": method,
                    "n_runs": n,
                    "n_seeds": int(mine["seed"].nunique()),
                    "median_gap": _median([_gap(v, t_v) for v in mine["velocity_mps"]]),
                    "frac_within_1pct": sum(v["reached_optimum"] for v in verdicts) / n,
                    "frac_at_truth_config": float(np.mean([c == t_config for c in mine["config"]])),
                    "reached_1pct": f"{len(got)}/{n}",
                    "evaluations_to_1pct_median": e_med,
                    "evaluations_to_1pct_max": e_max,
                    "wall_to_1pct_median_s": w_med,
                    "wall_to_1pct_max_s": w_max,
                    "median_evaluations": float(np.median(mine["evaluations"].astype(float))),
                    "median_cycles": float(np.median(mine["cycles"].astype(float))),
                    "median_wall_s": float(np.median(mine["wall_s"].astype(float))),
                    "max_evaluations": int(mine["max_evaluations"].iloc[0]),
                    "stops": " ".join(f"{s}:{c}" for s, c in sorted(stops.items())),
                }
            )
            figure[problem][method] = [
                (
                    curves[c]["evaluations"].to_numpy(float),
                    np.array([_gap(v, t_v) for v in curves[c]["best_velocity_mps"]], dtype=float),
                )
                for c in mine["curve"]
            ]
    table = pd.DataFrame(rows, columns=COLUMNS)
    order = table[["n_segments", "constraint", "problem"]].astype(str).apply(tuple, axis=1)
    keys = sorted(set(order), key=lambda p: (int(p[0]), p[1], p[2]))
    table["order"] = [keys.index(p) for p in order]
    table = table.sort_values(["order", "method"], kind="stable").drop(columns="order").reset_index(drop=True)
    return table, {p: figure[p] for p in dict.fromkeys(table["problem"])}


def _cell(value: Any, digits: int = 0) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, str):
        return value
    return f"{value:.{digits}f}"


def markdown(table: pd.DataFrame) -> str:
    """One Markdown table per problem, a row per method; a line above each names the truth."""
    out = ["# Methods: the same problems, the same cap of evaluations", ""]
    out.append(
        "Gap: `1 - v / v_truth` of the run's final answer. Within 1 %: final answer within 1 % of the truth. "
        "Evaluations and wall time to 1 %: until the run's best so far (anytime.csv) was first within 1 %; "
        "median / max over seeds when every seed got there. PPO's answer is its policy's choice; "
        "`ppo (best simulated)` reads the same runs as a search is read: the best configuration they simulated "
        "for a reward (anytime_simulated.csv), counted at the end of each step's batch."
    )
    for problem, rows in table.groupby("problem", sort=False):
        first = rows.iloc[0]
        optima = first["local_optima"]
        known = "" if optima is None or pd.isna(optima) else f"; {int(optima)} local optima under swaps"
        what = "oracle optimum" if first["truth"] == "oracle" else "best configuration any method found (no oracle)"
        v = _cell(first["truth_velocity_mps"], 5)
        out += ["", f"## {problem}", "", f"Truth: {what}, `{first['truth_config']}` {v} m/s{known}.", ""]
        out.append(
            "| method | runs | median gap | within 1 % | at truth config | evaluations to 1 % (median / max) "
            "| wall to 1 % [s] (median / max) | final evaluations (median) | final cycles (median) "
            "| cap | stops |"
        )
        out.append("|---|---|---|---|---|---|---|---|---|---|---|")
        for _, r in rows.iterrows():
            e, w = r["evaluations_to_1pct_median"], r["wall_to_1pct_median_s"]
            evals = e if isinstance(e, str) else f"{_cell(e)} / {_cell(r['evaluations_to_1pct_max'])}"
            wall = w if isinstance(w, str) else f"{_cell(w, 2)} / {_cell(r['wall_to_1pct_max_s'], 2)}"
            runs = f"{r['n_runs']}" + ("" if r["n_runs"] == r["n_seeds"] else f" ({r['n_seeds']} seeds)")
            gap = "" if pd.isna(r["median_gap"]) else f"{r['median_gap']:.2%}"
            out.append(
                f"| {r['method']} | {runs} | {gap} | {r['frac_within_1pct']:.0%} | {r['frac_at_truth_config']:.0%} "
                f"| {evals} | {wall} | {_cell(r['median_evaluations'])} | {_cell(r['median_cycles'])} "
                f"| {r['max_evaluations']} | {r['stops']} |"
            )
    return "\n".join(out) + "\n"


def csv(table: pd.DataFrame) -> str:
    """The table as CSV: numbers unrounded, ``n/a (r/n reached)`` as text, an unknown count empty."""
    return table.assign(local_optima=table["local_optima"].astype("Int64")).to_csv(index=False)


def build(everything: pd.DataFrame, out: Path, local_optima: Tables | None = None, draw: bool = True) -> list[Path]:
    """Write ``methods.csv``, ``methods.md`` and (with ``draw``) ``methods.png`` into ``out`` from
    :func:`method_runs` of ``everything`` (every run the report read); nothing (an empty list) when no run has a
    method."""
    runs = method_runs(everything)
    if runs.empty:
        return []
    table, curves = summarize(runs, local_optima)
    written = [
        write_atomic(Path(out) / "methods.csv", csv(table)),
        write_atomic(Path(out) / "methods.md", markdown(table)),
    ]
    if draw:
        from wormopt.report.methods_figure import gap_curves

        written.append(gap_curves(curves, Path(out) / "methods.png"))
    return written


ORACLE_LIMIT = 20_000  # configurations the report enumerates itself to count local optima (N = 20, budget 5: 15,504)


def oracle_local_optima(runs: pd.DataFrame, store: OracleStore | None = None, limit: int = ORACLE_LIMIT) -> int | None:
    """The local optima under swaps of one problem's constraint, from its answer key with the runs' physics:
    ``store``'s table if it has one (any size), else enumerated (and stored) within ``min(limit,``
    :data:`ORACLE_LIMIT` ``)`` configurations; None where the runs' physics differ or are unknown, or the
    constraint is larger with nothing stored."""
    from omegaconf import OmegaConf

    from wormopt.errors import WormoptError
    from wormopt.model.constraint import Constraint
    from wormopt.model.params import WormModel
    from wormopt.report.local_optima import count_local_optima
    from wormopt.simulator.answer import answer_key

    try:
        models = [WormModel.from_cfg(OmegaConf.create(p)).with_(sim={"threads": None}) for p in runs["physics"]]
        first = runs.iloc[0]
        budget = None if first["budget"] is None or pd.isna(first["budget"]) else int(first["budget"])
        constraint = Constraint(int(first["n_segments"]), budget, frozenset(first["masked"] or ()))
    except (KeyError, TypeError, ValueError, WormoptError):
        return None
    if any(m != models[0] for m in models):
        return None
    table = answer_key(models[0], constraint, store, min(limit, ORACLE_LIMIT))
    return None if table is None else count_local_optima(table.config, table.velocity_mps)
