"""What a PPO run is handed by its task: the typed parts of the composed config, resolved once at the task's entry
(``wormopt.runs.parts``), so that nothing below the task layer reads the composed config."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wormopt.config.resolve import EnvSpec, Problem
from wormopt.config.schema import PPOConf
from wormopt.record.record import RunRecord
from wormopt.simulator.answer import AnswerKeys


@dataclass(frozen=True)
class PPORun:
    """A PPO run of either kind (training, pretraining): its settings, its env, and its place."""

    ppo: PPOConf
    env: EnvSpec
    record: RunRecord  # the new record (status running): command, seed, setting; its run directory
    log_header: dict[str, Any]  # the metadata and attachments of every MCAP file (record.files.mcap_header)
    resume: bool  # continue from the run directory's checkpoint

    @property
    def run_dir(self) -> Path:
        return self.record.path

    @property
    def seed(self) -> int:
        return self.env.seed


@dataclass(frozen=True)
class TrainingJob(PPORun):
    """One MaskablePPO run on one problem, checked against its answer key."""

    problem: Problem
    max_evaluations: int  # method.max_evaluations: distinct configurations simulated for rewards
    answer_keys: AnswerKeys
