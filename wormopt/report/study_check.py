"""The study beside itself and beside the model: each study row's consistency verdict (no model needed,
:mod:`consistency`), the default model's error (the oracle under the row's constraint) and the best
calibration's (a ``wormopt calibrate`` run among the collected ones)."""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import Any

import pandas as pd

from wormopt.report import consistency, study

COLUMNS = ["study_check", "model_rel_error", "calibrated_velocity_mps", "calibrated_rel_error"]


@functools.lru_cache(maxsize=1)
def _self_check() -> tuple[dict[str, str], str]:
    """The study's row verdicts and their report section. The study's tables are constants and the check
    enumerates every configuration per masked row (a sixth of a second), so it runs once per process, not three
    times per report; callers copy the verdicts."""
    findings = consistency.check_study(study.TABLE3, study.TABLE4)
    verdicts = consistency.row_verdicts(study.TABLE3, study.TABLE4, findings)
    return verdicts, consistency.markdown(study.TABLE3, study.TABLE4, findings)


def _label(row: pd.Series, first: str) -> str:
    """The study row a table row stands for, in the verdicts' and calibration's labels."""
    if first == "actuators":
        return f"budget={int(row['actuators'])}"
    return consistency.mask_label(tuple(row["masked"]))


def best_calibration(runs: pd.DataFrame, target: str = "study") -> dict[str, Any] | None:
    """The done calibration to ``target`` with the lowest loss among ``runs`` (any command), or None."""
    if "command" not in runs:
        return None
    done = runs[(runs["command"] == "calibrate") & (runs["status"] == "done")]
    done = done[done["target"] == target] if "target" in done else done.iloc[0:0]
    if done.empty:
        return None
    return done.loc[done["loss"].astype(float).idxmin()].to_dict()


def with_study_check(table: pd.DataFrame, first: str, calibration: dict[str, Any] | None) -> pd.DataFrame:
    """``table`` (Table 3 or 4) with :data:`COLUMNS` filled on the rows the study has."""
    verdicts = dict(_self_check()[0])
    fitted = {r["constraint"]: r for r in (calibration or {}).get("rows") or []}
    table = table.copy()
    for column in COLUMNS:
        table[column] = None if column == "study_check" else math.nan
    for i, row in table.iterrows():
        v_study = row["study_velocity_mps"]
        if pd.isna(v_study):
            continue
        label = _label(row, first)
        table.at[i, "study_check"] = verdicts.get(label, "")
        if not pd.isna(row["oracle_velocity_mps"]):
            table.at[i, "model_rel_error"] = (row["oracle_velocity_mps"] - v_study) / v_study
        if label in fitted:
            table.at[i, "calibrated_velocity_mps"] = fitted[label]["model_velocity_mps"]
            table.at[i, "calibrated_rel_error"] = fitted[label]["rel_error"]
    return table


def _shown(run_dir: str) -> str:
    """A run directory as the report shows it: relative to the working directory when below it, else its name
    (a report committed with a project names no folder outside it)."""
    path = Path(run_dir)
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return path.name


def markdown(calibration: dict[str, Any] | None) -> str:
    """``study_check.md``: the verdict of every study row with its argument, and the calibration used."""
    lines = ["### The study checked against itself", "", _self_check()[1]]
    if calibration is None:
        lines.append("No calibration among the runs (`wormopt calibrate target=study` adds one).\n")
    else:
        fitted = " ".join(calibration.get("overrides") or []) or "(the defaults)"
        lines.append(
            f"Best calibration (`{_shown(calibration['run_dir'])}`): loss {float(calibration['loss']):.4g} "
            f"(default model {float(calibration['start_loss']):.4g}), fitted `{fitted}`.\n"
        )
    return "\n".join(lines)
