"""``wormopt runs``: every run under run directories, one row each, filtered by ``KEY=VALUE``.

A filter key is a result.json field (``status``, ``command``, ``budget``, ``constraint``, ``gap``,
...) or a dotted config key (``ppo.total_timesteps``, ``env.exploring_starts``); a key no run has
is a typo, and a one-line error. Values compare as typed in an override: ``budget=5``,
``masked=[6,7]``, ``ppo.regularizer=entropy``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Iterable, Sequence

import pandas as pd

from wormopt.errors import ConfigError
from wormopt.report import grouping
from wormopt.report.collect import MARKER, read_runs

COLUMNS = ("status", "command", "constraint", "seed", "setting", "result", "directory")
# result.json fields worth a column of their own in --csv / --json output
FIELDS = (
    "budget",
    "masked",
    "method",
    "config",
    "velocity_mps",
    "oracle_config",
    "oracle_velocity_mps",
    "gap",
    "evaluations",
    "timesteps",
)


def split_arguments(items: Sequence[str]) -> tuple[list[Path], list[tuple[str, str]]]:
    """Command-line words into run directories and ``KEY=VALUE`` filters (a word with ``=`` that is
    not an existing directory is a filter)."""
    roots, filters = [], []
    for item in items:
        if "=" in item and not Path(item).is_dir():
            key, value = item.split("=", 1)
            if not key:
                raise ConfigError(f"filter {item!r}: needs KEY=VALUE, e.g. status=done or ppo.total_timesteps=30000")
            filters.append((key, value))
        else:
            roots.append(Path(item))
    return roots, filters


def _value(row: pd.Series, key: str) -> tuple[bool, Any]:
    """(has it, value): a result.json field first, then the run's config by dotted key."""
    if key in row.index and key not in ("options", "setting", "physics") and row[key] is not None:
        return True, row[key]
    options = row["options"] if "options" in row.index and isinstance(row["options"], dict) else {}
    if key in options:
        return True, options[key]
    return False, None


def _known(runs: pd.DataFrame, key: str) -> bool:
    return key in runs.columns or any(isinstance(o, dict) and key in o for o in runs.get("options", []))


def select(runs: pd.DataFrame, filters: Sequence[tuple[str, str]]) -> pd.DataFrame:
    """The runs matching every filter; raises ConfigError (one line) for a key no run has."""
    for key, value in filters:
        if not runs.empty and not _known(runs, key):
            raise ConfigError(
                f"filter {key}={value}: no run has a result field or config key {key!r} "
                "(e.g. status, command, budget, seed, ppo.total_timesteps)"
            )
        keep = []
        for _, row in runs.iterrows():
            has, actual = _value(row, key)
            keep.append(has and grouping.matches(actual, value))
        runs = runs[pd.Series(keep, index=runs.index, dtype=bool)]
    return runs


def _num(value: Any, fmt: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    return format(value, fmt)


def result_text(row: pd.Series) -> str:
    """What a run found, in one line: the learned configuration and its velocity (and gap), the
    oracle's optimum, a simulated velocity, or why there is none."""
    command, status = row.get("command"), row.get("status")
    if command == MARKER:  # a sweep job whose run is gone (else the run itself is listed)
        return f"{status}: points to {row.get('existing_run')}, which is gone"
    if status == "failed":
        return str(row.get("error") or "failed")
    if status in ("running", "interrupted") and row.get("timesteps") is not None:
        return f"at {row['timesteps']} timesteps"
    if status != "done":
        return ""
    if command in ("train", "search"):
        found = f"{row.get('config')} {_num(row.get('velocity_mps'), '.4f')} m/s"
        if command == "search":
            found = f"{row.get('method')}: {found} after {_num(row.get('evaluations'), 'd')} evaluations"
        if row.get("oracle_config") is None:  # over the oracle's limit: no answer key, no gap
            return f"{found}; oracle unknown"
        return (
            f"{found}; oracle {row.get('oracle_config')} {_num(row.get('oracle_velocity_mps'), '.4f')} m/s, "
            f"gap {_num(row.get('gap'), '.1%')}"
        )
    if command == "oracle":
        return f"optimum {row.get('oracle_config')} {_num(row.get('oracle_velocity_mps'), '.4f')} m/s"
    if command == "simulate":
        return f"{row.get('config')} {_num(row.get('velocity_mps'), '.4f')} m/s"
    return ""


def list_runs(items: Iterable[str], exclude: Iterable[Path] = ()) -> tuple[pd.DataFrame, list[str]]:
    """Rows for ``wormopt runs`` (columns :data:`COLUMNS`, the setting ``keys`` one each, :data:`FIELDS`,
    ``run_dir`` and ``sweep_jobs``, the sweep jobs that skipped or resumed into the run), and the
    setting keys in which the listed runs differ. ``items``: run directories and ``KEY=VALUE``
    filters; no directory means ``runs/``."""
    roots, filters = split_arguments(list(items))
    runs = select(read_runs(roots or [Path("runs")], exclude), filters)
    # a run without a saved config has no setting; it would make every key look different
    keys = grouping.differing_keys(s for s in runs["setting"] if s) if not runs.empty else []
    rows = []
    for _, row in runs.iterrows():
        setting = row["setting"] or {}
        jobs = list(row["markers"] or [])
        directory = row["run_dir"] + (f" (+{len(jobs)} sweep job{'s' * (len(jobs) > 1)})" if jobs else "")
        rows.append(
            {
                "status": row["status"],
                "command": row["command"] or "",
                "constraint": row["constraint"] or "",
                "seed": row["seed"],
                "setting": grouping.label(setting, keys) if setting else "",
                "result": result_text(row),
                "directory": directory,
                **{k: grouping.text(setting[k]) if k in setting else None for k in keys},
                **{k: row.get(k) for k in FIELDS},
                "run_dir": row["run_dir"],
                "sweep_jobs": jobs,
            }
        )
    return pd.DataFrame(rows, columns=[*COLUMNS, *keys, *FIELDS, "run_dir", "sweep_jobs"], dtype=object), keys
