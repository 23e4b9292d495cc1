"""``wormopt report``: collect runs, aggregate them per constraint and setting, write Tables 3 and 4
(CSV, Markdown) and figures."""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

import pandas as pd
from omegaconf import OmegaConf

from wormopt.config import enumeration
from wormopt.errors import WormoptError
from wormopt.model import configuration
from wormopt.model.params import WormModel
from wormopt.record.files import write_atomic
from wormopt.report import (
    aggregate,
    codesign_table,
    fault_table,
    figures,
    markdown,
    methods_table,
    pareto,
    study,
    study_check,
)
from wormopt.report.collect import Excluded, NoTrainingRuns, collect, read_runs
from wormopt.simulator.answer import answer_key
from wormopt.simulator.engine import Simulator
from wormopt.simulator.store import OracleStore
from wormopt.viz import kymographs

OUT_NAME = "report"  # default output folder, inside the first run directory


def default_out(roots: list[Path]) -> Path:
    """Where the report goes unless told: beside the runs, ``<first run dir>/report``."""
    return Path(roots[0]) / OUT_NAME


def _shared_model(runs: pd.DataFrame) -> WormModel | None:
    """The physics every run used, or None if they differ (or a config lacks it): how to run
    (threads, trajectory rate) does not change a velocity, so it does not count."""
    models = []
    for physics in runs["physics"]:
        try:
            model = WormModel.from_cfg(OmegaConf.create(physics))
        except (KeyError, TypeError, WormoptError):
            return None
        models.append(model.with_(sim={"threads": None, "trajectory_hz": 100.0}))
    return models[0] if all(m == models[0] for m in models) else None


def _oracle_settings(runs: pd.DataFrame) -> tuple[OracleStore, int]:
    """The store and limit of the runs' answer keys: the first run's (by directory) ``oracle.store`` or its
    ``<runs_root>/oracle-store``, and its ``oracle.limit`` (the defaults for runs made before the section)."""
    options = runs["options"].iloc[0] if len(runs) else {}
    options = options if isinstance(options, dict) else {}
    section = {k[len("oracle.") :]: v for k, v in options.items() if k.startswith("oracle.")}
    cfg = {"oracle": section, "runs_root": options.get("runs_root", "runs")}
    return OracleStore(enumeration.store_root(cfg)), enumeration.from_cfg(cfg).limit


