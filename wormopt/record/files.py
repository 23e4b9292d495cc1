"""Run files written atomically (:mod:`wormopt.atomic`, re-exported here for the run layers), JSON records, and
provenance (package versions, git commit, host)."""

from __future__ import annotations

import json
import socket
import subprocess
import threading
from functools import lru_cache
from importlib import metadata
from pathlib import Path
from typing import Any

from wormopt.atomic import write_atomic
from wormopt.config.schema import WormoptConf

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
SOURCE = Path(__file__).resolve().parents[2]  # the checkout, for an editable install; site-packages for a wheel


def write_json(path: Path, obj: Any) -> Path:
    """``obj`` as indented JSON, atomically; NaN is an error (JSON has none)."""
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
    if not (SOURCE / ".git").exists():
        return "unknown"
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=SOURCE, capture_output=True, text=True, timeout=5)
        if head.returncode != 0:
            return "unknown"
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=SOURCE,
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.strip()
        return head.stdout.strip() + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def provenance() -> dict[str, Any]:
    return {"versions": versions(), "git_commit": git_commit(), "host": socket.gethostname()}


def start_provenance() -> None:
    """Ask git in the background (about 0.1 s of subprocesses) so that ``provenance()`` is ready when
    a run writes its record; the answer is cached either way."""
    threading.Thread(target=git_commit, daemon=True).start()


def mcap_header(cfg: WormoptConf) -> dict[str, Any]:
    """Metadata and attachments every MCAP file of a run carries: versions, commit, every parameter, the config."""
    from omegaconf import OmegaConf

    from wormopt.record.settings import flatten

    prov = provenance()
    meta = {f"version.{k}": v for k, v in prov["versions"].items()}
    meta["git_commit"] = prov["git_commit"]
    tree = OmegaConf.to_container(cfg, resolve=True)
    assert isinstance(tree, dict)
    meta.update({f"param.{k}": str(v) for k, v in flatten({str(k): v for k, v in tree.items()}).items()})
    return {"metadata": meta, "attachments": {"config.yaml": OmegaConf.to_yaml(cfg)}}
