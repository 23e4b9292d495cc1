"""Exact budgets by masked sequential selection (MODEL.md 6): pick k segments, one per step."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from wormopt.env.core import StepResult, step_info
from wormopt.env.paper import Reward
from wormopt.model.constraint import Constraint
from wormopt.model.params import WormModel
from wormopt.simulator.cache import VelocityCache
from wormopt.simulator.engine import Simulator


class PlacementCore:
    """B copies of the placement MDP. Segments are picked in increasing order (one ordering per set).

    ``exploring_starts``: the probability that a training episode begins with one random allowed pick
    already made (Monte Carlo exploring starts, budgets >= 2 only). Every state stays one of the MDP's;
    only the start distribution widens, so continuations after rarely chosen first picks get trained.
    Evaluation uses 0: the true start.
    """

    STATE = ("chosen", "last", "remaining")  # arrays a checkpoint saves, with the random state

    def __init__(
        self,
        model: WormModel,
        constraint: Constraint,
        reward: Reward,
        n: int,
        cache: VelocityCache | None = None,
        exploring_starts: float = 0.0,
        seed: int | None = None,
    ) -> None:
        if constraint.budget is None:
            raise ValueError("the placement env needs budget=k")
        self.budget: int = constraint.budget
        if not 0.0 <= exploring_starts < 1.0:
            raise ValueError(f"env.exploring_starts must be in [0, 1), got {exploring_starts}")
        self.exploring_starts = exploring_starts
        self.rng = np.random.default_rng(seed)
        self.model, self.constraint, self.reward, self.n = model, constraint, reward, n
        self.masked = constraint.mask_vector()
        self.cache = cache or VelocityCache(Simulator(model, self.masked))
        N = model.n
        # free_after[j]: unmasked segments after j (0-based), to know whether a pick can still complete k
        self.free_after = np.array([np.count_nonzero(~self.masked[j + 1 :]) for j in range(N)])
        self.chosen = np.zeros((n, N), dtype=bool)
        self.last = np.full(n, -1)
        self.remaining = np.full(n, self.budget)

    @property
    def obs_size(self) -> int:
        return 2 * self.model.n + 1

    def reset(self, index: np.ndarray, rng: np.random.Generator | None = None) -> None:
        self.chosen[index], self.last[index], self.remaining[index] = False, -1, self.budget
        if self.exploring_starts == 0.0 or self.budget < 2:
            return
        rng = self.rng if rng is None else rng
        allowed = self.action_masks()  # rows are independent: one copy's pick leaves the others' rows as they are
        for b in np.atleast_1d(index):
            if rng.random() < self.exploring_starts:
                j = int(rng.choice(np.flatnonzero(allowed[b])))
                self.chosen[b, j], self.last[b], self.remaining[b] = True, j, self.remaining[b] - 1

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
        allowed (it is ignored)."""
        actions = np.asarray(actions, dtype=np.int64).reshape(self.n)
        rows = np.arange(self.n)
        invalid = ~self.action_masks()[rows, actions]
        ok = ~invalid
        self.chosen[rows[ok], actions[ok]] = True
        self.last[ok] = actions[ok]
        self.remaining[ok] -= 1
        terminated = ok & (self.remaining == 0)
        velocity = np.full(self.n, np.nan)
        reward = np.zeros(self.n)
        if terminated.any():
            velocity[terminated] = self.cache.velocities(self.chosen[terminated])
            reward[terminated] = self.reward.alpha * velocity[terminated] + self.reward.beta * self.budget
        return StepResult(reward, terminated, velocity, invalid, self.chosen.copy())


class PlacementEnv(gym.Env):
    """Choose exactly ``k`` actuators, one per step (MODEL.md 6).

    ## Observation: ``Box(2N+1,)`` float32 in [0, 1]: chosen bitmap (N), masked bitmap (N),
    remaining budget divided by N.

    ## Actions: ``Discrete(N)``, the next segment (0-based). ``action_masks()`` allows segment j only if
    it is unmasked, comes after the last pick, and leaves enough segments to complete k. A disallowed
    pick is ignored (info ``invalid_action: True``).

    ## Reward: 0 until the k-th pick, then ``alpha v + beta k`` with v the steady-state velocity
    (MODEL.md 4) of the chosen configuration, cached per configuration.

    ## Start: nothing chosen, k remaining (with probability ``exploring_starts``, for training, one
    random allowed pick already made, drawn from ``self.np_random``). ## Episode end: terminated at the
    k-th pick; registration adds a time limit of N steps.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        model: WormModel | None = None,
        constraint: Constraint | None = None,
        reward: Reward | None = None,
        cache: VelocityCache | None = None,
        exploring_starts: float = 0.0,
    ) -> None:
        model = model or WormModel()
        constraint = constraint or Constraint(model.n, budget=model.n // 2)
        self.core = PlacementCore(model, constraint, reward or Reward(), 1, cache, exploring_starts)
        self.observation_space = gym.spaces.Box(0.0, 1.0, (self.core.obs_size,), np.float32)
        self.action_space = gym.spaces.Discrete(model.n)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.core.reset(np.array([0]), self.np_random)
        return self.core.observe()[0], {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        result = self.core.step(np.asarray(action))
        return self.core.observe()[0], float(result.reward[0]), bool(result.terminated[0]), False, step_info(result, 0)

    def action_masks(self) -> np.ndarray:
        return self.core.action_masks()[0]
