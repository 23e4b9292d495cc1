"""Seeds aggregated per constraint, and Tables 3 (budgets) and 4 (masks) beside the study's numbers."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pandas as pd
from scipy import stats

from wormopt.model import configuration
from wormopt.report import study

COLUMNS = [
    "constraint",
    "n_seeds",
    "seeds_at_optimum",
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


def _mode(configs: list[str], velocities: list[float]) -> str:
    """Most frequent learned configuration; ties go to the faster one."""
    counts = Counter(configs)
    speed = dict(zip(configs, velocities))
    return max(counts, key=lambda c: (counts[c], speed[c]))


def _ci95(values: np.ndarray) -> float:
    """Half-width of the t-based 95 % interval of the mean (NaN for one seed)."""
    if len(values) < 2:
        return float("nan")
    return float(stats.t.ppf(0.975, len(values) - 1) * values.std(ddof=1) / np.sqrt(len(values)))


def per_constraint(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per (constraint, setting): seeds, modal configuration and its pattern, mean velocity
    with a 95 % interval, the oracle, and the gap of the mean."""
    rows = []
    for (label, _setting), group in runs.groupby(["constraint", "setting_key"], sort=False):
        learned = _mode(list(group["config"]), list(group["velocity_mps"]))
        words = configuration.pattern(configuration.parse(learned, len(learned)))
        v = group["velocity_mps"].to_numpy(float)
        oracle_v = float(group["oracle_velocity_mps"].iloc[0])
        first = group.iloc[0]
        rows.append(
            {
                "constraint": label,
                "budget": first["budget"],
                "masked": first["masked"],
                "n_seeds": len(group),
                "seeds_at_optimum": int(group["reached_optimum"].sum()),
                "learned_config": learned,
                "posterior_bias": words.posterior_bias,
                "clusters": words.clusters,
                "symmetry": words.symmetry,
                "pattern": words.words(),
                "rl_velocity_mps": float(v.mean()),
                "rl_velocity_ci95_mps": _ci95(v),
                "oracle_config": first["oracle_config"],
                "oracle_velocity_mps": oracle_v,
                "gap": 1 - v.mean() / oracle_v if oracle_v > 0 else float("nan"),
            }
        )
    return pd.DataFrame(rows)


def _with_study(rows: pd.DataFrame, pattern: list, velocity: list) -> pd.DataFrame:
    rows = rows.copy()
    rows["study_pattern"], rows["study_velocity_mps"] = pattern, velocity
    rows["rl_minus_study_mps"] = rows["rl_velocity_mps"] - rows["study_velocity_mps"]
    return rows


def table3(summary: pd.DataFrame, n_segments: int = 11) -> pd.DataFrame:
    """Budgets: every budget that was run, full actuation as N, and the study's rows even if not run."""
    unmasked = summary[summary["masked"].map(len) == 0]
    budgets = unmasked.assign(actuators=unmasked["budget"].fillna(n_segments).astype(int))
    rows = budgets.set_index("actuators")
    wanted = sorted(set(rows.index) | set(study.TABLE3))
    out = rows.reindex(wanted).reset_index().rename(columns={"index": "actuators"})
    out["constraint"] = [
        c if isinstance(c, str) else ("full" if k == n_segments else f"budget={k}")
        for c, k in zip(out["constraint"], out["actuators"])
    ]
    out = _with_study(
        out,
        [study.TABLE3.get(k, ("", np.nan))[0] for k in out["actuators"]],
        [study.TABLE3.get(k, ("", np.nan))[1] for k in out["actuators"]],
    )
    return out[["actuators", *COLUMNS]]


def table4(summary: pd.DataFrame) -> pd.DataFrame:
    """Masks: full actuation and every mask run without a budget, with the study's presets."""
    masks = summary[summary["budget"].isna()].copy()
    wanted = sorted(set(masks["masked"]) | set(study.TABLE4), key=lambda m: (len(m), m))
    rows = masks.set_index("masked").reindex(wanted).reset_index()
    rows["masked_segments"] = [", ".join(map(str, m)) or "none" for m in rows["masked"]]
    rows["preset"] = [study.TABLE4.get(m, ("custom",))[0] for m in rows["masked"]]
    rows["constraint"] = [
        c if isinstance(c, str) else ("full" if not m else "mask=" + ",".join(map(str, m)))
        for c, m in zip(rows["constraint"], rows["masked"])
    ]
    rows = _with_study(
        rows,
        [study.TABLE4.get(m, ("", "", np.nan))[1] for m in rows["masked"]],
        [study.TABLE4.get(m, ("", "", np.nan))[2] for m in rows["masked"]],
    )
    return rows[["masked_segments", "preset", *COLUMNS]]
