"""Find training runs under run directories; keep the finished ones, list the rest with a reason."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

import pandas as pd

from wormopt.errors import WormoptError

REQUIRED = (
    "constraint",
    "seed",
    "config",
    "velocity_mps",
    "oracle_config",
    "oracle_velocity_mps",
    "reached_optimum",
    "timesteps",
    "masked",
)


@dataclass(frozen=True)
class Excluded:
    run_dir: Path
    reason: str


def _candidates(root: Path) -> Iterable[Path]:
    """Directories that look like runs: they hold a result.json or Hydra's .hydra folder."""
    seen = set()
    for marker in ("result.json", ".hydra"):
        for path in root.rglob(marker):
            if path.parent not in seen:
                seen.add(path.parent)
                yield path.parent


def collect(roots: Iterable[Path]) -> tuple[pd.DataFrame, list[Excluded]]:
    """One row per finished training run (columns: result.json's fields + run_dir); a later run of
    the same constraint, setting and seed replaces an earlier one."""
    rows, excluded = [], []
    roots = [Path(r) for r in roots]
    for root in roots:
        if not root.is_dir():
            raise WormoptError(f"{root}: no such directory")
    for run_dir in sorted({d for root in roots for d in _candidates(root)}):
        file = run_dir / "result.json"
        if not file.is_file():
            excluded.append(Excluded(run_dir, "incomplete: no result.json (killed before it started)"))
            continue
        try:
            result = json.loads(file.read_text())
        except (OSError, ValueError):
            excluded.append(Excluded(run_dir, "corrupt result.json"))
            continue
        if not isinstance(result, dict) or result.get("command") != "train":
            continue  # oracle, simulate, skipped sweep jobs: not training results
        status = result.get("status")
        if status != "done":
            why = {
                "running": "incomplete: still running, or killed",
                "interrupted": "interrupted (resume it)",
                "failed": f"failed: {result.get('error', '')}",
            }.get(status, f"status {status!r}")
            excluded.append(Excluded(run_dir, why))
            continue
        missing = [k for k in REQUIRED if k not in result]
        if missing:
            excluded.append(Excluded(run_dir, f"corrupt result.json: missing {', '.join(missing)}"))
            continue
        rows.append({**result, "run_dir": str(run_dir), "mtime": file.stat().st_mtime})
    if not rows:
        raise WormoptError(f"no finished training runs under {', '.join(map(str, roots))}")
    table = pd.DataFrame(rows).sort_values("mtime")
    table["masked"] = table["masked"].map(tuple)
    table["budget"] = table["budget"].astype("Int64") if "budget" in table else pd.NA
    if "setting_key" not in table:
        table["setting_key"] = ""
    table = table.drop_duplicates(["constraint", "setting_key", "seed"], keep="last")
    return table.reset_index(drop=True), excluded
