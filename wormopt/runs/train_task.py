"""``wormopt train``: checks before a run directory exists, resume overrides, and the task itself."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from omegaconf import OmegaConf

from wormopt import yamlfile
from wormopt.config.resolve import EnvSpec, Problem
from wormopt.config.schema import EnvKind, PolicyKind, WormoptConf, check_ppo
from wormopt.errors import ConfigError
from wormopt.model.objective import ObjectiveName
from wormopt.record import settings
from wormopt.record.index import RunIndex
from wormopt.record.life import is_alive
from wormopt.record.record import RunRecord, Status, read

if TYPE_CHECKING:
    from stable_baselines3.common.callbacks import BaseCallback

# what a resumed run may change: the rest fixes the problem, the model or the algorithm
RESUME_MAY_CHANGE = ("ppo.total_timesteps",)


def check(cfg: WormoptConf, command: str = "train") -> None:
    """Validate physics, constraint, env and PPO settings, and a resume target (a run of ``command``)."""
    from wormopt.config import enumeration
    from wormopt.env.placement import check_budgets

    problem = Problem.from_cfg(cfg)
    enumeration.from_cfg(cfg)
    spec = EnvSpec.from_cfg(cfg)  # the kind against the budget, the env's ranges, the objective
    check_budgets(spec.kind, problem.constraint, spec.budgets)
    if cfg.reward.objective == ObjectiveName.fault_tolerant:  # the envs score one configuration per episode
        raise ConfigError(
            "reward.objective=fault_tolerant is not a training reward: use wormopt oracle, search or codesign with it"
        )
    check_ppo(cfg.ppo)
    p = cfg.ppo
    if not cfg.env.vectorized:  # the DummyVecEnv path exists to hold the batched env to single envs (tests)
        raise ConfigError("env.vectorized=false cannot train: resume points need the batched env's state; use true")
    rollout = p.n_steps * cfg.env.n_envs
    if rollout < 2 or p.batch_size < 2:
        raise ConfigError("ppo.n_steps x env.n_envs and ppo.batch_size must be at least 2")
    if rollout % p.batch_size:
        raise ConfigError(
            f"ppo.batch_size={p.batch_size} does not divide the rollout of ppo.n_steps x env.n_envs = "
            f"{p.n_steps} x {cfg.env.n_envs} = {rollout}: choose a divisor, e.g. {_divisor_near(rollout, p.batch_size)}"
        )
    _check_policy(cfg, spec)
    if cfg.resume is not None:
        _check_resumable(Path(cfg.resume), cfg, command)


def _check_policy(cfg: WormoptConf, spec: EnvSpec) -> None:
    p = cfg.ppo
    if p.policy == PolicyKind.segments and spec.kind != EnvKind.placement:
        raise ConfigError("ppo.policy=segments scores segments to pick: it needs the placement env (a budget)")
    if p.init_from is not None:
        if cfg.resume is not None:
            raise ConfigError("ppo.init_from and resume: a resumed run keeps its own weights; drop ppo.init_from")
        from wormopt.training.checkpoint import policy_file

        policy_file(Path(p.init_from))


def _divisor_near(n: int, want: int) -> int:
    return min((d for d in range(2, n + 1) if n % d == 0), key=lambda d: abs(d - want))


def _check_resumable(run_dir: Path, cfg: WormoptConf, command: str = "train") -> None:
    from wormopt.training.checkpoint import FILE

    if not (run_dir / FILE).is_file():
        raise ConfigError(f"resume={run_dir}: no {FILE} there, nothing to resume")
    record = read(run_dir)
    if record is not None and record.status is Status.done:
        raise ConfigError(f"resume={run_dir}: that run is already done")
    if is_alive(run_dir):
        raise ConfigError(f"resume={run_dir}: the run is still running in another process")
    saved = settings.configuration(OmegaConf.load(run_dir / ".hydra" / "config.yaml"), command)
    now = settings.configuration(cfg, command)
    for key in settings.changed_keys(saved, now):  # a key newer than the run counts as its default
        if key in RESUME_MAY_CHANGE:
            continue
        raise ConfigError(
            f"resume={run_dir}: {key}={now.get(key)} would change the run (it has {key}={saved.get(key)}); "
            f"a resumed run may only change {', '.join(RESUME_MAY_CHANGE)}"
        )
    done = (record.result.get("timesteps") if record else None) or 0
    if cfg.ppo.total_timesteps < done:
        raise ConfigError(
            f"resume={run_dir}: ppo.total_timesteps={cfg.ppo.total_timesteps} is below the {done} timesteps "
            "the run has already trained"
        )


def resume_overrides(overrides: Sequence[str]) -> list[str]:
    """``resume=DIR [extra]`` -> the run's own overrides, then the extra ones, in its own directory."""
    target = next((o.split("=", 1)[1] for o in overrides if o.startswith("resume=")), None)
    if target is None:
        return list(overrides)
    saved_file = Path(target) / ".hydra" / "overrides.yaml"
    if not saved_file.is_file():
        raise ConfigError(f"resume={target}: not a wormopt run directory (no .hydra/overrides.yaml)")
    saved = [
        o for o in yamlfile.load(saved_file.read_text()) or [] if not o.startswith(("resume=", "hydra.", "hydra/"))
    ]
    extra = [o for o in overrides if not o.startswith("resume=")]
    return [*saved, *extra, f"resume={target}", f"hydra.run.dir={target}"]


def run(
    cfg: WormoptConf,
    run_dir: Path,
    index: RunIndex | None = None,
    callbacks: Sequence[BaseCallback] = (),
    progress: bool = True,
) -> RunRecord:
    """Train under ``cfg`` in ``run_dir`` (wormopt.training.train); ``callbacks`` join training's own."""
    from wormopt.runs.parts import training_job
    from wormopt.training.train import train

    return train(training_job(cfg, run_dir), callbacks, progress, index)
