"""``wormopt train``: checks before a run directory exists, resume overrides, and the task itself."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Sequence

import yaml

from wormopt.config.problem import Problem
from wormopt.errors import ConfigError


def check(cfg: Any) -> None:
    """Validate physics, constraint, env and PPO settings, and a resume target."""
    from wormopt.env.factory import check_env_cfg

    Problem.from_cfg(cfg)
    check_env_cfg(cfg)
    p = cfg.ppo
    for key in (
        "learning_rate",
        "critic_learning_rate",
        "total_timesteps",
        "n_steps",
        "batch_size",
        "n_epochs",
        "torch_threads",
    ):
        if p[key] <= 0:
            raise ConfigError(f"ppo.{key}={p[key]} must be > 0")
    if not (0 < p.gamma <= 1 and 0 <= p.gae_lambda <= 1 and p.clip_range > 0):
        raise ConfigError("ppo.gamma must be in (0, 1], ppo.gae_lambda in [0, 1], ppo.clip_range > 0")
    if p.n_steps * cfg.env.n_envs < 2 or p.batch_size < 2:
        raise ConfigError("ppo.n_steps x env.n_envs and ppo.batch_size must be at least 2")
    if cfg.resume is not None:
        _check_resumable(Path(cfg.resume), cfg)


def _check_resumable(run_dir: Path, cfg: Any) -> None:
    from wormopt.training.checkpoint import FILE

    if not (run_dir / FILE).is_file():
        raise ConfigError(f"resume={run_dir}: no {FILE} there, nothing to resume")
    result = run_dir / "result.json"
    if result.is_file() and json.loads(result.read_text()).get("status") == "done":
        raise ConfigError(f"resume={run_dir}: that run is already done")
    if not cfg.env.vectorized:
        raise ConfigError("resume needs env.vectorized=true (the batched env saves its state)")


def resume_overrides(overrides: Sequence[str]) -> list[str]:
    """``resume=DIR [extra]`` -> the run's own overrides, then the extra ones, in its own directory."""
    target = next((o.split("=", 1)[1] for o in overrides if o.startswith("resume=")), None)
    if target is None:
        return list(overrides)
    saved_file = Path(target) / ".hydra" / "overrides.yaml"
    if not saved_file.is_file():
        raise ConfigError(f"resume={target}: not a wormopt run directory (no .hydra/overrides.yaml)")
    saved = [
        o for o in yaml.safe_load(saved_file.read_text()) or [] if not o.startswith(("resume=", "hydra.", "hydra/"))
    ]
    extra = [o for o in overrides if not o.startswith("resume=")]
    return [*saved, *extra, f"resume={target}", f"hydra.run.dir={target}"]


def run(cfg: Any, run_dir: Path) -> dict:
    from wormopt.training.train import train

    return train(cfg, run_dir)
