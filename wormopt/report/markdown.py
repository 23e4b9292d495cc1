"""Tables 3 and 4 as Markdown, for people; the CSV files keep every number unrounded."""

from __future__ import annotations

import math
from typing import Sequence

import pandas as pd


def _num(value: float, digits: int = 4) -> str:
    return "" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}f}"


def percent(fraction: float) -> str:
    """One decimal; a mean a rounding error above the optimum (gap -1e-16) shows as 0.0%, not -0.0%."""
    return "" if math.isnan(fraction) else f"{round(fraction * 100, 1) + 0.0:.1f}%"


def _rl(row: pd.Series) -> tuple[str, str, str, str, str]:
    if not isinstance(row["learned_config"], str):
        return "not run", "", "", "", ""
    ci = row["rl_velocity_ci95_mps"]
    v = _num(row["rl_velocity_mps"]) + ("" if math.isnan(ci) else f" ± {ci:.4f}")
    words = f"bias {row['posterior_bias']:+.2f}, {int(row['clusters'])} cl., sym. {row['symmetry']:.2f}"
    runs, seeds = int(row["n_runs"]), int(row["n_seeds"])
    # a seed run twice (a forced re-run) counts as two runs; say so rather than show 4/4 of 3 seeds
    of = f"/{runs}" + ("" if runs == seeds else f" runs, {seeds} seeds")
    at, near = f"{int(row['runs_at_optimum'])}{of}", f"{int(row['runs_within_1pct'])}{of}"
    return f"`{row['learned_config']}`", words, v, at, near


def _missing(value: object) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


def _signed_percent(fraction: object) -> str:
    return "" if _missing(fraction) else f"{float(fraction):+.1%}"  # type: ignore[arg-type]


def _calibrated(row: pd.Series) -> str:
    v = row.get("calibrated_velocity_mps")
    return "" if _missing(v) else f"{float(v):.4f} ({_signed_percent(row.get('calibrated_rel_error'))})"


def _setting(value: object) -> str:
    return "" if value is None or (isinstance(value, float) and math.isnan(value)) else str(value)


ENERGY_HEAD = ["oracle P+ (W)", "oracle COT", "cheapest per metre", "its v (m/s)", "its P+ (W)", "its COT"]
ENERGY_NOTE = (
    " Energy (docs/model.md §9): P+ mean positive actuator power, COT = P+ / (M g v); the cheapest per metre is the "
    "configuration of lowest COT among those that advance, beside the fastest (the oracle's); pareto.csv and "
    "pareto.png give the whole speed-energy front."
)


def _energy(row: pd.Series) -> list[str]:
    cheapest = f"`{row['cheapest_config']}`" if isinstance(row["cheapest_config"], str) else ""
    return [
        _num(row["oracle_power_w"], 3),
        _num(row["oracle_cost_of_transport"], 3),
        cheapest,
        _num(row["cheapest_velocity_mps"]),
        _num(row["cheapest_power_w"], 3),
        _num(row["cheapest_cost_of_transport"], 3),
    ]


FAULT_HEAD = [
    "fastest, worst failure v (m/s)",
    "its loss",
    "most fault-tolerant",
    "its v (m/s)",
    "its worst / mean (m/s)",
]
FAULT_NOTE = (
    " Faults (docs/model.md §10): the fastest configuration's velocity with its worst single actuator failed, and the "
    "share of its speed that costs; the most fault-tolerant configuration has the best such worst case (none under a "
    "budget of 1: every design then stands still), with its velocity and its worst and mean over failures."
)


def _faults(row: pd.Series) -> list[str]:
    tolerant = f"`{row['tolerant_config']}`" if isinstance(row["tolerant_config"], str) else ""
    worst, mean = _num(row["tolerant_worst_failure_mps"]), _num(row["tolerant_mean_failure_mps"])
    loss = row["oracle_failure_loss"]
    segment = row["oracle_worst_segment"]
    return [
        _num(row["oracle_worst_failure_mps"]) + ("" if _missing(segment) else f" (segment {int(segment)})"),
        "" if _missing(loss) else percent(float(loss)),
        tolerant,
        _num(row["tolerant_velocity_mps"]),
        f"{worst} / {mean}" if worst else "",
    ]


def render(table: pd.DataFrame, first: str, title: str, keys: Sequence[str] = ()) -> str:
    """Markdown of Table 3 or 4: ``first`` column, the constraint where ``first`` alone does not tell
    rows apart (a budget-11 run beside full actuation), the setting ``keys``, then the numbers."""
    with_constraint = table.groupby(first, sort=False)["constraint"].nunique().gt(1).any()
    lead = [first, *(["constraint"] if with_constraint else []), *keys]
    energy = "cheapest_config" in table  # Table 3 with report.pareto's energy columns
    faults = "tolerant_config" in table  # and report.fault_table's columns
    head = [
        *lead,
        "learned (RL)",
        "pattern",
        "RL v (m/s), 95 %",
        "at optimum",
        "within 1 %",
        "oracle",
        "oracle v (m/s)",
        "gap",
        *(ENERGY_HEAD if energy else []),
        *(FAULT_HEAD if faults else []),
        "study",
        "study v (m/s)",
        "RL - study (m/s)",
        "model vs study",
        "calibrated v (m/s)",
        "study check",
    ]
    lines = [f"### {title}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for _, row in table.iterrows():
        learned, words, v, at, near = _rl(row)
        oracle = f"`{row['oracle_config']}`" if isinstance(row["oracle_config"], str) else ""
        gap = percent(row["gap"])
        cells = [
            *(_setting(row[c]) for c in lead),
            learned,
            words,
            v,
            at,
            near,
            oracle,
            _num(row["oracle_velocity_mps"]),
            gap,
            *(_energy(row) if energy else []),
            *(_faults(row) if faults else []),
            row["study_pattern"] or "",
            _num(row["study_velocity_mps"], 3),
            _num(row["rl_minus_study_mps"]),
            _signed_percent(row.get("model_rel_error")),
            _calibrated(row),
            row.get("study_check") or "",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        "Pattern: posterior bias (mean active segment relative to the middle, -1 head .. +1 tail), "
        "contiguous clusters, symmetry about the middle (1 = mirror-symmetric). Gap = 1 - v_RL / v_oracle. "
        "At optimum: runs that learned the oracle's configuration; within 1 %: runs whose velocity is within 1 % "
        "of the oracle's (0.0005 m/s where the optimum is below 0.005 m/s). Model vs study: the oracle's "
        "velocity (the default model's best under the row's constraint) relative to the study's; calibrated: the "
        "best `wormopt calibrate target=study` run's; study check: whether the row agrees with the study's other "
        "rows (study_check.md gives each argument)." + (ENERGY_NOTE if energy else "") + (FAULT_NOTE if faults else ""),
        "",
    ]
    return "\n".join(lines)
