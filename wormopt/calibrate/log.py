"""The evaluation log: one JSON line per evaluated point, replayed on resume.

The optimisers are deterministic given the seed and the loss values they see, so a resumed run asks
for the same points in the same order; the log answers the ones already evaluated (exactly: JSON keeps
a float's shortest round-trip repr) and the run continues where it was interrupted.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from wormopt.errors import ConfigError
from wormopt.record.files import write_atomic

LOG_NAME = "calibration_log.jsonl"


def point_key(point: dict[str, Any]) -> str:
    return json.dumps({k: (float(v) if isinstance(v, float) else v) for k, v in point.items()}, sort_keys=True)


class EvalLog:
    """Evaluated points of one calibration; ``fingerprint`` (the settings that decide the numbers) must
    match the one a resumed log was written with."""

    def __init__(self, path: Path, fingerprint: dict[str, Any]) -> None:
        self.path = Path(path)
        self.entries: dict[str, dict[str, Any]] = {}
        if self.path.exists():
            self._load(fingerprint)
        else:
            write_atomic(self.path, json.dumps({"fingerprint": fingerprint}) + "\n")

    def _load(self, fingerprint: dict[str, Any]) -> None:
        lines = self.path.read_text().splitlines(keepends=True)
        good = [ln for ln in lines if ln.endswith("\n") and _parses(ln)]
        if not good or json.loads(good[0]).get("fingerprint") != fingerprint:
            old = json.loads(good[0]).get("fingerprint", {}) if good else {}
            diff = sorted(k for k in set(old) | set(fingerprint) if old.get(k) != fingerprint.get(k))
            raise ConfigError(
                f"{self.path.parent} holds a calibration with other settings ({', '.join(diff) or 'unreadable log'}):"
                " use a new run directory"
            )
        for ln in good[1:]:
            entry = json.loads(ln)
            self.entries[point_key(entry["point"])] = entry
        if len(good) < len(lines):  # a line cut short by a kill: drop it so appends start on a fresh line
            write_atomic(self.path, "".join(good))

    def get(self, point: dict[str, Any]) -> dict[str, Any] | None:
        return self.entries.get(point_key(point))

    def append(self, entry: dict[str, Any]) -> None:
        """Record one evaluation durably before the optimiser sees it."""
        with open(self.path, "a") as f:
            f.write(json.dumps(entry, allow_nan=False) + "\n")
            f.flush()
            os.fsync(f.fileno())
        self.entries[point_key(entry["point"])] = entry


def _parses(line: str) -> bool:
    try:
        json.loads(line)
    except ValueError:
        return False
    return True
