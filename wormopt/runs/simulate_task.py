"""``wormopt simulate``: one configuration's steady state, and its trajectory as ``trajectory.mcap``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from wormopt.config.problem import Problem
from wormopt.errors import ConfigError
from wormopt.model import configuration
from wormopt.runs.files import provenance, write_json
from wormopt.runs.mcap_log import McapLog, write_trajectory
from wormopt.simulator.engine import Simulator


def check(cfg: Any) -> None:
    """Everything simulate needs, validated before a run directory exists."""
    if cfg.config is None:
        raise ConfigError("simulate needs config=..., e.g. config=....XXXXX.. (X active, head first)")
    Problem.from_cfg(cfg).parse_config(cfg.config)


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


def run(cfg: Any, run_dir: Path) -> dict:
    problem = Problem.from_cfg(cfg)
    active = problem.parse_config(cfg.config)
    sim = Simulator(problem.model, problem.constraint.mask_vector())
    traj, steady = sim.trajectory(active)
    with McapLog(run_dir / "trajectory.mcap", **mcap_header(cfg)) as log:
        n_messages = write_trajectory(log, traj, problem.model.dynamics.L0)
    pattern = configuration.pattern(active)
    result = {
        "status": "done",
        "command": "simulate",
        "constraint": problem.constraint.label,
        "config": configuration.format(active),
        "pattern": pattern.words(),
        "velocity_mps": float(steady.velocity[0]),
        "drift": float(steady.drift[0]),
        "trajectory": "trajectory.mcap",
        "trajectory_messages": n_messages,
        **provenance(),
    }
    write_json(run_dir / "result.json", result)
    return result
