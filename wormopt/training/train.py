"""``train(cfg, run_dir)``: one MaskablePPO run under a constraint, checked against the oracle.

Reads top to bottom: build the env and the algorithm (or restore a resume point), learn with
callbacks that checkpoint and log, then evaluate the deterministic policy by MODEL.md 4, compare
with the exhaustive oracle, and write ``model.zip``, ``result.json`` and ``training.mcap``.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Sequence

import torch as th
from stable_baselines3.common.callbacks import BaseCallback, CallbackList

from wormopt.config.problem import Problem
from wormopt.config.schema import Regularizer
from wormopt.env.factory import env_kind, make_single_env, make_vec_env
from wormopt.mcap import McapLog, read_messages, write_trajectory
from wormopt.model import configuration
from wormopt.runs.files import mcap_header, provenance, write_json
from wormopt.runs.index import config_key
from wormopt.simulator import oracle
from wormopt.simulator.engine import Simulator
from wormopt.training import checkpoint
from wormopt.training.callbacks import NS_PER_TIMESTEP, McapMetrics, Progress, RegularizerSchedule, ResumePoint
from wormopt.training.evaluate import OptimumWatch, gap
from wormopt.training.policy import SharedLayers, TwoRateMaskablePPO, TwoRatePolicy


def build_algorithm(cfg: Any, env: Any, run_dir: Path) -> TwoRateMaskablePPO:
    p = cfg.ppo
    return TwoRateMaskablePPO(
        TwoRatePolicy,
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
        seed=cfg.seed,
        device="cpu",
        tensorboard_log=str(run_dir / "tb"),
        verbose=0,
        policy_kwargs={
            "critic_lr_ratio": p.critic_learning_rate / p.learning_rate,
            "regularizer": Regularizer(p.regularizer).value,
            "features_extractor_class": SharedLayers,
            "features_extractor_kwargs": {"layers": list(p.shared_layers)},
            "net_arch": {"pi": list(p.actor_layers), "vf": list(p.critic_layers)},
            "activation_fn": th.nn.Tanh,
        },
    )


def _carry_over(old: Path, metrics: McapMetrics, watch: OptimumWatch, up_to: int) -> None:
    """On resume, copy the earlier training messages up to the resume point into the new log."""
    for topic, ns, message in read_messages(old):
        if ns > up_to * NS_PER_TIMESTEP or not topic.startswith("/train/"):
            continue
        if topic == "/train/episode":
            metrics.episode(ns, message)
        else:
            metrics.log.write(topic, ns, message)
        if topic == "/train/eval":
            watch.last_checked, watch.last_config = message["timesteps"], message["configuration"]
            if message["reached_optimum"] and watch.first_reached is None:
                watch.first_reached = message["timesteps"]


def evaluate(problem: Problem, learned: str, table: Any) -> dict:
    """The learned configuration, its velocity by MODEL.md 4, the oracle optimum and the gap. The
    velocity is the oracle table's: the same steady-state simulation, already run for every allowed
    configuration (a test holds it equal to a fresh one)."""
    active = configuration.parse(learned, problem.model.n)
    velocity = table.velocities()[learned]
    best_config, best_velocity = table.optimum()
    return {
        "config": learned,
        "pattern": configuration.pattern(active).words(),
        "velocity_mps": velocity,
        "oracle_config": best_config,
        "oracle_velocity_mps": best_velocity,
        **gap(velocity, best_velocity),
    }


def train(cfg: Any, run_dir: Path, callbacks: Sequence[BaseCallback] = (), progress: bool = True) -> dict:
    """Train under ``cfg`` in ``run_dir``; returns (and writes) the result. ``cfg.resume`` continues
    from the run directory's checkpoint. Ctrl-C leaves a checkpoint and ``status: interrupted``."""
    run_dir = Path(run_dir)
    problem = Problem.from_cfg(cfg)
    th.set_num_threads(cfg.ppo.torch_threads)
    start = time.perf_counter()
    table = oracle.enumerate_velocities(problem.model, problem.constraint)  # the answer key
    env = make_vec_env(cfg, problem)
    algorithm = build_algorithm(cfg, env, run_dir)
    resumed = cfg.resume is not None
    if resumed:
        checkpoint.restore(algorithm, checkpoint.load(run_dir))
    base = {
        "command": "train",
        "constraint": problem.constraint.label,
        "env": env_kind(cfg),
        "seed": cfg.seed,
        "budget": cfg.budget,
        "masked": sorted(problem.constraint.masked),
        "config_key": config_key(cfg),
        "setting_key": config_key(cfg, without=("seed", "budget", "mask", "env")),
        "run_dir": str(run_dir),
        **provenance(),
    }
    write_json(run_dir / "result.json", {**base, "status": "running", "timesteps": algorithm.num_timesteps})
    old_log = run_dir / "training.mcap"
    if resumed and not old_log.exists() and (run_dir / "training.mcap.part").exists():
        from wormopt.mcap import recover

        recover(run_dir / "training.mcap.part", old_log)
    total = cfg.ppo.total_timesteps
    status = "done"
    with McapLog(run_dir / "training.mcap.new" if resumed else old_log, **mcap_header(cfg)) as log:
        metrics = McapMetrics(log)
        watch = OptimumWatch(make_single_env(cfg, problem), table.velocities(), table.optimum()[1], log)
        if resumed and old_log.exists():
            _carry_over(old_log, metrics, watch, algorithm.num_timesteps)
        bar = Progress(metrics, total, problem.constraint.label)
        schedule = (
            []
            if cfg.ppo.ent_coef_final is None
            else [RegularizerSchedule(cfg.ppo.ent_coef, cfg.ppo.ent_coef_final, total)]
        )
        resume_point = ResumePoint(run_dir)
        chain = [resume_point, metrics, watch, *schedule, *([bar] if progress else []), *callbacks]
        try:
            algorithm.learn(
                max(total - algorithm.num_timesteps, 0),
                callback=CallbackList(chain),
                reset_num_timesteps=not resumed,
                tb_log_name="ppo",
            )
        except KeyboardInterrupt:
            status = "interrupted"
        finally:
            if bar.bar is not None:
                bar.bar.stop()
        # an interrupted run continues from its last resume point, so that is its timestep count
        timesteps = algorithm.num_timesteps if status == "done" else resume_point.saved_at
        result = {
            **base,
            "status": status,
            "timesteps": int(timesteps),
            "total_timesteps": total,
            "best_episode": metrics.best and {"return": metrics.best[0], "configuration": metrics.best[1]},
        }
        if status == "done":
            algorithm.save(run_dir / "model.zip")
            watch.check(algorithm.num_timesteps)  # the deterministic policy's final choice
            result.update(evaluate(problem, watch.last_config, table), timesteps_to_optimum=watch.first_reached)
            active = configuration.parse(result["config"], problem.model.n)
            traj, _ = Simulator(problem.model, problem.constraint.mask_vector()).trajectory(active)
            write_trajectory(log, traj, problem.model.dynamics.L0, offset_ns=algorithm.num_timesteps * NS_PER_TIMESTEP)
    if resumed:
        (run_dir / "training.mcap.new").replace(old_log)
    result["wall_s"] = time.perf_counter() - start
    write_json(run_dir / "result.json", result)
    return result
