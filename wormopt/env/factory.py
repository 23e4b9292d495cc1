"""Build the vectorised training env a config asks for."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from wormopt.config.problem import Problem
from wormopt.env.paper import EarthwormEnv, PaperCore, Reward
from wormopt.env.placement import PlacementCore, PlacementEnv
from wormopt.env.vec import BatchedVecEnv
from wormopt.errors import ConfigError
from wormopt.simulator.cache import VelocityCache
from wormopt.simulator.engine import Simulator

KINDS = ("auto", "paper", "placement")


def env_kind(cfg: Any) -> str:
    """``paper`` without a budget, ``placement`` with one (MODEL.md 5, 6), unless env.kind says."""
    kind = cfg.env.kind
    if kind not in KINDS:
        raise ConfigError(f"env.kind={kind!r} is not known: choose one of {', '.join(KINDS)}")
    if kind == "auto":
        return "placement" if cfg.budget is not None else "paper"
    if kind == "paper" and cfg.budget is not None:
        raise ConfigError("env.kind=paper cannot hold an exact budget: use env.kind=placement (or auto) with budget=k")
    if kind == "placement" and cfg.budget is None:
        raise ConfigError("env.kind=placement needs budget=k")
    return kind


def check_env_cfg(cfg: Any) -> None:
    env_kind(cfg)
    for key, low in (("horizon", 1), ("n_envs", 1)):
        if cfg.env[key] < low:
            raise ConfigError(f"env.{key}={cfg.env[key]} must be >= {low}")
    if cfg.env.control_period_cycles <= 0:
        raise ConfigError(f"env.control_period_cycles={cfg.env.control_period_cycles} must be > 0")


def time_limit(cfg: Any, problem: Problem) -> int:
    return cfg.env.horizon if env_kind(cfg) == "paper" else problem.model.n


def make_vec_env(cfg: Any, problem: Problem) -> VecEnv:
    """``env.n_envs`` copies: one :class:`BatchedVecEnv` (one simulator call per step), or with
    ``env.vectorized=false`` a DummyVecEnv of single envs with the same transitions."""
    kind, n = env_kind(cfg), cfg.env.n_envs
    reward = Reward(cfg.reward.alpha, cfg.reward.beta)
    model, constraint = problem.model, problem.constraint
    limit = time_limit(cfg, problem)
    if kind == "paper":
        single = lambda: EarthwormEnv(model, constraint, reward, cfg.env.control_period_cycles)  # noqa: E731
        core = lambda: PaperCore(model, constraint, reward, n, cfg.env.control_period_cycles)  # noqa: E731
    else:
        cache = VelocityCache(Simulator(model, constraint.mask_vector()))
        single = lambda: PlacementEnv(model, constraint, reward, cache)  # noqa: E731
        core = lambda: PlacementCore(model, constraint, reward, n, cache)  # noqa: E731
    if not cfg.env.vectorized:
        return DummyVecEnv([lambda: Monitor(gym.wrappers.TimeLimit(single(), limit))] * n)
    probe = single()
    return BatchedVecEnv(core(), probe.observation_space, probe.action_space, limit)
