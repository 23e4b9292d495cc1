"""Runs aggregated per constraint and setting, and Tables 3 (budgets) and 4 (masks) beside the study.

A group is a constraint plus the values of the setting keys in which the collected runs differ
(:mod:`wormopt.report.grouping`); those keys are columns of both tables, sorted by name. Every run
counts: a seed run twice (a forced re-run) is two runs of one seed, so a row has ``n_runs`` and
``n_seeds``, and its mean velocity, 95 % interval, ``runs_at_optimum`` (the oracle's configuration) and
``runs_within_1pct`` (within 1 % of its velocity) are over runs.
"""

from __future__ import annotations

from collections import Counter
from typing import Sequence

import numpy as np
import pandas as pd
from scipy import stats

from wormopt.model import configuration
from wormopt.model.gap import relative_gap
from wormopt.report import grouping, study
from wormopt.report.grouping import differing_keys

COLUMNS = [
    "constraint",
    "n_runs",
    "n_seeds",
    "runs_at_optimum",
    "runs_within_1pct",
    "learned_config",
    "posterior_bias",
    "clusters",
    "symmetry",
    "rl_velocity_mps",
    "rl_velocity_ci95_mps",
    "oracle_config",
    "oracle_velocity_mps",
    "gap",
    "study_pattern",
    "study_velocity_mps",
    "rl_minus_study_mps",
]

EXTRA = ["budget", "masked", "setting_label", "order"]
COUNTS = ["n_runs", "n_seeds", "runs_at_optimum", "runs_within_1pct", "clusters"]


def columns(keys: Sequence[str]) -> list[str]:
    """The table columns after the first: the constraint, then the setting keys that differ."""
    return [COLUMNS[0], *keys, *COLUMNS[1:]]


def _mode(configs: list[str], velocities: list[float]) -> str:
    """Most frequent learned configuration; ties go to the faster one."""
    counts = Counter(configs)
    speed = dict(zip(configs, velocities))
    return max(counts, key=lambda c: (counts[c], speed[c]))


def _ci95(values: np.ndarray) -> float:
    """Half-width of the t-based 95 % interval of the mean (NaN for one run)."""
    if len(values) < 2:
        return float("nan")
    return float(stats.t.ppf(0.975, len(values) - 1) * values.std(ddof=1) / np.sqrt(len(values)))


def setting_keys(runs: pd.DataFrame) -> list[str]:
    """The setting keys in which the runs differ (sorted); none if they share one setting."""
    return differing_keys(runs["setting"]) if "setting" in runs else []


def _cell(value: object) -> object:
    """A setting value for a table cell: lists as written in an override, numbers as they are."""
    return grouping.text(value) if isinstance(value, tuple) else value


def per_constraint(runs: pd.DataFrame, keys: Sequence[str] | None = None) -> pd.DataFrame:
    """One row per (constraint, setting over ``keys``, default :func:`setting_keys`): runs and
    distinct seeds, the modal configuration and its pattern, the mean velocity over runs with a 95 %
    interval, the oracle, and the gap of the mean. A seed run twice counts twice (``n_runs``) and
    once in ``n_seeds``. Rows go budgets first, then masks, then by setting."""
    keys = setting_keys(runs) if keys is None else list(keys)
    if "setting" not in runs:
        runs = runs.assign(setting=[{}] * len(runs))
    runs = runs.assign(setting_label=[grouping.label(s, keys) for s in runs["setting"]])
    rows = []
    for (label, _), group in runs.groupby(["constraint", "setting_label"], sort=False):
        group = group.sort_values(["seed", *(["run_dir"] if "run_dir" in group else [])], kind="stable")
        learned = _mode(list(group["config"]), list(group["velocity_mps"]))
        words = configuration.pattern(configuration.parse(learned, len(learned)))
        v = group["velocity_mps"].to_numpy(float)
        oracle_v = float(group["oracle_velocity_mps"].iloc[0])
        gap = relative_gap(v.mean(), oracle_v)
        first = group.iloc[0]
        rows.append(
            {
                "constraint": label,
                **{k: _cell(first["setting"].get(k, grouping.MISSING)) for k in keys},
                "budget": first["budget"],
                "masked": tuple(first["masked"]),
                "setting_label": first["setting_label"],
                "order": grouping.sort_key(first["setting"], keys),
                "n_runs": len(group),
                "n_seeds": group["seed"].nunique(),
                # two rules, both shown: the oracle's very configuration, and within 1 % of its velocity
                # (0.0005 m/s where the optimum is near zero or negative; wormopt.model.gap.reached)
                "runs_at_optimum": int((group["config"] == group["oracle_config"]).sum()),
                "runs_within_1pct": int(group["reached_optimum"].fillna(False).astype(bool).sum()),
                "learned_config": learned,
                "posterior_bias": words.posterior_bias,
                "clusters": words.clusters,
                "symmetry": words.symmetry,
                "pattern": words.words(),
                "rl_velocity_mps": float(v.mean()),
                "rl_velocity_ci95_mps": _ci95(v),
                "oracle_config": first["oracle_config"],
                "oracle_velocity_mps": oracle_v,
                "gap": float("nan") if gap is None else gap,
            }
        )
    summary = pd.DataFrame(rows)
    if summary.empty:
        return summary
    for key in keys:  # object: 30000 stays 30000 beside the NaN of rows not run
        summary[key] = summary[key].astype(object)
    rank = [
        (pd.isna(b), 0 if pd.isna(b) else int(b), len(m), m, o)
        for b, m, o in zip(summary["budget"], summary["masked"], summary["order"])
    ]
    return summary.iloc[sorted(range(len(rank)), key=rank.__getitem__)].reset_index(drop=True)


