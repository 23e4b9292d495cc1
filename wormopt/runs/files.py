"""Run-directory files: atomic writes and provenance (package versions, git commit)."""

from __future__ import annotations

import json
import os
import subprocess
import tempfile
import threading
from functools import lru_cache
from importlib import metadata
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

PACKAGES = (
    "wormopt",
    "numpy",
    "scipy",
    "numba",
    "hydra-core",
    "omegaconf",
    "gymnasium",
    "stable-baselines3",
    "sb3-contrib",
    "torch",
    "pandas",
    "mcap",
)
REPO = Path(__file__).resolve().parents[2]


def write_atomic(path: Path, data: str | bytes) -> Path:
    """Write via a temporary file in the same folder and ``os.replace``: readers never see half a file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_json(path: Path, obj: Any) -> Path:
    return write_atomic(path, json.dumps(obj, indent=2, allow_nan=False) + "\n")


@lru_cache(maxsize=1)
def versions() -> dict[str, str]:
    out = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


@lru_cache(maxsize=1)
def git_commit() -> str:
    """HEAD of the source checkout, with ``-dirty`` if it has uncommitted changes; ``unknown`` outside git."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True, timeout=5)
        if head.returncode != 0:
            return "unknown"
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.strip()
        return head.stdout.strip() + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def provenance() -> dict[str, Any]:
    return {"versions": versions(), "git_commit": git_commit()}


def start_provenance() -> None:
    """Ask git in the background (about 0.1 s of subprocesses) so that ``provenance()`` is ready when
    a run writes its result; the answer is cached either way."""
    threading.Thread(target=git_commit, daemon=True).start()


def mcap_header(cfg: Any) -> dict:
    """Metadata and attachments every MCAP file of a run carries."""
    prov = provenance()
    meta = {f"version.{k}": v for k, v in prov["versions"].items()}
    meta["git_commit"] = prov["git_commit"]
    flat = OmegaConf.to_container(cfg, resolve=True)
    meta.update({f"param.{k}": str(v) for k, v in _flatten(flat).items()})
    return {"metadata": meta, "attachments": {"config.yaml": OmegaConf.to_yaml(cfg)}}


def _flatten(tree: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out
