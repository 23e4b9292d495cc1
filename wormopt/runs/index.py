"""Find earlier runs: a run's configuration key, and done runs with the same key."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any, Iterable

from omegaconf import OmegaConf

IGNORED_KEYS = ("force", "resume")  # they say how to run, not what


def config_key(cfg: Any, without: Iterable[str] = ()) -> str:
    """Hash of the composed configuration without Hydra's node, :data:`IGNORED_KEYS` and ``without``
    (top-level keys); ``without=("seed", "budget", "mask")`` names the setting shared across a study."""
    tree = OmegaConf.to_container(cfg, resolve=True)
    for key in ("hydra", *IGNORED_KEYS, *without):
        tree.pop(key, None)
    return hashlib.sha256(json.dumps(tree, sort_keys=True).encode()).hexdigest()[:16]


def read_result(run_dir: Path) -> dict | None:
    """A run's ``result.json``, or None if it is missing or unreadable."""
    try:
        return json.loads((Path(run_dir) / "result.json").read_text())
    except (OSError, ValueError):
        return None


def find_run(key: str, roots: Iterable[Path], status: str = "done", command: str = "train") -> Path | None:
    """A run directory under ``roots`` whose ``command`` run has ``status`` and configuration ``key``."""
    for root in roots:
        if not Path(root).is_dir():
            continue
        for path in sorted(Path(root).rglob("result.json")):
            result = read_result(path.parent)
            if result and (result.get("command"), result.get("status"), result.get("config_key")) == (
                command,
                status,
                key,
            ):
                return path.parent
    return None
