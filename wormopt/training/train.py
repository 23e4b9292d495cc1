"""``train(job)``: one MaskablePPO run under a constraint, checked against the oracle.

Reads top to bottom: build the env and the algorithm (or restore a resume point), learn with
callbacks that checkpoint and log, then evaluate the deterministic policy by docs/model.md §4, compare
with the exhaustive oracle, and write ``model.zip``, ``result.json`` and ``training.mcap``.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Sequence

import torch as th
from stable_baselines3.common.callbacks import BaseCallback, CallbackList

from wormopt.config.resolve import Problem
from wormopt.config.schema import PolicyKind, PPOConf, Regularizer
from wormopt.env.factory import make_single_env, make_vec_env
from wormopt.mcap import McapLog, write_trajectory
from wormopt.model import configuration
from wormopt.record.index import RunIndex
from wormopt.record.life import RunLife
from wormopt.record.record import RunRecord, Status
from wormopt.simulator.answer import AnswerKeys, progress_bar
from wormopt.simulator.engine import Simulator
from wormopt.simulator.oracle import OracleTable
from wormopt.training import checkpoint, logs
from wormopt.training.budget import CapReached, EvaluationBudget
from wormopt.training.callbacks import NS_PER_TIMESTEP, McapMetrics, Progress, RegularizerSchedule, ResumePoint
from wormopt.training.job import PPORun, TrainingJob
from wormopt.training.learned import OptimumWatch, Watch
from wormopt.training.multibudget import BudgetsWatch, budget_tables
from wormopt.training.segments import SegmentPolicy
from wormopt.training.torch_setup import prepare_torch
from wormopt.training.two_rate import SharedLayers, TwoRateMaskablePPO, TwoRatePolicy


def segment_layers(p: PPOConf) -> dict[str, int]:
    """The per-segment trunk's size (``ppo.segment_*``), for the segments policy and the family policy alike."""
    return {"channels": p.segment_channels, "kernel": p.segment_kernel, "depth": p.segment_depth}


def policy_setup(p: PPOConf) -> tuple[type[TwoRatePolicy], dict[str, Any]]:
    """The policy class and its architecture keywords: dense layers (``ppo.policy=mlp``) or per-segment
    features (``segments``, :mod:`wormopt.training.segments`)."""
    if p.policy == PolicyKind.segments:
        return SegmentPolicy, {"features_extractor_kwargs": segment_layers(p)}
    return TwoRatePolicy, {
        "features_extractor_class": SharedLayers,
        "features_extractor_kwargs": {"layers": list(p.shared_layers)},
        "net_arch": {"pi": list(p.actor_layers), "vf": list(p.critic_layers)},
    }


def build_algorithm(
    p: PPOConf, seed: int, env: Any, run_dir: Path, setup: tuple[type[TwoRatePolicy], dict[str, Any]] | None = None
) -> TwoRateMaskablePPO:
    """MaskablePPO under the ``ppo`` settings ``p``; ``setup`` (a policy class and its keywords) replaces
    :func:`policy_setup`'s (pretraining's family policy)."""
    policy, architecture = policy_setup(p) if setup is None else setup
    return TwoRateMaskablePPO(
        policy,
        env,
        learning_rate=p.learning_rate,
        n_steps=p.n_steps,
        batch_size=p.batch_size,
        n_epochs=p.n_epochs,
        gamma=p.gamma,
        gae_lambda=p.gae_lambda,
        clip_range=p.clip_range,
        ent_coef=p.ent_coef,
        vf_coef=p.vf_coef,
        max_grad_norm=p.max_grad_norm,
        seed=seed,
        device="cpu",
        tensorboard_log=str(run_dir / "tb"),
        verbose=0,
        policy_kwargs={
            "critic_lr_ratio": p.critic_learning_rate / p.learning_rate,
            "regularizer": Regularizer(p.regularizer).value,
            "activation_fn": th.nn.Tanh,
            **architecture,
        },
    )


def _replay(earlier: list, metrics: McapMetrics, watch: Watch) -> None:
    """On resume, feed the earlier lives' messages up to the resume point to the best-episode tracker and
    the optimum watch (the messages stay in their own segments; ``logs.merge`` joins them at the end)."""
    for topic, _, message in earlier:
        if topic == "/train/episode":
            metrics.track(message)
        elif topic == "/train/eval":
            watch.replay(message)


def _saved(budget: EvaluationBudget, run_dir: Path, life: RunLife, timesteps: int) -> None:
    budget.save(run_dir)
    life.update(timesteps=timesteps)


def answer_key_of(problem: Problem, keys: AnswerKeys, progress: bool) -> OracleTable | None:
    """The oracle table training compares with: the store's, else enumerated (and stored) within the oracle's
    limit, else None (unknown); a bar on a terminal while it enumerates. Not charged to training's evaluations."""
    with progress_bar(f"oracle {problem.constraint.label}", progress) as bar:
        return keys.of(problem.model, problem.constraint, bar)


def regularizer_schedule(p: PPOConf, total: int) -> list[BaseCallback]:
    """The regulariser's weight annealed from ``ppo.ent_coef`` to ``ppo.ent_coef_final`` over ``total`` timesteps
    (none when the final weight is unset)."""
    if p.ent_coef_final is None:
        return []
    return [RegularizerSchedule(p.ent_coef, p.ent_coef_final, total)]


