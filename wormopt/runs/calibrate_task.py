"""``wormopt calibrate``: fit model parameters and options to a target's measured velocities, as a run."""

from __future__ import annotations

from pathlib import Path

from wormopt.calibrate import LOG_NAME, calibrate
from wormopt.calibrate import check as check_calibration
from wormopt.config.calibrate import Calibration
from wormopt.config.schema import WormoptConf
from wormopt.errors import ConfigError
from wormopt.record import record as records
from wormopt.record.index import RunIndex
from wormopt.record.life import RunLife
from wormopt.record.record import RunRecord

SHADOWED = ("status", "command", "run_dir")  # the record's own fields


def check(cfg: WormoptConf) -> None:
    """Target, parameters, options and bounds, and a resume target, before a run directory exists."""
    check_calibration(Calibration.from_cfg(cfg))
    if cfg.resume is not None and not (Path(cfg.resume) / LOG_NAME).is_file():
        raise ConfigError(f"resume={cfg.resume}: no {LOG_NAME} there, nothing to resume")


def run(cfg: WormoptConf, run_dir: Path, index: RunIndex | None = None) -> RunRecord:
    """Writes fitted.yaml, residuals.{csv,md,png}, the evaluation log and result.json. Interrupted, it is
    continued by ``wormopt calibrate resume=RUN_DIR`` (the log is replayed: the same answer)."""
    with RunLife(records.for_run("calibrate", cfg, run_dir), index) as life:
        result = calibrate(Calibration.from_cfg(cfg), run_dir)
        return life.finish(**{k: v for k, v in result.items() if k not in SHADOWED})
