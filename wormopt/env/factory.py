"""Build the vectorised training env a config asks for."""

from __future__ import annotations

import gymnasium as gym
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from wormopt.config.resolve import Problem
from wormopt.config.schema import EnvKind, WormoptConf
from wormopt.env.core import BatchedCore
from wormopt.env.paper import EarthwormEnv, PaperCore
from wormopt.env.placement import PlacementCore, PlacementEnv, episode_budgets
from wormopt.env.vec import BatchedVecEnv, EpisodeMonitor
from wormopt.errors import ConfigError
from wormopt.model.constraint import Constraint
from wormopt.model.objective import Objective
from wormopt.simulator.cache import VelocityCache
from wormopt.simulator.engine import Simulator


def env_kind(cfg: WormoptConf) -> str:
    """``paper`` without a budget, ``placement`` with one or with ``env.budgets`` (docs/model.md §5, 6),
    unless env.kind says."""
    kind = cfg.env.kind
    has_budget = cfg.budget is not None or len(cfg.env.budgets) > 0
    if kind == EnvKind.auto:
        return EnvKind.placement.value if has_budget else EnvKind.paper.value
    if kind == EnvKind.paper and has_budget:
        raise ConfigError("env.kind=paper cannot hold an exact budget: use env.kind=placement (or auto) with budget=k")
    if kind == EnvKind.placement and not has_budget:
        raise ConfigError("env.kind=placement needs budget=k")
    return str(kind)


def multi_budgets(cfg: WormoptConf) -> list[int]:
    """``env.budgets`` (one policy trained across them), or [] for a run of one budget (or none)."""
    return [int(k) for k in cfg.env.budgets]


def check_env_cfg(cfg: WormoptConf) -> None:
    """Validate the env's kind and its budgets against the mask, and the reward; one-line ConfigErrors. The env
    section's ranges are :func:`wormopt.config.schema.check_env`'s."""
    if env_kind(cfg) == "placement":
        episode_budgets(Problem.from_cfg(cfg).constraint, multi_budgets(cfg))
    _reward(cfg)  # the objective validates itself


def _reward(cfg: WormoptConf) -> Objective:
    """The config's objective (reward.objective, .weight, .alpha, .beta); one-line ConfigError if invalid."""
    return Objective.from_conf(cfg.reward)


def _raw_env(
    cfg: WormoptConf, problem: Problem, cache: VelocityCache | None, training: bool, budget: int | None = None
) -> gym.Env:
    if env_kind(cfg) == "paper":
        return EarthwormEnv(
            problem.model, problem.constraint, _reward(cfg), cfg.env.control_period_cycles, horizon=cfg.env.horizon
        )
    constraint, budgets = problem.constraint, multi_budgets(cfg) or None
    if budget is not None:  # one budget of a multi-budget run, for its evaluation
        constraint, budgets = Constraint(constraint.n_segments, budget, constraint.masked), None
    exploring = cfg.env.exploring_starts if training else 0.0
    return PlacementEnv(problem.model, constraint, _reward(cfg), cache, exploring, budgets=budgets)


def make_single_env(
    cfg: WormoptConf,
    problem: Problem,
    cache: VelocityCache | None = None,
    training: bool = False,
    budget: int | None = None,
) -> gym.Env:
    """One env with SB3's Monitor, as ``gym.make`` of the registered id would give (the env truncates
    itself); ``training`` turns on placement's exploring starts (evaluation always starts at the true
    start); ``budget`` fixes the episodes' budget of a multi-budget (``env.budgets``) config."""
    return Monitor(_raw_env(cfg, problem, cache, training, budget))


def make_core(cfg: WormoptConf, problem: Problem, cache: VelocityCache | None = None) -> BatchedCore:
    """The batched core of ``env.n_envs`` training copies (placement: seeded by ``seed``)."""
    n, model, constraint = cfg.env.n_envs, problem.model, problem.constraint
    if env_kind(cfg) == "paper":
        return PaperCore(model, constraint, _reward(cfg), n, cfg.env.control_period_cycles, cfg.env.horizon)
    budgets = multi_budgets(cfg) or None
    return PlacementCore(model, constraint, _reward(cfg), n, cache, cfg.env.exploring_starts, cfg.seed, budgets)


def make_vec_env(cfg: WormoptConf, problem: Problem) -> VecEnv:
    """``env.n_envs`` copies: one :class:`BatchedVecEnv` (one simulator call per step) under an
    :class:`EpisodeMonitor`, or with ``env.vectorized=false`` a DummyVecEnv of single envs with the same
    transitions. Placement copies share one velocity cache (``.cache``, its ``simulated`` count)."""
    cache = (
        None if env_kind(cfg) == "paper" else VelocityCache(Simulator(problem.model, problem.constraint.mask_vector()))
    )
    if not cfg.env.vectorized:
        vec: VecEnv = DummyVecEnv([lambda: make_single_env(cfg, problem, cache, training=True)] * cfg.env.n_envs)
    else:
        vec = EpisodeMonitor(BatchedVecEnv(make_core(cfg, problem, cache)))
    vec.cache = cache  # type: ignore[attr-defined]  # read by the training result (configurations simulated)
    return vec
