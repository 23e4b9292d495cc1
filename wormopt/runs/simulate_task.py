"""``wormopt simulate``: one configuration's steady state, and its trajectory as ``trajectory.mcap``."""

from __future__ import annotations

from pathlib import Path

from wormopt.config.problem import Problem
from wormopt.config.schema import WormoptConf
from wormopt.errors import ConfigError
from wormopt.mcap import McapLog, write_trajectory
from wormopt.model import configuration
from wormopt.record import record as records
from wormopt.record.files import mcap_header
from wormopt.record.index import RunIndex
from wormopt.record.life import RunLife
from wormopt.simulator.engine import Simulator


def check(cfg: WormoptConf) -> None:
    """Everything simulate needs, validated before a run directory exists."""
    if cfg.config is None:
        raise ConfigError("simulate needs config=..., e.g. config=....XXXXX.. (X active, head first)")
    Problem.from_cfg(cfg).parse_config(cfg.config)


def run(cfg: WormoptConf, run_dir: Path, index: RunIndex | None = None) -> dict:
    problem = Problem.from_cfg(cfg)
    assert cfg.config is not None  # check() said so before the run directory was made
    active = problem.parse_config(cfg.config)
    with RunLife(records.for_run("simulate", cfg, run_dir, problem.constraint), index) as life:
        sim = Simulator(problem.model, problem.constraint.mask_vector())
        traj, steady = sim.trajectory(active)
        with McapLog(run_dir / "trajectory.mcap", **mcap_header(cfg)) as log:
            n_messages = write_trajectory(log, traj, problem.model.dynamics.L0)
        return life.finish(
            config=configuration.format(active),
            pattern=configuration.pattern(active).words(),
            velocity_mps=float(steady.velocity[0]),
            drift=float(steady.drift[0]),
            trajectory="trajectory.mcap",
            trajectory_messages=n_messages,
        ).to_json()
