"""Find runs under run directories: :func:`read_runs` reads every run once (the one place that reads
run files), :func:`collect` keeps the finished training runs and lists the rest with a reason."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

import pandas as pd
import yaml

from wormopt import yamlfile
from wormopt.errors import WormoptError
from wormopt.model.constraint import Constraint
from wormopt.record import record as records
from wormopt.record.life import is_alive
from wormopt.report.grouping import flatten, from_record, setting_of

REQUIRED = (
    "constraint",
    "seed",
    "config",
    "velocity_mps",
    "timesteps",
    "masked",
)
PHYSICS = ("dynamics", "gait", "sim")  # the config sections the model (and so the oracle) is built from
BASIC = ("run_dir", "status", "command", "constraint", "seed", "budget", "masked")
MARKER = "sweep-job"  # a sweep job that skipped or resumed another run: it points there


class NoTrainingRuns(WormoptError):
    """No finished training run under the roots (a report of searches only has no Tables 3 and 4)."""


@dataclass(frozen=True)
class Excluded:
    run_dir: Path
    reason: str


def _candidates(root: Path, exclude: list[Path]) -> Iterable[Path]:
    """Directories that look like runs: they hold a result.json or Hydra's .hydra folder."""
    for marker in ("result.json", ".hydra"):
        for path in root.rglob(marker):
            if not any(path.resolve().is_relative_to(e) for e in exclude):
                yield path.parent


def _config(run_dir: Path) -> dict | None:
    """The composed config Hydra saved for the run, or None."""
    try:
        loaded = yamlfile.load((run_dir / ".hydra" / "config.yaml").read_text())
    except (OSError, yaml.YAMLError):
        return None
    return loaded if isinstance(loaded, dict) else None


def _row(run_dir: Path) -> dict[str, Any]:
    """One run as a record: result.json's fields, the constraint and seed (from the config where the
    result lacks them), ``options`` (the whole config as dotted keys), ``setting`` (see
    :mod:`grouping`), ``physics`` (the model's config sections) and ``status`` ``incomplete`` (no
    result.json), ``corrupt`` (unreadable) or ``dead`` (``running`` with no live owner: killed)."""
    rec = None
    try:
        rec = records.read(run_dir)
        result = {"status": "incomplete"} if rec is None else rec.to_json()
        if rec is not None and rec.record_version < 2:  # written before the record layer: only what it holds
            result = {k: v for k, v in json.loads((run_dir / records.FILE).read_text()).items()}
            result["run_dir"] = str(run_dir)
    except records.RecordError:
        result = {"status": "corrupt"}
    if result["status"] == "running" and not is_alive(run_dir):
        result["status"] = "dead"  # killed or preempted; resume=RUN_DIR or the same sweep continues it
    config = _config(run_dir)
    row: dict[str, Any] = {
        **result,
        "run_dir": str(run_dir),
        "options": {},
        "setting": {},
        "physics": None,
        "markers": [],
    }
    if config is not None:
        row["options"] = flatten(config)
        row["setting"] = setting_of(config)
        row["physics"] = {k: config[k] for k in PHYSICS if k in config}
        row.setdefault("seed", config.get("seed"))
        row.setdefault("budget", config.get("budget"))
        row.setdefault("masked", sorted((config.get("mask") or {}).get("segments") or []))
    if rec is not None and rec.setting:  # the record's own setting: what its command reads, as its config_key
        row["setting"] = from_record(rec.setting)
    for key in BASIC:
        row.setdefault(key, None)
    if row["constraint"] is None and config is not None:
        n = (config.get("dynamics") or {}).get("n_segments", 11)
        try:
            row["constraint"] = Constraint(n, row["budget"], frozenset(row["masked"] or ())).label
        except WormoptError:
            pass
    row["masked"] = tuple(row["masked"]) if row["masked"] is not None else None
    return row


