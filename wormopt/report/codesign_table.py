"""The report's co-design table (``codesign.{csv,md}``): per objective and budget, each done ``wormopt codesign``
run's placement and design beside the fixed gait's optimum, the gain, and whether the best placement changed."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from wormopt.record.files import write_atomic

COLUMNS = [
    "objective",
    "budget",
    "method",
    "config",
    "design",
    "velocity_mps",
    "score",
    "fixed_config",
    "fixed_velocity_mps",
    "fixed_score",
    "gain",
    "placement_changed",
    "at_bound",
    "evaluations",
    "cycles",
    "run_dir",
]


def _done(everything: pd.DataFrame) -> pd.DataFrame:
    """The done ``wormopt codesign`` runs among every command's."""
    return everything[(everything["command"] == "codesign") & (everything["status"] == "done")]


def table(everything: pd.DataFrame) -> pd.DataFrame:
    """One row per done codesign run (recovery runs, with a fixed placement, left out), by objective, budget,
    method and run directory."""
    if everything.empty or "command" not in everything:
        return pd.DataFrame(columns=COLUMNS)
    runs = _done(everything)
    if "failed" in runs:
        runs = runs[runs["failed"].isna()]
    if "shard" in runs:  # a grid's shard holds some of its cells: the merged grid run is the row
        runs = runs[runs["shard"].isna()]
    rows = []
    for _, r in runs.iterrows():
        design = " ".join(f"{k}={v:.4g}" for k, v in (r["design"] or {}).items())
        bounds = " ".join(f"{k}:{side}" for k, side in (r["at_bound"] or {}).items())
        rows.append(
            {
                **{k: r[k] for k in COLUMNS if k in r and k not in ("design", "at_bound", "placement_changed")},
                "design": design,
                "at_bound": bounds,
                "placement_changed": r["config"] != r["fixed_config"],
            }
        )
    frame = pd.DataFrame(rows, columns=COLUMNS)
    key = frame["budget"].map(lambda b: -1 if b is None or (isinstance(b, float) and math.isnan(b)) else int(b))
    order = frame.assign(_budget=key).sort_values(["objective", "_budget", "method", "run_dir"], kind="stable").index
    return frame.loc[order].reset_index(drop=True)


def markdown(frame: pd.DataFrame) -> str:
    def cell(x: object) -> str:
        if x is None or (isinstance(x, float) and math.isnan(x)):
            return ""
        if isinstance(x, float):
            return f"{x:.4g}"
        return f"`{x}`" if isinstance(x, str) and x and set(x) <= {"X", "."} else str(x)

    head = ["objective", "budget", "method", "placement", "design", "v (m/s)", "score", "fixed gait's placement"]
    head += ["its v (m/s)", "its score", "gain", "placement changed", "at a bound", "evaluations"]
    keys = [c for c in COLUMNS if c not in ("cycles", "run_dir")]
    lines = ["### Co-design: placement and gait against the fixed gait's optimum", ""]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for _, r in frame.iterrows():
        gain = "" if r["gain"] is None or pd.isna(r["gain"]) else f"{float(r['gain']):+.1%}"
        cells = [cell(r[k]) if k != "gain" else gain for k in keys]
        cells[keys.index("placement_changed")] = "yes" if r["placement_changed"] else "no"
        lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        "Gain: the score's gain over the fixed gait's optimum (docs/codesign.md), relative to its magnitude. "
        "Evaluations: distinct (placement, gait) pairs the method simulated.",
        "",
    ]
    return "\n".join(lines)


MAP_BUDGET = 5  # the placement map's budget where its grid run has none (every budget's cells)


def placement_map(everything: pd.DataFrame, out: Path) -> list[Path]:
    """``placement_map.png`` from the first done grid run (``codesign.method=grid``, by run directory) over two free
    keys, whole (not a shard): which placement is best in each cell, for its budget (else ``MAP_BUDGET``)."""
    from wormopt.codesign.placement_map import placement_map as draw

    if everything.empty or "command" not in everything or "grid" not in everything:
        return []
    runs = _done(everything)
    for _, r in runs[runs["method"] == "grid"].iterrows():
        if r.get("shard") is not None or len(r["design"] or {}) != 2:
            continue
        grid = pd.read_csv(Path(r["run_dir"]) / "grid.csv", dtype={"config": str})
        budget = MAP_BUDGET if r["budget"] is None or pd.isna(r["budget"]) else int(r["budget"])
        keys = tuple(r["design"])
        return [draw(grid.to_dict("records"), (keys[0], keys[1]), budget, Path(out) / "placement_map.png")]
    return []


def build(everything: pd.DataFrame, out: Path, draw: bool = True) -> list[Path]:
    """``codesign.csv``, ``codesign.md`` and (with ``draw``) ``placement_map.png`` in ``out``; nothing where no
    codesign run is done."""
    frame = table(everything)
    if frame.empty:
        return []
    return [
        write_atomic(Path(out) / "codesign.csv", frame.to_csv(index=False)),
        write_atomic(Path(out) / "codesign.md", markdown(frame)),
        *(placement_map(everything, out) if draw else []),
    ]