def _with_study(rows: pd.DataFrame, pattern: list, velocity: list) -> pd.DataFrame:
    rows = rows.copy()
    rows["study_pattern"], rows["study_velocity_mps"] = pattern, velocity
    rows["rl_minus_study_mps"] = rows["rl_velocity_mps"] - rows["study_velocity_mps"]
    return rows


def _not_run(constraint: str, budget: int | None, masked: tuple) -> dict:
    """A study row no run covered: the constraint only (the oracle is filled in later)."""
    return {"constraint": constraint, "budget": budget, "masked": masked, "order": None, "setting_label": ""}


def table3(summary: pd.DataFrame, n_segments: int = 11, keys: Sequence[str] = ()) -> pd.DataFrame:
    """Budgets: a row per (actuators, constraint, setting) run -- a budget-11 run and full actuation
    are two rows of 11 actuators --, and the study's rows not run, once each."""
    unmasked = summary[summary["masked"].map(len) == 0]
    rows = unmasked.assign(actuators=unmasked["budget"].fillna(n_segments).astype(int))
    missing = sorted(set(study.TABLE3) - set(rows["actuators"]))
    extra = [
        {**_not_run("full" if k == n_segments else f"budget={k}", None if k == n_segments else k, ()), "actuators": k}
        for k in missing
    ]
    out = pd.concat([rows, pd.DataFrame(extra)], ignore_index=True) if extra else rows.copy()
    # within an actuator count: budget-k before full, then settings in their order, not run last
    order = sorted(
        range(len(out)),
        key=lambda i: (int(out["actuators"].iloc[i]), pd.isna(out["budget"].iloc[i]), _rank(out["order"].iloc[i])),
    )
    out = out.iloc[order].reset_index(drop=True)
    out = _with_study(
        out,
        [study.TABLE3.get(k, ("", np.nan))[0] for k in out["actuators"]],
        [study.TABLE3.get(k, ("", np.nan))[1] for k in out["actuators"]],
    )
    return _columns(out, "actuators", keys)


def table4(summary: pd.DataFrame, keys: Sequence[str] = ()) -> pd.DataFrame:
    """Masks: a row per (mask, setting) run without a budget -- full actuation is no mask --, and the
    study's presets not run, once each."""
    masks = summary[summary["budget"].isna()]
    missing = sorted(set(study.TABLE4) - set(masks["masked"]), key=lambda m: (len(m), m))
    extra = [_not_run("full" if not m else "mask=" + ",".join(map(str, m)), None, m) for m in missing]
    rows = pd.concat([masks, pd.DataFrame(extra)], ignore_index=True) if extra else masks.copy()
    order = sorted(
        range(len(rows)),
        key=lambda i: (len(rows["masked"].iloc[i]), rows["masked"].iloc[i], _rank(rows["order"].iloc[i])),
    )
    rows = rows.iloc[order].reset_index(drop=True)
    rows["masked_segments"] = [", ".join(map(str, m)) or "none" for m in rows["masked"]]
    rows["preset"] = [study.TABLE4.get(m, ("custom",))[0] for m in rows["masked"]]
    rows = _with_study(
        rows,
        [study.TABLE4.get(m, ("", "", np.nan))[1] for m in rows["masked"]],
        [study.TABLE4.get(m, ("", "", np.nan))[2] for m in rows["masked"]],
    )
    return _columns(rows, "masked_segments", keys, ["preset"])


def _rank(order: tuple | None) -> tuple:
    """Rows not run (no order) after every setting."""
    return (1, ()) if order is None else (0, order)


def _columns(table: pd.DataFrame, first: str, keys: Sequence[str], after: Sequence[str] = ()) -> pd.DataFrame:
    for column in (*keys, *COLUMNS):
        if column not in table:
            table[column] = np.nan
    for column in COUNTS:  # 2, not 2.0, beside the empty cells of rows not run
        table[column] = table[column].astype("Int64")
    # the figures also need EXTRA; the CSV leaves it out
    return table[[first, *after, *columns(keys), *EXTRA]]
