"""Build the vectorised training env a config asks for."""

from __future__ import annotations

import gymnasium as gym
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from wormopt.config.problem import Problem
from wormopt.config.schema import WormoptConf
from wormopt.env.paper import EarthwormEnv, PaperCore, Reward
from wormopt.env.placement import PlacementCore, PlacementEnv
from wormopt.env.vec import BatchedVecEnv
from wormopt.errors import ConfigError
from wormopt.simulator.cache import VelocityCache
from wormopt.simulator.engine import Simulator

KINDS = ("auto", "paper", "placement")


def env_kind(cfg: WormoptConf) -> str:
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


def check_env_cfg(cfg: WormoptConf) -> None:
    env_kind(cfg)
    for key, low in (("horizon", 1), ("n_envs", 1)):
        value = getattr(cfg.env, key)
        if value < low:
            raise ConfigError(f"env.{key}={value} must be >= {low}")
    if cfg.env.control_period_cycles <= 0:
        raise ConfigError(f"env.control_period_cycles={cfg.env.control_period_cycles} must be > 0")
    if not 0 <= cfg.env.exploring_starts < 1:
        raise ConfigError(f"env.exploring_starts={cfg.env.exploring_starts} must be in [0, 1)")


def time_limit(cfg: WormoptConf, problem: Problem) -> int:
    return cfg.env.horizon if env_kind(cfg) == "paper" else problem.model.n


def _reward(cfg: WormoptConf) -> Reward:
    return Reward(cfg.reward.alpha, cfg.reward.beta)


def _raw_env(cfg: WormoptConf, problem: Problem, cache: VelocityCache | None, training: bool) -> gym.Env:
    if env_kind(cfg) == "paper":
        return EarthwormEnv(problem.model, problem.constraint, _reward(cfg), cfg.env.control_period_cycles)
    return PlacementEnv(
        problem.model, problem.constraint, _reward(cfg), cache, cfg.env.exploring_starts if training else 0.0
    )


def make_single_env(
    cfg: WormoptConf, problem: Problem, cache: VelocityCache | None = None, training: bool = False
) -> gym.Env:
    """One env with its time limit and SB3's Monitor, as ``gym.make`` of the registered id would give;
    ``training`` turns on placement's exploring starts (evaluation always starts at the true start)."""
    return Monitor(gym.wrappers.TimeLimit(_raw_env(cfg, problem, cache, training), time_limit(cfg, problem)))


def make_vec_env(cfg: WormoptConf, problem: Problem) -> VecEnv:
    """``env.n_envs`` copies: one :class:`BatchedVecEnv` (one simulator call per step), or with
    ``env.vectorized=false`` a DummyVecEnv of single envs with the same transitions."""
    n, model, constraint = cfg.env.n_envs, problem.model, problem.constraint
    cache = None if env_kind(cfg) == "paper" else VelocityCache(Simulator(model, constraint.mask_vector()))
    if not cfg.env.vectorized:
        return DummyVecEnv([lambda: make_single_env(cfg, problem, cache, training=True)] * n)
    if env_kind(cfg) == "paper":
        core: PaperCore | PlacementCore = PaperCore(model, constraint, _reward(cfg), n, cfg.env.control_period_cycles)
    else:
        core = PlacementCore(model, constraint, _reward(cfg), n, cache, cfg.env.exploring_starts, cfg.seed)
    probe = _raw_env(cfg, problem, cache, training=False)
    return BatchedVecEnv(core, probe.observation_space, probe.action_space, time_limit(cfg, problem))
