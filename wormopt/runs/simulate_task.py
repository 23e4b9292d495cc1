"""``wormopt simulate``: one configuration's steady state, and its trajectory as ``trajectory.mcap``."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from wormopt.config.resolve import Problem
from wormopt.config.schema import WormoptConf
from wormopt.errors import ConfigError
from wormopt.mcap import McapLog, write_trajectory
from wormopt.model import configuration
from wormopt.record import record as records
from wormopt.record.files import mcap_header
from wormopt.record.index import RunIndex
from wormopt.record.life import RunLife
from wormopt.record.record import RunRecord
from wormopt.simulator.engine import Simulator, SteadyState
from wormopt.viz import AnimationError, animate, kymograph


def energy(steady: SteadyState, i: int = 0) -> dict[str, Any]:
    """docs/model.md §9 of configuration ``i``: P+ and |P| [W], dissipation [W], cost of transport (None where the
    worm does not advance: JSON has no NaN)."""
    cot = float(steady.cost_of_transport[i])
    return {
        "power_w": float(steady.power_w[i]),
        "abs_power_w": float(steady.abs_power_w[i]),
        "dissipation_w": float(steady.dissipation_w[i]),
        "cost_of_transport": cot if math.isfinite(cot) else None,
    }


def check(cfg: WormoptConf) -> None:
    """Everything simulate needs, validated before a run directory exists."""
    if cfg.config is None:
        raise ConfigError("simulate needs config=..., e.g. config=....XXXXX.. (X active, head first)")
    Problem.from_cfg(cfg).parse_config(cfg.config)


def run(cfg: WormoptConf, run_dir: Path, index: RunIndex | None = None) -> RunRecord:
    """Writes ``trajectory.mcap``, ``kymograph.png``, ``trajectory.mp4`` and ``trajectory.gif`` (unless
    ``animation=false``) and ``result.json``. An animation that cannot be written is a warning in the record;
    the rest of the run stands."""
    problem = Problem.from_cfg(cfg)
    assert cfg.config is not None  # check() said so before the run directory was made
    active = problem.parse_config(cfg.config)
    with RunLife(records.for_run("simulate", cfg, run_dir, problem.constraint), index) as life:
        sim = Simulator(problem.model, problem.constraint.mask_vector())
        traj, steady = sim.trajectory(active)
        L0 = problem.model.dynamics.L0
        with McapLog(run_dir / "trajectory.mcap", **mcap_header(cfg)) as log:
            n_messages = write_trajectory(log, traj, L0)
        pictures = [kymograph(traj, L0, run_dir / "kymograph.png", masked=sim.masked)]
        warnings = []
        if cfg.animation:
            try:
                pictures += animate(traj, L0, run_dir / "trajectory.mp4", run_dir / "trajectory.gif", masked=sim.masked)
            except AnimationError as err:
                pictures += err.written
                warnings.append(f"animation not written: {err}")
        return life.finish(
            config=configuration.format(active),
            pattern=configuration.pattern(active).words(),
            velocity_mps=float(steady.velocity[0]),
            drift=float(steady.drift[0]),
            **energy(steady),
            trajectory="trajectory.mcap",
            trajectory_messages=n_messages,
            pictures=[p.name for p in pictures],
            warnings=warnings,
        )
