"""Placement across a family of problems (docs/model.md §6; docs/design.md): B copies of the placement MDP, each
episode on a problem drawn from a pool, observed segment by segment so one policy reads every N.

Each pool problem has its own Simulator and :class:`VelocityCache` (a repeated configuration is free); a step's
terminal configurations are simulated in one batched call per problem. The reward is the episode's velocity over a
per-problem scale (``pretrain.reward``): ``full``, that problem's full activation (every free segment active),
simulated once per problem met, in the same batched call and counted like any other configuration; or ``best``, the
best velocity met so far in that problem (this step's configurations included), which costs nothing. The observation
is ``N_FEATURES`` channels of ``n_max`` segments (channel-major, flattened): problems with fewer segments are padded
with absent segments whose channels are all zero (``present`` = 0), never pickable.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from wormopt.config.problem_family import DesignProblem, PretrainReward
from wormopt.env.core import StepResult
from wormopt.env.placement import Picks, start_episodes
from wormopt.errors import ConfigError
from wormopt.model import configuration
from wormopt.model.constraint import Constraint
from wormopt.model.params import Dynamics, Gait, WormModel
from wormopt.simulator.cache import VelocityCache
from wormopt.simulator.engine import Simulator

# per-segment channels: the problem's (fixed within an episode), then the episode's state
STATIC = (
    "present",  # 1 for the problem's segments, 0 for padding
    "masked",
    "position",  # j / (N - 1)
    "phase_sin",  # sin(j dphi): the segment's place in the wave
    "phase_cos",
    "waves",  # waves per body, dphi N / (2 pi)
    "size",  # N / SIZE_SCALE
    "budget",  # k / N
    "frequency",  # f / docs/model.md's f
    "amplitude",  # a / docs/model.md's a
    "friction",  # mu / docs/model.md's mu
    "radial",  # beta / docs/model.md's beta
)
DYNAMIC = (
    "picked",
    "after_last",  # may follow the last pick
    "allowed",  # the action mask
    "picks_left",  # picks left / PICKS_SCALE
    "picks_ratio",  # picks left / free segments after the last pick
    "last_sin",  # sin((j - last) dphi): phase relative to the last pick (0 before the first)
    "last_cos",
    "picked_sin",  # mean of sin(j dphi) over the picks so far, per budget: the body's wave so far
    "picked_cos",
)
FEATURES = STATIC + DYNAMIC
N_FEATURES = len(FEATURES)
SIZE_SCALE = 20.0
PICKS_SCALE = 10.0  # picks left / 10 as well as relative to the free segments: both stay O(1)
FLOOR_MPS = 0.005  # the reward's denominator is at least this: a gait whose full activation barely moves
_REFERENCE = (Gait().f, Gait().a, Dynamics().mu, Dynamics().beta)


@dataclass
class Task:
    """One pool problem: its model and constraint, the cache of its simulations and their gait cycles."""

    problem: DesignProblem
    model: WormModel
    constraint: Constraint
    cache: VelocityCache
    cycles: dict[str, float] = field(default_factory=dict)  # configuration -> gait cycles simulated
    best: float = 0.0  # pretrain.reward=best: the best velocity [m/s] of a configuration an episode met

    @classmethod
    def of(cls, problem: DesignProblem, base: WormModel) -> Task:
        model, constraint = problem.model(base), problem.constraint()
        return cls(problem, model, constraint, VelocityCache(Simulator(model, constraint.mask_vector())))

    @property
    def full_config(self) -> str:
        return configuration.format(~self.constraint.mask_vector())

    @property
    def full(self) -> float | None:
        """v_full [m/s] once simulated."""
        return self.cache.values.get(self.full_config)

    def velocities(self, active: np.ndarray, with_full: bool = True) -> np.ndarray:
        """Velocities (B,) of configurations (B, N); ``with_full``: the full activation in the same call the first
        time."""
        first = with_full and self.full is None
        rows = np.vstack([active, ~self.constraint.mask_vector()[None]]) if first else active
        v = self.cache.velocities(rows)
        for key in {configuration.format(r) for r in rows} - self.cycles.keys():
            steady, i = self.cache.steady[key]
            self.cycles[key] = float(steady.cycles[i])
        return v[: len(active)]

    def scale(self, reward: PretrainReward) -> float:
        """The reward's denominator [m/s]: v_full or the best so far, at least FLOOR_MPS."""
        if reward is PretrainReward.best:
            return max(self.best, FLOOR_MPS)
        assert self.full is not None
        return max(self.full, FLOOR_MPS)