def _fill_oracle(table: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """Rows the study has but no run covered (or whose runs' optimum was unknown) get the answer key of their
    constraint (the row's budget and mask) with the runs' own physics, from the runs' oracle store (enumerated
    and stored there within the runs' ``oracle.limit``); left empty if the runs' physics differ, or over the
    limit with nothing stored."""
    missing = table["oracle_velocity_mps"].isna()
    if not missing.any():
        return table
    model = _shared_model(runs)
    if model is None:
        return table
    store, limit = _oracle_settings(runs)
    table = table.copy()
    for i in table.index[missing]:  # every row's constraint exists for the runs' worm (_possible)
        key = answer_key(model, pareto.row_constraint(table.loc[i], model.n), store, limit)
        if key is not None:
            table.at[i, "oracle_config"], table.at[i, "oracle_velocity_mps"] = key.optimum()
    return table


def _kymographs(table3: pd.DataFrame, runs: pd.DataFrame, path: Path) -> Path | None:
    """Strain kymographs of the best configuration (the oracle's) of every budget in Table 3, the last three
    seconds of each: the gaits side by side. None where the runs' physics differ."""
    model = _shared_model(runs)
    if model is None:
        return None
    panels = []
    for _, row in table3.drop_duplicates("actuators").iterrows():
        config = row["oracle_config"]
        if isinstance(config, str):
            traj, _ = Simulator(model).trajectory(configuration.parse(config, model.n))
            panels.append((f"{int(row['actuators'])} actuators", traj))  # the panel names the configuration
    return kymographs(panels, model.dynamics.L0, path, seconds=3.0) if panels else None


def _possible(table: pd.DataFrame, n: int) -> pd.DataFrame:
    """The rows an ``n``-segment worm can have: the study's rows for 10 actuators or a mask of segments 4-8 are
    dropped for a shorter worm (their constraint does not exist), every other row kept."""

    def exists(row: pd.Series) -> bool:
        try:
            pareto.row_constraint(row, n)
        except WormoptError:
            return False
        return True

    return table[[exists(r) for _, r in table.iterrows()]].reset_index(drop=True)


def _one_worm(runs: pd.DataFrame, excluded: list[Excluded]) -> tuple[pd.DataFrame, list[Excluded]]:
    """Tables 3 and 4 are of one segment count: the study's 11 where runs have it, else the most common one;
    training runs of other counts are left out of them with that reason (methods.md compares every count)."""
    counts = runs["config"].map(len)
    if counts.nunique() == 1:
        return runs, excluded
    n = study.SEGMENTS if (counts == study.SEGMENTS).any() else int(counts.value_counts().idxmax())
    why = f"Tables 3 and 4 are of one segment count (N={n} here); this run has another (see methods.md)"
    left = [Excluded(Path(d), why) for d in runs.loc[counts != n, "run_dir"]]
    return runs[counts == n].reset_index(drop=True), [*excluded, *left]


def build_report(roots: Iterable[Path], out: Path | None = None, draw: bool = True) -> dict:
    """Write ``table3.{csv,md}``, ``table4.{csv,md}``, ``pareto.csv`` and the PNG figures into ``out`` (default
    :func:`default_out`), and ``methods.{csv,md,png}`` where runs have a ``method`` (:mod:`methods_table`; with only
    search runs, those alone). ``out`` itself is never collected as runs. ``draw=False`` writes the same tables and
    no PNG (drawing is most of a small report's time). Returns counts, what was left out and why, the files
    written, both tables and the setting keys that tell groups apart."""
    roots = [Path(r) for r in roots]
    out = default_out(roots) if out is None else Path(out)
    if out.exists() and not out.is_dir():
        raise WormoptError(f"--out {out}: is a file; the report needs a directory")
    everything = read_runs(roots, exclude=[out])  # every command's runs, read once
    # searches and PPO per problem; local optima from the runs' answer keys (their store, or small enough)
    compared = methods_table.build(
        everything, out, lambda group: methods_table.oracle_local_optima(group, *_oracle_settings(group)), draw
    )
    compared = [*compared, *codesign_table.build(everything, out, draw)]  # codesign.{csv,md}: docs/codesign.md
    try:
        runs, excluded = collect(roots, read=everything)
    except NoTrainingRuns:
        if not compared:
            raise
        # only searches: no Tables 3 and 4 (they are of training runs), the comparison alone
        return {
            "runs": 0,
            "seeds": 0,
            "constraints": 0,
            "groups": 0,
            "setting_keys": [],
            "excluded": [],
            "written": compared,
        }
    runs, excluded = _one_worm(runs, excluded)
    n = len(runs["config"].iloc[0])
    keys = aggregate.setting_keys(runs)
    summary = aggregate.per_constraint(runs, keys)
    calibration = study_check.best_calibration(everything)
    t3, t4 = _possible(aggregate.table3(summary, n, keys), n), _possible(aggregate.table4(summary, keys), n)
    t3 = study_check.with_study_check(_fill_oracle(t3, runs), "actuators", calibration)
    t4 = study_check.with_study_check(_fill_oracle(t4, runs), "masked_segments", calibration)
    energy = pareto.tables_for(_shared_model(runs), [t3, t4], *_oracle_settings(runs))  # each row's every config
    t3 = pareto.with_energy(t3, energy, n)
    t3 = fault_table.with_faults(t3, energy, _shared_model(runs), *_oracle_settings(runs))  # docs/model.md §10
    csv3, csv4 = t3.drop(columns=aggregate.EXTRA), t4.drop(columns=aggregate.EXTRA)
    written = [
        write_atomic(out / "table3.csv", csv3.to_csv(index=False)),
        write_atomic(
            out / "table3.md",
            markdown.render(csv3, "actuators", "Table 3: best configuration per number of actuators", keys),
        ),
        write_atomic(out / "table4.csv", csv4.to_csv(index=False)),
        write_atomic(
            out / "table4.md",
            markdown.render(csv4, "masked_segments", "Table 4: best configuration with masked segments", keys),
        ),
        write_atomic(out / "study_check.md", study_check.markdown(calibration)),
    ]
    if draw:
        written += [
            figures.velocity_vs_budget(t3, out / "velocity_vs_budget.png"),
            figures.budget_map(summary, runs, n, keys, out / "budget_map.png"),
            figures.training_curves(summary, runs, keys, out / "training_curves.png"),
        ]
    written += [*pareto.write(energy, t3, out, draw), *compared]
    if draw and (k := _kymographs(t3, runs, out / "kymographs.png")) is not None:
        written.append(k)
    return {
        "runs": len(runs),
        "seeds": int(runs["seed"].nunique()),
        "constraints": int(summary["constraint"].nunique()),
        "groups": len(summary),
        "setting_keys": keys,
        "excluded": excluded,
        "written": written,
        "table3": t3,
        "table4": t4,
    }