def read_runs(roots: Iterable[Path], exclude: Iterable[Path] = ()) -> pd.DataFrame:
    """One row per run under ``roots`` (any command), sorted by directory; raises WormoptError (one
    line) for a root that is not a directory. A sweep job that skipped or resumed another run is not
    a row: the run it points to is (read even if it lies outside ``roots``), with the job's
    directory in its ``markers`` list. ``exclude``: folders that are not runs (the report's own)."""
    roots = [Path(r) for r in roots]
    for root in roots:
        if not root.is_dir():
            raise WormoptError(f"{root}: no such directory")
    skip = [Path(e).resolve() for e in exclude]
    found = {d.resolve(): d for root in roots for d in _candidates(root, skip)}
    rows = {key: _row(found[key]) for key in sorted(found, key=lambda k: str(found[k]))}
    for key, row in list(rows.items()):
        if row["command"] != MARKER or not row.get("existing_run"):
            continue
        target = Path(row["existing_run"]).resolve()
        if target not in rows:
            if not (target / "result.json").is_file():
                continue  # keep the marker: what it points to is gone
            rows[target] = _row(target)
        rows[target]["markers"].append(row["run_dir"])
        del rows[key]
    fields = sorted(set().union(*rows.values())) if rows else [*BASIC, "setting", "markers"]
    # object, every field in every row: a budget stays 5 (not 5.0) and a field a run lacks is None
    records = [{k: row.get(k) for k in fields} for row in rows.values()]
    frame = pd.DataFrame(records, columns=fields, dtype=object)
    return frame.sort_values("run_dir", kind="stable").reset_index(drop=True)


def _reason(row: pd.Series) -> str | None:
    """Why a training run is left out of the report, or None if it is in."""
    status = row["status"]
    if status == "incomplete":
        return "incomplete: no result.json (killed before it started)"
    if status == "corrupt":
        return "corrupt result.json"
    if status != "done":
        return {
            "running": "incomplete: still running",
            "dead": "dead: killed while running (resume it, or run its sweep again)",
            "interrupted": "interrupted (resume it)",
            "failed": f"failed: {row.get('error', '')}",
        }.get(status, f"status {status!r}")
    missing = [k for k in REQUIRED if k not in row or _absent(row[k])]
    if missing:
        return f"corrupt result.json: missing {', '.join(missing)}"
    if not row["setting"]:
        return "no .hydra/config.yaml: its setting is unknown"
    return None


def _absent(value: Any) -> bool:
    return value is None or (isinstance(value, float) and pd.isna(value))


def _per_budget_rows(runs: pd.DataFrame) -> pd.DataFrame:
    """A run of one policy across budgets (``per_budget``) as one row per budget, as if each budget had
    been its own run: it fills Table 3 by itself, in a group of its own (its setting has ``env.budgets``)."""
    if "per_budget" not in runs:
        return runs
    rows = []
    for _, run in runs.iterrows():
        per_budget = run["per_budget"]
        if not isinstance(per_budget, list) or run["status"] != "done":
            rows.append(run.to_dict())
            continue
        n = int(run.get("n_segments") or (run["options"] or {}).get("dynamics.n_segments") or 11)
        for entry in per_budget:
            label = Constraint(n, int(entry["budget"]), frozenset(run["masked"] or ())).label
            rows.append({**run.to_dict(), **entry, "constraint": label, "per_budget": None})
    return pd.DataFrame(rows, columns=runs.columns, dtype=object).reset_index(drop=True)


def collect(
    roots: Iterable[Path], exclude: Iterable[Path] = (), read: pd.DataFrame | None = None
) -> tuple[pd.DataFrame, list[Excluded]]:
    """The finished training runs under ``roots`` (result.json's fields, ``run_dir``, ``setting``, ``physics``),
    every one kept, repeats of a seed included; and the runs left out, with a reason. ``read``: what
    :func:`read_runs` already returned for ``roots``, so a caller that needs every command reads once."""
    roots = list(roots)
    runs = _per_budget_rows(read_runs(roots, exclude) if read is None else read)
    excluded, keep = [], []
    for i, row in runs.iterrows():
        if row["command"] == MARKER:  # still a row: the run it points to is gone
            excluded.append(Excluded(Path(row["run_dir"]), f"sweep job {row['status']}: {row['existing_run']} is gone"))
            continue
        if row["command"] not in ("train", None):
            continue  # oracle, simulate: not training results
        reason = _reason(row)
        if reason is None:
            keep.append(i)
        else:
            excluded.append(Excluded(Path(row["run_dir"]), reason))
    if not keep:
        raise NoTrainingRuns(f"no finished training runs under {', '.join(map(str, roots))}")
    table = runs.loc[keep].reset_index(drop=True)
    table["masked"] = table["masked"].map(tuple)
    table["budget"] = table["budget"].astype("Int64")
    return table, excluded
