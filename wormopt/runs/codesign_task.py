"""``wormopt codesign``: a co-design method (or recovery, with a fixed placement and a failed actuator) as a run.

Writes ``design.yaml`` (the placement and the free keys as a nested config, the same as overrides in a comment),
``points.csv`` (every point asked, with the bill so far) and ``result.json``. Not resumable: a run is minutes.
"""

from __future__ import annotations

from pathlib import Path

from wormopt.codesign.outcome import codesign
from wormopt.config.schema import WormoptConf
from wormopt.record import record as records
from wormopt.record.index import RunIndex
from wormopt.record.life import RunLife
from wormopt.record.record import RunRecord
from wormopt.runs.parts import codesign_job


def check(cfg: WormoptConf) -> None:
    """Bad input is one line before a run directory exists: the job resolves (and validates) without simulating."""
    codesign_job(cfg)


def run(cfg: WormoptConf, run_dir: Path, index: RunIndex | None = None) -> RunRecord:
    job = codesign_job(cfg)  # validated by check before the run directory was made
    with RunLife(records.for_run("codesign", cfg, run_dir, job.design.problem.constraint), index) as life:
        return life.finish(**codesign(job, run_dir))
