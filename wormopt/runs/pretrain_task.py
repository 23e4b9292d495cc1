"""``wormopt pretrain``: checks before a run directory exists, and the task (wormopt.design.pretrain)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from wormopt.config import problem_family
from wormopt.config.schema import WormoptConf
from wormopt.errors import ConfigError
from wormopt.record.index import RunIndex
from wormopt.record.record import RunRecord
from wormopt.runs import train_task

if TYPE_CHECKING:
    from stable_baselines3.common.callbacks import BaseCallback

COMMAND = "pretrain"


def check(cfg: WormoptConf) -> None:
    """The family, the pool, the physics of the base model, PPO's settings (as train's) and a resume target."""
    problem_family.from_cfg(cfg)
    if cfg.pretrain.pool < 1:
        raise ConfigError(f"pretrain.pool={cfg.pretrain.pool} must be >= 1")
    if cfg.budget is not None or len(cfg.mask.segments) or len(cfg.env.budgets):
        raise ConfigError("pretrain draws budgets and masks from problems=...: drop budget, mask and env.budgets")
    if cfg.ppo.init_from is not None:
        raise ConfigError("ppo.init_from is not read by pretrain: drop it")
    train_task.check(cfg, COMMAND)


def run(
    cfg: WormoptConf,
    run_dir: Path,
    index: RunIndex | None = None,
    callbacks: Sequence[BaseCallback] = (),
    progress: bool = True,
) -> RunRecord:
    """Pretrain under ``cfg`` in ``run_dir`` (wormopt.design.pretrain); ``callbacks`` join pretraining's own."""
    from wormopt.design.pretrain import pretrain
    from wormopt.runs.parts import pretraining_job

    return pretrain(pretraining_job(cfg, run_dir), callbacks, progress, index)
