"""Tables 3 and 4 as Markdown, for people; the CSV files keep every number unrounded."""

from __future__ import annotations

import math

import pandas as pd


def _num(value: float, digits: int = 4) -> str:
    return "" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}f}"


def percent(fraction: float) -> str:
    """One decimal; a mean a rounding error above the optimum (gap -1e-16) shows as 0.0%, not -0.0%."""
    return "" if math.isnan(fraction) else f"{round(fraction * 100, 1) + 0.0:.1f}%"


def _rl(row: pd.Series) -> tuple[str, str, str, str]:
    if not isinstance(row["learned_config"], str):
        return "not run", "", "", ""
    ci = row["rl_velocity_ci95_mps"]
    v = _num(row["rl_velocity_mps"]) + ("" if math.isnan(ci) else f" ± {ci:.4f}")
    words = f"bias {row['posterior_bias']:+.2f}, {int(row['clusters'])} cl., sym. {row['symmetry']:.2f}"
    return f"`{row['learned_config']}`", words, v, f"{int(row['seeds_at_optimum'])}/{int(row['n_seeds'])}"


def render(table: pd.DataFrame, first: str, title: str) -> str:
    head = [
        first,
        "learned (RL)",
        "pattern",
        "RL v (m/s), 95 %",
        "seeds at optimum",
        "oracle",
        "oracle v (m/s)",
        "gap",
        "study",
        "study v (m/s)",
        "RL - study (m/s)",
    ]
    lines = [f"### {title}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for _, row in table.iterrows():
        learned, words, v, seeds = _rl(row)
        oracle = f"`{row['oracle_config']}`" if isinstance(row["oracle_config"], str) else ""
        gap = percent(row["gap"])
        cells = [
            str(row[first]),
            learned,
            words,
            v,
            seeds,
            oracle,
            _num(row["oracle_velocity_mps"]),
            gap,
            row["study_pattern"] or "",
            _num(row["study_velocity_mps"], 3),
            _num(row["rl_minus_study_mps"]),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        "Pattern: posterior bias (mean active segment relative to the middle, -1 head .. +1 tail), "
        "contiguous clusters, symmetry about the middle (1 = mirror-symmetric). Gap = 1 - v_RL / v_oracle.",
        "",
    ]
    return "\n".join(lines)