def learn(algorithm: Any, total: int, chain: Sequence[BaseCallback], fresh: bool, bar: Progress) -> Status:
    """PPO on to ``total`` timesteps under the callbacks ``chain``: ``done``, or ``interrupted`` by Ctrl-C or
    SIGTERM (record.life.Preempted) at the last resume point. Reaching ``method.max_evaluations`` ends a run
    as done. ``fresh``: a new run (not resumed), whose timestep count starts at 0."""
    try:
        algorithm.learn(
            max(total - algorithm.num_timesteps, 0),
            callback=CallbackList(list(chain)),
            reset_num_timesteps=fresh,
            tb_log_name="ppo",
        )
    except KeyboardInterrupt:
        return Status.interrupted
    except CapReached:  # the next step would have passed method.max_evaluations: a finished run
        pass
    finally:
        if bar.bar is not None:
            bar.bar.stop()
    return Status.done


def start(run: PPORun, algorithm: Any) -> int | None:
    """Resume from the run directory's checkpoint (its timestep returned), or warm-start from ``ppo.init_from``."""
    if run.resume:
        checkpoint.restore(algorithm, checkpoint.load(run.run_dir))
        return int(algorithm.num_timesteps)
    if run.ppo.init_from is not None:
        checkpoint.warm_start(algorithm, Path(run.ppo.init_from))
    return None


def _label(problem: Problem, budgets: tuple[int, ...]) -> str:
    """The progress bar's name of the run: the constraint, or a multi-budget run's budgets and then its mask."""
    label = problem.constraint.label
    if not budgets:
        return label
    return f"budgets={','.join(map(str, budgets))}" + ("" if label == "full" else f",{label}")


def _finish(
    algorithm: Any, watch: Watch, budget: EvaluationBudget, problem: Problem, run_dir: Path, log: McapLog
) -> dict:
    """A finished run: the model saved, the deterministic policy's final choice and the watch's fields; with one
    configuration also the anytime curve (anytime.csv) and its trajectory in the training log."""
    algorithm.save(run_dir / "model.zip")
    watch.check(algorithm.num_timesteps)
    fields = watch.result()
    if watch.anytime:
        budget.observe(algorithm.num_timesteps)
        budget.write_csv(run_dir)
        active = configuration.parse(fields["config"], problem.model.n)
        traj, _ = Simulator(problem.model, problem.constraint.mask_vector()).trajectory(active)
        L0 = problem.model.dynamics.L0
        write_trajectory(log, traj, L0, offset_ns=algorithm.num_timesteps * NS_PER_TIMESTEP)
    return fields


def train(
    job: TrainingJob,
    callbacks: Sequence[BaseCallback] = (),
    progress: bool = True,
    index: RunIndex | None = None,
) -> RunRecord:
    """Train ``job`` in its run directory; returns (and writes) the record. ``job.resume`` continues from the
    run directory's checkpoint. Ctrl-C or SIGTERM leave a checkpoint and ``status: interrupted``; a killed
    run leaves ``status: running`` with no live owner, resumed the same way. With ``env.budgets`` (one policy
    across budgets) the record holds ``budgets``, ``per_budget`` and ``budgets_at_optimum``
    (:mod:`wormopt.training.multibudget`) instead of one learned configuration, and no trajectory is logged.
    ``evaluations``: distinct configurations training simulated for rewards (placement), across lives."""
    run_dir, problem, budgets = job.run_dir, job.problem, job.env.budgets  # budgets: () unless env.budgets
    prepare_torch(job.ppo.torch_threads)
    began = time.perf_counter()
    with RunLife(job.record, index) as life:
        # the answer key (per budget for a multi-budget run), from the store; None where over oracle.limit
        tables = budget_tables(problem, budgets, job.answer_keys, progress) if budgets else {}
        table = None if budgets else answer_key_of(problem, job.answer_keys, progress)
        env = make_vec_env(job.env, problem)
        algorithm = build_algorithm(job.ppo, job.seed, env, run_dir)
        resume_at = start(job, algorithm)
        total = job.ppo.total_timesteps
        life.update(env=job.env.kind.value, timesteps=algorithm.num_timesteps, total_timesteps=total)
        if resume_at is None:
            logs.clear(run_dir)
        earlier = [] if resume_at is None else logs.earlier_messages(run_dir, resume_at)
        with McapLog(logs.segment_path(run_dir, resume_at), **job.log_header) as log:
            metrics = McapMetrics(log)
            watch: Watch = (
                BudgetsWatch(job.env.objective, problem, tables, log)
                if budgets
                else OptimumWatch(make_single_env(job.env, problem), problem, table, job.env.objective, log)
            )
            _replay(earlier, metrics, watch)
            # a multi-budget run has no single answer to draw an anytime curve from: its budget only counts
            anytime = watch if watch.anytime else None
            resumed_from = None if resume_at is None else run_dir
            budget = EvaluationBudget.for_training(job.env, job.max_evaluations, problem, env, anytime, resumed_from)
            bar = Progress(metrics, total, _label(problem, budgets))
            resume_point = ResumePoint(
                run_dir, before_save=log.flush, on_saved=lambda ts: _saved(budget, run_dir, life, ts)
            )
            # the resume point after the messages it must cover (the update and evaluation logged at its timestep)
            chain = [metrics, watch, budget, resume_point, *regularizer_schedule(job.ppo, total)]
            status = learn(algorithm, total, [*chain, *([bar] if progress else []), *callbacks], resume_at is None, bar)
            # an interrupted run continues from its last resume point, so that is its timestep count
            timesteps = algorithm.num_timesteps if status is Status.done else resume_point.saved_at
            best = metrics.best and {"return": metrics.best[0], "configuration": metrics.best[1]}
            result: dict = {"timesteps": int(timesteps), "total_timesteps": total, "best_episode": best}
            result.update(budget.fields(at_resume_point=status is not Status.done))
            if status is Status.done:
                result.update(_finish(algorithm, watch, budget, problem, run_dir, log))
        if status is Status.done:
            logs.merge(run_dir)
        result["wall_s"] = time.perf_counter() - began
        return life.finish(status, **result)
