"""``pretrain(job)``: one family policy trained on a pool of problems drawn from ``problems`` (docs/design.md).

A run like ``wormopt train``'s, on its machinery: the same MaskablePPO, resume points (the pool's caches are
part of the env's state, so a resumed run's rewards and costs continue exactly), the MCAP training log across
lives, SIGTERM as an interrupt. Its cost is counted as every method's: distinct configurations simulated,
summed over the problems it met (each problem's full activation included), and the gait cycles behind them.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from wormopt.config import problem_family
from wormopt.config.problem_family import PretrainReward, ProblemFamilyConf
from wormopt.config.schema import PPOConf
from wormopt.design.policy import FamilyPolicy
from wormopt.env.family import FEATURES, FamilyCore, Task
from wormopt.env.vec import BatchedVecEnv, EpisodeMonitor
from wormopt.mcap import McapLog
from wormopt.model.params import WormModel
from wormopt.record.files import write_json
from wormopt.record.index import RunIndex
from wormopt.record.life import RunLife
from wormopt.record.record import RunRecord, Status
from wormopt.training import checkpoint, logs
from wormopt.training.callbacks import McapMetrics, Progress, ResumePoint
from wormopt.training.job import PPORun
from wormopt.training.torch_setup import prepare_torch
from wormopt.training.train import build_algorithm, learn, regularizer_schedule, segment_layers

COUNTS = "pretrain.json"  # cost and wall time at the last resume point
POLICY = "model.zip"


@dataclass(frozen=True)
class PretrainingJob(PPORun):
    """A family policy's pretraining: ``pool`` problems drawn from ``family``, posed on ``base`` (its sim)."""

    family: ProblemFamilyConf
    pool: int  # pretrain.pool
    base: WormModel
    reward: PretrainReward  # pretrain.reward


def pool(job: PretrainingJob) -> list[Task]:
    """The training problems: ``pretrain.pool`` draws from the family (seeded by the run's seed), posed on the base
    model."""
    problems = problem_family.sample_many(job.family, job.pool, job.seed)
    return [Task.of(p, job.base) for p in problems]


def make_env(job: PretrainingJob) -> EpisodeMonitor:
    n_max = int(job.family.n_segments[1])
    core = FamilyCore(pool(job), job.env.n_envs, n_max, job.env.exploring_starts, job.seed, job.reward)
    return EpisodeMonitor(BatchedVecEnv(core))


def policy_setup(p: PPOConf) -> tuple[type[FamilyPolicy], dict]:
    return FamilyPolicy, {"features_extractor_kwargs": segment_layers(p)}


def pretrain(
    job: PretrainingJob,
    callbacks: Sequence[BaseCallback] = (),
    progress: bool = True,
    index: RunIndex | None = None,
) -> RunRecord:
    """Pretrain ``job`` in its run directory; returns (and writes) the record. ``job.resume`` continues from the
    directory's checkpoint; Ctrl-C or SIGTERM leave ``status: interrupted``, a killed run ``running`` with no owner."""
    run_dir, conf = job.run_dir, job.family
    prepare_torch(job.ppo.torch_threads)
    start = time.perf_counter()
    with RunLife(job.record, index) as life:
        env = make_env(job)
        core: FamilyCore = env.venv.core  # type: ignore[assignment]
        algorithm = build_algorithm(job.ppo, job.seed, env, run_dir, policy_setup(job.ppo))
        resume_at, wall_before = None, 0.0
        if job.resume:
            checkpoint.restore(algorithm, checkpoint.load(run_dir))
            resume_at = algorithm.num_timesteps
            counts = run_dir / COUNTS
            wall_before = json.loads(counts.read_text())["wall_s"] if counts.is_file() else 0.0
        total = job.ppo.total_timesteps
        life.update(family=conf.name, pool=job.pool, timesteps=algorithm.num_timesteps, total_timesteps=total)
        if resume_at is None:
            logs.clear(run_dir)
        earlier = [] if resume_at is None else logs.earlier_messages(run_dir, resume_at)

        def costs() -> dict:
            return {
                "evaluations": core.evaluations,
                "cycles": core.cycles,
                "problems_met": core.problems_met,
                "wall_s": wall_before + time.perf_counter() - start,
            }

        saved = costs()

        def on_saved(timesteps: int) -> None:
            saved.update(costs())
            write_json(run_dir / COUNTS, {"timesteps": timesteps, **saved})
            life.update(timesteps=timesteps, **saved)

        with McapLog(logs.segment_path(run_dir, resume_at), **job.log_header) as log:
            metrics = McapMetrics(log)
            for topic, _, message in earlier:
                if topic == "/train/episode":
                    metrics.track(message)
            bar = Progress(metrics, total, f"pretrain problems={conf.name}")
            schedule = regularizer_schedule(job.ppo, total)
            resume_point = ResumePoint(run_dir, before_save=log.flush, on_saved=on_saved)
            chain = [metrics, resume_point, *schedule, *([bar] if progress else []), *callbacks]
            status = learn(algorithm, total, chain, resume_at is None, bar)
            timesteps = algorithm.num_timesteps if status is Status.done else resume_point.saved_at
            if status is Status.done:
                algorithm.save(run_dir / POLICY)
                saved.update(costs())
        if status is Status.done:
            logs.merge(run_dir)
        best = metrics.best and {"return": metrics.best[0], "configuration": metrics.best[1]}
        result = {
            "family": conf.name,
            "pool": job.pool,
            "n_max": core.n_max,
            "features": list(FEATURES),
            "timesteps": int(timesteps),
            "total_timesteps": total,
            "best_episode": best,
            "mean_return_last": _mean_return(algorithm),
            **{k: v for k, v in saved.items() if k != "wall_s"},
            "policy": POLICY if status is Status.done else None,
        }
        result["wall_s"] = saved["wall_s"] if status is not Status.done else wall_before + time.perf_counter() - start
        return life.finish(status, **result)


def _mean_return(algorithm: object) -> float | None:
    """Mean return (v over the problem's scale) of SB3's last 100 episodes, None before any."""
    buffer = getattr(algorithm, "ep_info_buffer", None)
    return float(np.mean([e["r"] for e in buffer])) if buffer else None
