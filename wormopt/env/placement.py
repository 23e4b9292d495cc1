"""Exact budgets by masked sequential selection (docs/model.md §6): pick k segments, one per step.

One policy can be trained across budgets: with ``budgets=[1, ..., 10]`` every episode draws its own
k from the list, and the observation's remaining-budget entry tells the policy which k it has.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from wormopt.config.schema import EnvKind
from wormopt.env.core import StepResult
from wormopt.env.single import CoreEnv, build_constraint, build_model, build_reward
from wormopt.errors import ConfigError
from wormopt.model.constraint import Constraint
from wormopt.model.objective import Objective
from wormopt.model.params import WormModel
from wormopt.simulator.cache import VelocityCache
from wormopt.simulator.engine import Simulator


def episode_budgets(constraint: Constraint, budgets: Sequence[int] | None = None) -> tuple[int, ...]:
    """The budgets episodes draw from: ``budgets``, or the constraint's one budget. Each must be
    feasible under the mask; one line naming the key otherwise."""
    if budgets is not None and len(budgets) > 0:
        if constraint.budget is not None:
            raise ConfigError(f"env.budgets={list(budgets)} and budget={constraint.budget}: set one of them")
        free = constraint.free
        if len(set(budgets)) != len(budgets) or any(not 1 <= int(k) <= free for k in budgets):
            raise ConfigError(
                f"env.budgets={list(budgets)} must be distinct budgets in 1..{free} "
                f"(segments free of mask.segments={sorted(constraint.masked)})"
            )
        return tuple(int(k) for k in budgets)
    if constraint.budget is None:
        raise ConfigError("the placement env needs a budget: budget=k (or env.budgets=[k1, k2, ...])")
    return (constraint.budget,)


def check_budgets(kind: EnvKind, constraint: Constraint, budgets: Sequence[int]) -> None:
    """For the placement env, :func:`episode_budgets` against the mask; one-line ConfigError. The kind, the ranges
    and the objective were checked by ``EnvSpec.from_cfg``. Here rather than beside the env factory, so a sweep's
    plan checks its jobs without importing stable-baselines3 and torch."""
    if kind == EnvKind.placement:
        episode_budgets(constraint, budgets)


def start_episodes(core: Any, index: np.ndarray, rng: np.random.Generator) -> None:
    """New episodes in the copies ``index`` of ``core`` (whose ``budget`` is already set): nothing picked, the
    budget left; with probability ``core.exploring_starts`` each (budget >= 2: one pick would end a budget-1
    episode) begins with one random allowed pick made. ``core`` has ``chosen``, ``last``, ``remaining``,
    ``steps``, ``budget`` and ``action_masks()``, as PlacementCore and the family core do."""
    core.chosen[index] = False
    core.last[index] = -1
    core.remaining[index] = core.budget[index]
    core.steps[index] = 0
    if core.exploring_starts == 0.0:
        return
    allowed = core.action_masks()  # rows are independent: one copy's pick leaves the others' rows as they are
    for b in index[core.budget[index] >= 2]:
        if rng.random() < core.exploring_starts:
            j = int(rng.choice(np.flatnonzero(allowed[b])))
            core.chosen[b, j] = True
            core.last[b] = j
            core.remaining[b] -= 1


class Picks:
    """B copies picking segments one per step, where :meth:`action_masks` (the subclass's) allows: the state
    ``chosen`` (B, N), ``last``, ``remaining`` and ``steps`` (B,), the bound ``time_limit`` on steps, and the one
    rule for a pick."""

    n: int
    chosen: np.ndarray
    last: np.ndarray
    remaining: np.ndarray
    steps: np.ndarray
    time_limit: int

    def action_masks(self) -> np.ndarray:
        raise NotImplementedError

    def pick(self, actions: np.ndarray) -> np.ndarray:
        """Make each copy's pick (B,) where allowed, nothing simulated; returns where it was not (invalid)."""
        actions = np.asarray(actions, dtype=np.int64).reshape(self.n)
        rows = np.arange(self.n)
        invalid = ~self.action_masks()[rows, actions]
        ok = ~invalid
        self.chosen[rows[ok], actions[ok]] = True
        self.last[ok] = actions[ok]
        self.remaining[ok] -= 1
        self.steps += 1
        return invalid

    def ended(self, invalid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(terminated, truncated) after a pick: the k-th valid pick ends an episode, the time limit truncates it."""
        terminated = ~invalid & (self.remaining == 0)
        return terminated, ~terminated & (self.steps >= self.time_limit)


class PlacementCore(Picks):
    """B copies of the placement MDP. Segments are picked in increasing order (one ordering per set).

    ``budgets``: each episode's budget k is drawn (uniformly, from ``rng``) from this list; with one
    budget nothing is drawn. ``exploring_starts``: the probability that a training episode begins with
    one random allowed pick already made (Monte Carlo exploring starts, budgets >= 2 only). Every state
    stays one of the MDP's; only the start distribution widens, so continuations after rarely chosen
    first picks get trained. Evaluation uses 0: the true start.
    """

    # arrays a checkpoint saves, with the random state: picks so far, the last pick, picks left,
    # the episode's budget and its steps so far
    STATE = ("chosen", "last", "remaining", "budget", "steps")

    def __init__(
        self,
        model: WormModel,
        constraint: Constraint,
        reward: Objective,
        n: int,
        cache: VelocityCache | None = None,
        exploring_starts: float = 0.0,
        seed: int | None = None,
        budgets: Sequence[int] | None = None,
    ) -> None:
        self.budgets = np.array(episode_budgets(constraint, budgets))
        self.exploring_starts = exploring_starts
        self.rng = np.random.default_rng(seed)
        self.model = model
        self.constraint = constraint
        self.reward = reward
        self.n = n
        self.masked = constraint.mask_vector()
        self.cache = cache or VelocityCache(Simulator(model, self.masked))
        N = model.n
        self.time_limit = N  # k picks end an episode; N steps is a bound no valid episode reaches
        # free_after[j]: unmasked segments after j (0-based), to know whether a pick can still complete k
        self.free_after = np.array([np.count_nonzero(~self.masked[j + 1 :]) for j in range(N)])
        self.chosen = np.zeros((n, N), dtype=bool)
        self.last = np.full(n, -1)
        self.budget = np.full(n, self.budgets[0])
        self.remaining = self.budget.copy()
        self.steps = np.zeros(n, dtype=np.int64)
        self.observation_space = gym.spaces.Box(0.0, 1.0, (2 * N + 1,), np.float32)
        self.action_space = gym.spaces.Discrete(N)

    @property
    def obs_size(self) -> int:
        return int(self.observation_space.shape[0])

    def reset(self, index: np.ndarray, rng: np.random.Generator | None = None) -> None:
        index = np.atleast_1d(index)
        rng = self.rng if rng is None else rng
        if len(self.budgets) > 1:
            self.budget[index] = rng.choice(self.budgets, size=len(index))
        start_episodes(self, index, rng)

    def seed(self, seed: int | None) -> None:
        self.rng = np.random.default_rng(seed)

    def observe(self) -> np.ndarray:
        """(B, 2N+1) float32: chosen bitmap, masked bitmap, remaining budget / N."""
        masked = np.tile(self.masked, (self.n, 1))
        rest = (self.remaining / self.model.n)[:, None]
        return np.concatenate([self.chosen, masked, rest], axis=1).astype(np.float32)

    def action_masks(self) -> np.ndarray:
        """(B, N): segment j may be picked if unmasked, after the last pick, and k can still be completed."""
        j = np.arange(self.model.n)
        return (
            (~self.masked)[None]
            & (j[None] > self.last[:, None])
            & (self.free_after[None] >= self.remaining[:, None] - 1)
            & (self.remaining[:, None] > 0)
        )

    def step(self, actions: np.ndarray) -> StepResult:
        """actions (B,) segment indices. velocity is NaN until the k-th pick; invalid: the pick was not
        allowed (it is ignored). Terminated at the k-th pick, truncated after N steps without it."""
        invalid = self.pick(actions)
        terminated, truncated = self.ended(invalid)
        velocity = np.full(self.n, np.nan)
        reward = np.zeros(self.n)
        if terminated.any():
            chosen, k = self.chosen[terminated], self.budget[terminated]
            if self.reward.needs_energy:  # the steady state's power and COT too, from the same one simulation
                steady = self.cache.states(chosen)
                velocity[terminated] = steady.velocity
                reward[terminated] = self.reward.score(steady.velocity, steady.power_w, k, steady.cost_of_transport)
            else:
                velocity[terminated] = self.cache.velocities(chosen)
                reward[terminated] = self.reward.score(velocity[terminated], np.nan, k, np.nan)
        return StepResult(reward.astype(np.float32), terminated, truncated, velocity, invalid, self.chosen.copy())


class PlacementEnv(CoreEnv):
    """Choose exactly ``k`` actuators, one per step (docs/model.md §6).

    ``gym.make("wormopt/EarthwormPlacement-v0", budget=3, mask=[6, 7], n_segments=11, alpha=10,
    beta=0.33, objective="study", weight=0.0, exploring_starts=0.0, sim={"warmup_cycles": 1})``, or
    ``budgets=[1, ..., 10]`` instead of ``budget`` (one policy across budgets). There is no default budget:
    without one it is a ConfigError. ``model``, ``constraint``, ``reward`` and ``cache`` objects are accepted
    instead, for internal use.

    ## Observation: ``Box(2N+1,)`` float32 in [0, 1]: chosen bitmap (N), masked bitmap (N),
    remaining budget divided by N.

    ## Actions: ``Discrete(N)``, the next segment (0-based). ``action_masks()`` allows segment j only if
    it is unmasked, comes after the last pick, and leaves enough segments to complete k. A disallowed
    pick is ignored (info ``invalid_action: True``).

    ## Reward: 0 until the k-th pick, then the objective's score of the chosen configuration's steady state
    (docs/model.md §4, 9), cached per configuration: by default ``alpha v + beta k`` (``objective=`` and ``weight=``
    choose another, :mod:`wormopt.model.objective`).

    ## Start: nothing chosen, k remaining (k drawn from ``budgets`` if several; with probability
    ``exploring_starts``, for training, one random allowed pick already made), every draw from
    ``self.np_random``.

    ## Episode end: terminated at the k-th pick; truncated after N steps (only disallowed picks get there).
    """

    def __init__(
        self,
        model: WormModel | None = None,
        constraint: Constraint | None = None,
        reward: Objective | None = None,
        cache: VelocityCache | None = None,
        exploring_starts: float = 0.0,
        *,
        budget: int | None = None,
        budgets: Sequence[int] | None = None,
        n_segments: int | None = None,
        mask: Iterable[int] | None = None,
        alpha: float | None = None,
        beta: float | None = None,
        objective: str | None = None,
        weight: float | None = None,
        dynamics: Mapping[str, Any] | None = None,
        gait: Mapping[str, Any] | None = None,
        sim: Mapping[str, Any] | None = None,
    ) -> None:
        model = build_model(model, n_segments, dynamics, gait, sim)
        constraint = build_constraint(constraint, model.n, mask, budget)
        reward = build_reward(reward, alpha, beta, objective, weight)
        super().__init__(PlacementCore(model, constraint, reward, 1, cache, exploring_starts, budgets=budgets))
