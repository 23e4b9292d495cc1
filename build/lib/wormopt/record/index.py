"""Where runs live: an explicit index file, never a walk of whatever folder lies above.

``<root>/index.jsonl`` gets one line per run when it starts (its directory, command and
configuration key); appends of one short line are atomic, so concurrent runs and sweeps share it.
Statuses are not kept here: they are read from each run's own record, which is the truth.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Iterator
from pathlib import Path

from wormopt.record.record import RunRecord, Status, try_read

FILE = "index.jsonl"


class RunIndex:
    """The index of runs under one runs root (``runs/`` by default; ``runs_root=DIR``)."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root).resolve()

    @property
    def path(self) -> Path:
        return self.root / FILE

    def register(self, record: RunRecord) -> None:
        self.root.mkdir(parents=True, exist_ok=True)
        line = (
            json.dumps(
                {"run_dir": str(record.path.resolve()), "command": record.command, "config_key": record.config_key}
            )
            + "\n"
        )
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, line.encode())
        finally:
            os.close(fd)

    def run_dirs(self) -> list[Path]:
        """Indexed run directories that still exist, in first-registered order."""
        if not self.path.is_file():
            return []
        seen: dict[Path, None] = {}
        for line in self.path.read_text().splitlines():
            try:
                seen[Path(json.loads(line)["run_dir"])] = None
            except (ValueError, KeyError, TypeError):
                continue  # a line cut by a crash mid-append
        return [d for d in seen if d.is_dir()]


def records(run_dirs: Iterable[Path]) -> Iterator[RunRecord]:
    for run_dir in run_dirs:
        rec = try_read(run_dir)
        if rec is not None:
            yield rec


def find(
    run_dirs: Iterable[Path], config_key: str, statuses: Iterable[Status], command: str = "train"
) -> RunRecord | None:
    """The first record among ``run_dirs`` of ``command`` with ``config_key`` and one of ``statuses``."""
    wanted = set(statuses)
    for rec in records(run_dirs):
        if rec.command == command and rec.config_key == config_key and rec.status in wanted:
            return rec
    return None
