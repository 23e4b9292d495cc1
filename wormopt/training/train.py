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
from wormopt.env.factory import env_kind, make_vec_env
from wormopt.env.paper import PaperCore, Reward
from wormopt.env.placement import PlacementCore
from wormopt.model import configuration
from wormopt.runs.files import provenance, write_json
from wormopt.runs.mcap_log import McapLog, read_messages, write_trajectory
from wormopt.runs.simulate_task import mcap_header
from wormopt.simulator import oracle
from wormopt.simulator.engine import Simulator
from wormopt.training import checkpoint
from wormopt.training.callbacks import NS_PER_TIMESTEP, TOPICS, McapMetrics, Progress, ResumePoint
from wormopt.training.evaluate import learned_configuration
from wormopt.training.policy import SharedLayers, TwoRateMaskablePPO, TwoRatePolicy

NEAR_ZERO_MPS = 0.0005  # where the optimum is near zero, "reached" means within this of it


def build_algorithm(cfg: Any, env: Any, run_dir: Path) -> TwoRateMaskablePPO:
    p = cfg.ppo
    return TwoRateMaskablePPO(
        TwoRatePolicy, env, learning_rate=p.learning_rate, n_steps=p.n_steps, batch_size=p.batch_size,
        n_epochs=p.n_epochs, gamma=p.gamma, gae_lambda=p.gae_lambda, clip_range=p.clip_range,
        ent_coef=p.ent_coef, vf_coef=p.vf_coef, max_grad_norm=p.max_grad_norm, seed=cfg.seed, device="cpu",
        tensorboard_log=str(run_dir / "tb"), verbose=0,
        policy_kwargs={
            "critic_lr_ratio": p.critic_learning_rate / p.learning_rate,
            "features_extractor_class": SharedLayers,
            "features_extractor_kwargs": {"layers": list(p.shared_layers)},
            "net_arch": {"pi": list(p.actor_layers), "vf": list(p.critic_layers)},
            "activation_fn": th.nn.Tanh,
        })


def _single_core(cfg: Any, problem: Problem) -> PaperCore | PlacementCore:
    reward = Reward(cfg.reward.alpha, cfg.reward.beta)
    if env_kind(cfg) == "paper":
        return PaperCore(problem.model, problem.constraint, reward, 1, cfg.env.control_period_cycles)
    return PlacementCore(problem.model, problem.constraint, reward, 1)


def _carry_over(old: Path, metrics: McapMetrics, up_to: int) -> None:
    """On resume, copy the earlier training messages up to the resume point into the new log."""
    for topic, ns, message in read_messages(old):
        if topic not in TOPICS or ns > up_to * NS_PER_TIMESTEP:
            continue
        if topic == "/train/episode":
            metrics.episode(ns, message)
        else:
            metrics.log.write(topic, ns, message)


def evaluate(cfg: Any, problem: Problem, algorithm: Any) -> dict:
    """Learned configuration, its MODEL.md 4 velocity, the oracle optimum and the gap."""
    learned = learned_configuration(algorithm, _single_core(cfg, problem), cfg.env.horizon)
    sim = Simulator(problem.model, problem.constraint.mask_vector())
    velocity = float(sim.steady_state(configuration.parse(learned, problem.model.n)[None]).velocity[0])
    best_config, best_velocity = oracle.optimum(oracle.enumerate_velocities(problem.model, problem.constraint))
    gap_mps = best_velocity - velocity
    near_zero = abs(best_velocity) < 10 * NEAR_ZERO_MPS  # a relative gap means nothing there
    gap = 1.0 - velocity / best_velocity if best_velocity > 0 else None
    return {"config": learned, "pattern": configuration.pattern(configuration.parse(learned, problem.model.n)).words(),
            "velocity_mps": velocity, "oracle_config": best_config, "oracle_velocity_mps": best_velocity,
            "gap": gap, "gap_mps": gap_mps,
            "reached_optimum": bool(gap_mps <= NEAR_ZERO_MPS if near_zero else gap <= 0.01)}


def train(cfg: Any, run_dir: Path, callbacks: Sequence[BaseCallback] = (), progress: bool = True) -> dict:
    """Train under ``cfg`` in ``run_dir``; returns (and writes) the result. ``cfg.resume`` continues
    from the run directory's checkpoint. Ctrl-C leaves a checkpoint and ``status: interrupted``."""
    run_dir = Path(run_dir)
    problem = Problem.from_cfg(cfg)
    th.set_num_threads(cfg.ppo.torch_threads)
    start = time.perf_counter()
    env = make_vec_env(cfg, problem)
    algorithm = build_algorithm(cfg, env, run_dir)
    resumed = cfg.resume is not None
    if resumed:
        checkpoint.restore(algorithm, checkpoint.load(run_dir))
    base = {"command": "train", "constraint": problem.constraint.label, "env": env_kind(cfg), "seed": cfg.seed,
            "run_dir": str(run_dir), **provenance()}
    write_json(run_dir / "result.json", {**base, "status": "running", "timesteps": algorithm.num_timesteps})
    old_log = run_dir / "training.mcap"
    if resumed and not old_log.exists() and (run_dir / "training.mcap.part").exists():
        from wormopt.runs.mcap_log import recover

        recover(run_dir / "training.mcap.part", old_log)
    total = cfg.ppo.total_timesteps
    status = "done"
    with McapLog(run_dir / "training.mcap.new" if resumed else old_log, **mcap_header(cfg)) as log:
        metrics = McapMetrics(log)
        if resumed and old_log.exists():
            _carry_over(old_log, metrics, algorithm.num_timesteps)
        bar = Progress(metrics, total, problem.constraint.label)
        chain = [ResumePoint(run_dir), metrics, *([bar] if progress else []), *callbacks]
        try:
            algorithm.learn(max(total - algorithm.num_timesteps, 0), callback=CallbackList(chain),
                            reset_num_timesteps=not resumed, tb_log_name="ppo")
        except KeyboardInterrupt:
            status = "interrupted"
        finally:
            if bar.bar is not None:
                bar.bar.stop()
        result = {**base, "status": status, "timesteps": int(algorithm.num_timesteps),
                  "total_timesteps": total, "best_episode": metrics.best and {"return": metrics.best[0], "configuration": metrics.best[1]}}
        if status == "done":
            algorithm.save(run_dir / "model.zip")
            result.update(evaluate(cfg, problem, algorithm))
            active = configuration.parse(result["config"], problem.model.n)
            traj, _ = Simulator(problem.model, problem.constraint.mask_vector()).trajectory(active)
            write_trajectory(log, traj, problem.model.dynamics.L0, offset_ns=algorithm.num_timesteps * NS_PER_TIMESTEP)
    if resumed:
        (run_dir / "training.mcap.new").replace(old_log)
    result["wall_s"] = time.perf_counter() - start
    write_json(run_dir / "result.json", result)
    return result
