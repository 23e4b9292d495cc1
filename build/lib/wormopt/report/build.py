"""``wormopt report``: collect runs, aggregate seeds, write Tables 3 and 4 (CSV, Markdown) and figures."""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

import pandas as pd
from omegaconf import OmegaConf

from wormopt.config.problem import Problem
from wormopt.model.constraint import Constraint
from wormopt.record.files import write_atomic
from wormopt.report import aggregate, figures, markdown
from wormopt.report.collect import collect
from wormopt.simulator import oracle


def _fill_oracle(table: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """Rows the study has but no run covered still get the oracle, with the runs' own physics."""
    missing = table["oracle_velocity_mps"].isna()
    if not missing.any() or runs["setting_key"].nunique() != 1:
        return table
    model = Problem.from_cfg(OmegaConf.load(Path(runs["run_dir"].iloc[0]) / ".hydra" / "config.yaml")).model
    table = table.copy()
    for i in table.index[missing]:
        label = table.at[i, "constraint"]
        budget = int(label.split("=")[1]) if label.startswith("budget=") else None
        masked = frozenset(int(s) for s in label.split("=")[1].split(",")) if label.startswith("mask=") else frozenset()
        config, velocity = oracle.enumerate_velocities(model, Constraint(model.n, budget, masked)).optimum()
        table.at[i, "oracle_config"], table.at[i, "oracle_velocity_mps"] = config, velocity
    return table


def build_report(roots: Iterable[Path], out: Path) -> dict:
    """Write ``table3.{csv,md}``, ``table4.{csv,md}`` and the PNG figures into ``out``."""
    runs, excluded = collect(roots)
    n = len(runs["config"].iloc[0])
    summary = aggregate.per_constraint(runs)
    t3 = _fill_oracle(aggregate.table3(summary, n), runs)
    t4 = _fill_oracle(aggregate.table4(summary), runs)
    out = Path(out)
    written = [
        write_atomic(out / "table3.csv", t3.to_csv(index=False)),
        write_atomic(
            out / "table3.md", markdown.render(t3, "actuators", "Table 3: best configuration per number of actuators")
        ),
        write_atomic(out / "table4.csv", t4.to_csv(index=False)),
        write_atomic(
            out / "table4.md",
            markdown.render(t4, "masked_segments", "Table 4: best configuration with masked segments"),
        ),
        figures.velocity_vs_budget(t3, out / "velocity_vs_budget.png"),
        figures.budget_map(runs, n, out / "budget_map.png"),
        figures.training_curves(runs, out / "training_curves.png"),
    ]
    return {
        "runs": len(runs),
        "constraints": len(summary),
        "excluded": excluded,
        "written": written,
        "table3": t3,
        "table4": t4,
    }
