"""The run record, ``result.json``: typed, versioned, read and written only here.

On disk it is one flat JSON object: the fields of :class:`RunRecord` beside the command's own results
(``config``, ``velocity_mps``, ``gap``, ...), so ``jq .gap runs/*/*/result.json`` keeps working.
Version 1 records (before this layer) read as version 2 with the fields they lack left empty.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, fields
from enum import Enum
from pathlib import Path
from typing import Any

from wormopt.config.schema import WormoptConf
from wormopt.errors import WormoptError
from wormopt.model.constraint import Constraint
from wormopt.record.files import write_json

RECORD_VERSION = 2
FILE = "result.json"


class Status(str, Enum):
    """Where a run is in its life. ``running`` with no live owner (see ``life.is_alive``) is a dead run."""

    running = "running"
    done = "done"
    interrupted = "interrupted"  # Ctrl-C or SIGTERM: resumable from its last resume point
    failed = "failed"


class Marker(str, Enum):
    """What a sweep job did instead of running (its record points at ``existing_run``)."""

    skipped = "skipped"  # a done run with the same configuration exists
    resumed = "resumed"  # an interrupted or dead run with the same configuration was continued
    busy = "busy"  # another live process holds the run


class RecordError(WormoptError):
    """A result.json that exists but cannot be read as a record."""


@dataclass
class RunRecord:
    """One run: what it computes, how far it got, where, and its results (``result``, command-specific)."""

    command: str
    status: Status | Marker
    run_dir: str
    constraint: str | None = None  # label: full, budget=3, mask=6,7, budget=3,mask=6,7
    budget: int | None = None
    masked: list[int] = field(default_factory=list)  # 1-based
    n_segments: int | None = None
    seed: int | None = None
    config_key: str | None = None
    setting_key: str | None = None
    setting: dict[str, Any] = field(default_factory=dict)  # dotted config keys -> values, without constraint and seed
    existing_run: str | None = None  # markers: the run this job stands for
    error: str | None = None  # failed: one line
    host: str | None = None
    pid: int | None = None
    started: str | None = None  # ISO 8601, UTC
    updated: str | None = None
    versions: dict[str, str] = field(default_factory=dict)
    git_commit: str | None = None
    record_version: int = RECORD_VERSION
    result: dict[str, Any] = field(default_factory=dict)

    @property
    def path(self) -> Path:
        return Path(self.run_dir)

    def to_json(self) -> dict[str, Any]:
        out = {k: v for k, v in asdict(self).items() if k != "result"}
        out["status"] = self.status.value
        clash = set(out) & set(self.result)
        if clash:
            raise ValueError(f"result fields {sorted(clash)} shadow record fields")
        return {**out, **self.result}

    @classmethod
    def from_json(cls, obj: Any, run_dir: Path) -> RunRecord:
        if not isinstance(obj, dict) or not isinstance(obj.get("command"), str):
            raise RecordError(f"{run_dir}: result.json is not a run record")
        names = {f.name for f in fields(cls)} - {"result"}
        known = {k: obj[k] for k in names if k in obj}
        try:
            status = obj.get("status")
            known["status"] = Status(status) if status in Status._value2member_map_ else Marker(status)
        except ValueError:
            raise RecordError(f"{run_dir}: result.json has an unknown status {obj.get('status')!r}") from None
        known["run_dir"] = str(run_dir)  # where it is now, not where it was written (copied trees)
        known.setdefault("record_version", 1)
        return cls(**known, result={k: v for k, v in obj.items() if k not in names})

    def get(self, key: str, default: Any = None) -> Any:
        """A record field, a result field, or a dotted setting key."""
        if key in self.result:
            return self.result[key]
        if key in {f.name for f in fields(self)}:
            value = getattr(self, key)
            return value.value if isinstance(value, Enum) else value
        return self.setting.get(key, default)


def read(run_dir: Path) -> RunRecord | None:
    """The record of ``run_dir``; None where there is none; :class:`RecordError` where it is unreadable."""
    path = Path(run_dir) / FILE
    try:
        text = path.read_text()
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise RecordError(f"{run_dir}: result.json cannot be read ({exc.strerror})") from None
    try:
        return RunRecord.from_json(json.loads(text), Path(run_dir))
    except ValueError:
        raise RecordError(f"{run_dir}: result.json is not valid JSON") from None


def try_read(run_dir: Path) -> RunRecord | None:
    """:func:`read`, with an unreadable record taken as none (for lookups that only want good runs)."""
    try:
        return read(run_dir)
    except RecordError:
        return None


def write(record: RunRecord) -> Path:
    return write_json(record.path / FILE, record.to_json())


def for_run(command: str, cfg: WormoptConf, run_dir: Path, constraint: Constraint | None = None) -> RunRecord:
    """A new record of ``command`` under the composed ``cfg`` in ``run_dir`` (status running)."""
    from wormopt.record import settings

    fields_: dict[str, Any] = {}
    if constraint is not None:
        fields_ = {
            "constraint": constraint.label,
            "budget": constraint.budget,
            "masked": sorted(constraint.masked),
            "n_segments": constraint.n_segments,
        }
    return RunRecord(
        command=command,
        status=Status.running,
        run_dir=str(run_dir),
        seed=cfg.seed,
        config_key=settings.config_key(cfg, command),
        setting_key=settings.setting_key(cfg, command),
        setting=settings.setting(cfg, command),
        **fields_,
    )
