"""Build the vectorised training env an :class:`~wormopt.config.resolve.EnvSpec` asks for."""

from __future__ import annotations

import gymnasium as gym
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from wormopt.config.resolve import EnvSpec, Problem
from wormopt.config.schema import EnvKind
from wormopt.env.core import BatchedCore
from wormopt.env.paper import EarthwormEnv, PaperCore
from wormopt.env.placement import PlacementCore, PlacementEnv
from wormopt.env.vec import BatchedVecEnv, EpisodeMonitor
from wormopt.model.constraint import Constraint
from wormopt.simulator.cache import VelocityCache
from wormopt.simulator.engine import Simulator


def _raw_env(
    spec: EnvSpec, problem: Problem, cache: VelocityCache | None, training: bool, budget: int | None = None
) -> gym.Env:
    if spec.kind == EnvKind.paper:
        return EarthwormEnv(
            problem.model, problem.constraint, spec.objective, spec.control_period_cycles, horizon=spec.horizon
        )
    constraint, budgets = problem.constraint, spec.budgets or None
    if budget is not None:  # one budget of a multi-budget run, for its evaluation
        constraint, budgets = Constraint(constraint.n_segments, budget, constraint.masked), None
    exploring = spec.exploring_starts if training else 0.0
    return PlacementEnv(problem.model, constraint, spec.objective, cache, exploring, budgets=budgets)


def make_single_env(
    spec: EnvSpec,
    problem: Problem,
    cache: VelocityCache | None = None,
    training: bool = False,
    budget: int | None = None,
) -> gym.Env:
    """One env with SB3's Monitor, as ``gym.make`` of the registered id would give (the env truncates
    itself); ``training`` turns on placement's exploring starts (evaluation always starts at the true
    start); ``budget`` fixes the episodes' budget of a multi-budget (``env.budgets``) run."""
    return Monitor(_raw_env(spec, problem, cache, training, budget))


def make_core(spec: EnvSpec, problem: Problem, cache: VelocityCache | None = None) -> BatchedCore:
    """The batched core of ``env.n_envs`` training copies (placement: seeded by ``seed``)."""
    n, model, constraint = spec.n_envs, problem.model, problem.constraint
    if spec.kind == EnvKind.paper:
        return PaperCore(model, constraint, spec.objective, n, spec.control_period_cycles, spec.horizon)
    budgets = spec.budgets or None
    return PlacementCore(model, constraint, spec.objective, n, cache, spec.exploring_starts, spec.seed, budgets)


def make_vec_env(spec: EnvSpec, problem: Problem) -> VecEnv:
    """``env.n_envs`` copies: one :class:`BatchedVecEnv` (one simulator call per step) under an
    :class:`EpisodeMonitor`, or with ``env.vectorized=false`` a DummyVecEnv of single envs with the same
    transitions. Placement copies share one velocity cache (each core's ``.cache``, its ``simulated`` count)."""
    cache = (
        None
        if spec.kind == EnvKind.paper
        else VelocityCache(Simulator(problem.model, problem.constraint.mask_vector()))
    )
    if not spec.vectorized:
        vec: VecEnv = DummyVecEnv([lambda: make_single_env(spec, problem, cache, training=True)] * spec.n_envs)
    else:
        vec = EpisodeMonitor(BatchedVecEnv(make_core(spec, problem, cache)))
    return vec