def static_channels(problem: DesignProblem, n_max: int) -> np.ndarray:
    """(len(STATIC), n_max) float64 channels of ``problem``, zero beyond its N."""
    n = problem.n_segments
    out = np.zeros((len(STATIC), n_max))
    j = np.arange(n)
    masked = np.zeros(n)
    masked[[s - 1 for s in problem.masked]] = 1.0
    f0, a0, mu0, beta0 = _REFERENCE
    mu = mu0 if problem.mu is None else problem.mu
    beta = beta0 if problem.beta is None else problem.beta
    rows = [
        np.ones(n),
        masked,
        j / (n - 1),
        np.sin(j * problem.dphi),
        np.cos(j * problem.dphi),
        *[np.full(n, value) for value in (problem.waves, n / SIZE_SCALE, problem.budget / n)],
        *[np.full(n, value) for value in (problem.f / f0, problem.a / a0, mu / mu0, beta / beta0)],
    ]
    out[:, :n] = np.array(rows)
    return out


class FamilyCore(Picks):
    """B copies; each episode draws a task (uniformly, from ``rng``) and picks its exactly ``k`` segments in
    increasing order, as :class:`~wormopt.env.placement.PlacementCore` does for one problem. ``exploring_starts``:
    the chance an episode starts with one random allowed pick made (budgets >= 2), as there. ``reward``: the
    per-problem scale of :class:`PretrainReward`."""

    STATE = ("chosen", "last", "remaining", "budget", "steps", "task")

    def __init__(
        self,
        tasks: Sequence[Task],
        n: int,
        n_max: int | None = None,
        exploring_starts: float = 0.0,
        seed: int | None = None,
        reward: PretrainReward = PretrainReward.full,
    ) -> None:
        if not tasks:
            raise ConfigError("a family env needs at least one problem (pretrain.pool >= 1)")
        self.tasks = list(tasks)
        sizes = np.array([t.model.n for t in self.tasks])
        self.n_max = int(sizes.max()) if n_max is None else int(n_max)
        if sizes.max() > self.n_max:
            raise ConfigError(f"a problem has N = {sizes.max()} segments, more than the env's {self.n_max}")
        self.n, self.exploring_starts, self.reward = n, exploring_starts, reward
        self.rng = np.random.default_rng(seed)
        self.sizes = sizes
        self.budgets = np.array([t.problem.budget for t in self.tasks])
        self.dphis = np.array([t.problem.dphi for t in self.tasks])
        self.static = np.array([static_channels(t.problem, self.n_max) for t in self.tasks])  # (P, S, n_max)
        self.present = self.static[:, 0] > 0.5
        self.free = self.present & (self.static[:, 1] < 0.5)
        # free_after[p, j]: free segments after j, to know whether a pick can still complete k
        self.free_after = self.free[:, ::-1].cumsum(axis=1)[:, ::-1] - self.free
        self.time_limit = self.n_max  # k picks end an episode; n_max steps is a bound no valid episode reaches
        self.chosen = np.zeros((n, self.n_max), dtype=bool)
        self.last = np.full(n, -1)
        self.task = np.zeros(n, dtype=np.int64)
        self.budget = np.full(n, self.budgets[0])
        self.remaining = self.budget.copy()
        self.steps = np.zeros(n, dtype=np.int64)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (N_FEATURES * self.n_max,), np.float32)
        self.action_space = gym.spaces.Discrete(self.n_max)

    # -- cost ------------------------------------------------------------------------------------
    @property
    def evaluations(self) -> int:
        """Distinct configurations simulated, summed over the problems."""
        return sum(len(t.cycles) for t in self.tasks)

    @property
    def cycles(self) -> float:
        return float(sum(sum(t.cycles.values()) for t in self.tasks))

    @property
    def problems_met(self) -> int:
        return sum(1 for t in self.tasks if t.cycles)

    # -- the MDP -----------------------------------------------------------------------------------
    def reset(self, index: np.ndarray, rng: np.random.Generator | None = None) -> None:
        index = np.atleast_1d(index)
        rng = self.rng if rng is None else rng
        self.task[index] = rng.integers(0, len(self.tasks), size=len(index))
        self.budget[index] = self.budgets[self.task[index]]
        start_episodes(self, index, rng)

    def seed(self, seed: int | None) -> None:
        self.rng = np.random.default_rng(seed)

    def action_masks(self) -> np.ndarray:
        """(B, n_max): a free segment of the copy's problem, after the last pick, leaving enough to complete k."""
        t = self.task
        j = np.arange(self.n_max)
        return (
            self.free[t]
            & (j[None] > self.last[:, None])
            & (self.free_after[t] >= self.remaining[:, None] - 1)
            & (self.remaining[:, None] > 0)
        )

    def observe(self) -> np.ndarray:
        """(B, N_FEATURES * n_max) float32, channels FEATURES, zero on absent segments."""
        t = self.task
        present = self.present[t].astype(float)
        j = np.arange(self.n_max)
        after = (j[None] > self.last[:, None]) & self.present[t]
        left = self.remaining[:, None].astype(float)
        free_left = (self.free[t] & ~self.chosen & after).sum(axis=1, keepdims=True).clip(min=1)
        dphi = self.dphis[t][:, None]
        relative = (j[None] - self.last[:, None]) * dphi
        started = (self.last >= 0)[:, None] * present
        phase = j[None] * dphi
        per_pick = self.chosen / self.budget[:, None]
        picked_sin = (per_pick * np.sin(phase)).sum(axis=1, keepdims=True)
        picked_cos = (per_pick * np.cos(phase)).sum(axis=1, keepdims=True)
        dynamic = np.stack(
            [
                self.chosen,
                after,
                self.action_masks(),
                left / PICKS_SCALE * present,
                left / free_left * present,
                np.sin(relative) * started,
                np.cos(relative) * started,
                picked_sin * present,
                picked_cos * present,
            ],
            axis=1,
        )
        return np.concatenate([self.static[t], dynamic], axis=1).reshape(self.n, -1).astype(np.float32)

    def step(self, actions: np.ndarray) -> StepResult:
        """As :meth:`PlacementCore.step`; the k-th pick's reward is v over the copy's problem's scale."""
        invalid = self.pick(actions)
        terminated, truncated = self.ended(invalid)
        velocity = np.full(self.n, np.nan)
        reward = np.zeros(self.n)
        for p in np.unique(self.task[terminated]):  # one batched simulation per problem
            index = np.flatnonzero(terminated & (self.task == p))
            task = self.tasks[p]
            v = task.velocities(self.chosen[index, : task.model.n], with_full=self.reward is PretrainReward.full)
            if self.reward is PretrainReward.best:
                task.best = max(task.best, float(v.max()))
            velocity[index] = v
            reward[index] = v / task.scale(self.reward)
        return StepResult(reward.astype(np.float32), terminated, truncated, velocity, invalid, self.chosen.copy())

    # -- resume: the caches are part of the state (costs and rewards continue exactly) ---------------
    def extra_state(self) -> dict[str, Any]:
        return {"simulated": [{k: (t.cache.values[k], c) for k, c in sorted(t.cycles.items())} for t in self.tasks]}

    def set_extra_state(self, state: dict[str, Any]) -> None:
        for task, simulated in zip(self.tasks, state["simulated"]):
            task.cache.values.update({k: float(v) for k, (v, _) in simulated.items()})
            task.cycles = {k: float(c) for k, (_, c) in simulated.items()}
            if self.reward is PretrainReward.best:  # its scale: the best of the episodes' velocities, all cached
                task.best = max(task.cache.values.values(), default=0.0)
