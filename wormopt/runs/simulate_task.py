"""``wormopt simulate``: one configuration's steady state, and its trajectory as ``trajectory.mcap``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from wormopt.config.problem import Problem
from wormopt.errors import ConfigError
from wormopt.mcap import McapLog, write_trajectory
from wormopt.model import configuration
from wormopt.runs.files import mcap_header, provenance, write_json
from wormopt.simulator.engine import Simulator


def check(cfg: Any) -> None:
    """Everything simulate needs, validated before a run directory exists."""
    if cfg.config is None:
        raise ConfigError("simulate needs config=..., e.g. config=....XXXXX.. (X active, head first)")
    Problem.from_cfg(cfg).parse_config(cfg.config)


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
