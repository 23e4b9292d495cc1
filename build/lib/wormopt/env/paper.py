"""The study's MDP (MODEL.md 5): every control period the agent switches actuators on or off."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from wormopt.env.core import StepResult, step_info
from wormopt.model.constraint import Constraint
from wormopt.model.params import WormModel
from wormopt.simulator.engine import Simulator


@dataclass(frozen=True)
class Reward:
    """``r = alpha v + beta n``: alpha [s/m] weighs velocity, beta the number of active actuators
    (positive as the study prints it, which rewards activation; negative makes it a cost)."""

    alpha: float = 10.0
    beta: float = 0.33


class PaperCore:
    """B copies of the paper MDP advanced together: one simulator call per step for all of them.

    State: positions and velocities (B, M), and each copy's control step within its episode.
    """

    STATE = ("x", "v", "step_count")  # what a checkpoint saves

    def __init__(
        self, model: WormModel, constraint: Constraint, reward: Reward, n: int, control_period_cycles: float = 1.0
    ) -> None:
        if control_period_cycles <= 0:
            raise ValueError(f"env.control_period_cycles must be > 0, got {control_period_cycles}")
        self.model, self.constraint, self.reward, self.n = model, constraint, reward, n
        self.masked = constraint.mask_vector()
        self.sim = Simulator(model, self.masked)
        self.period_steps = max(1, model.steps(control_period_cycles))
        self.period = self.period_steps * model.sim.dt  # [s]
        x, _ = self.sim.initial_state(1)
        self.x_init = x[0] - x[0].mean()  # initial offsets from the centroid
        self.x, self.v = self.sim.initial_state(n)
        self.step_count = np.zeros(n, dtype=np.int64)

    @property
    def obs_size(self) -> int:
        return 2 * (self.model.n + 1) + 1

    def reset(self, index: np.ndarray) -> None:
        x, v = self.sim.initial_state(len(index))
        self.x[index], self.v[index], self.step_count[index] = x, v, 0

    def observe(self) -> np.ndarray:
        """(B, 2M+1) float32: u_i = (x_i - xc) - (x_i(0) - xc(0)) [m], x_i' [m/s], centroid velocity [m/s]."""
        xc = self.x.mean(axis=1, keepdims=True)
        u = self.x - xc - self.x_init
        return np.concatenate([u, self.v, self.v.mean(axis=1, keepdims=True)], axis=1).astype(np.float32)

    def action_masks(self) -> np.ndarray:
        """(B, 2N) for MaskablePPO: per segment [may be 0, may be 1]; a masked segment only 0."""
        allowed = np.stack([np.ones(self.model.n, bool), ~self.masked], axis=1).reshape(-1)
        return np.tile(allowed, (self.n, 1))

    def step(self, actions: np.ndarray) -> StepResult:
        """actions (B, N) in {0, 1}. velocity: the centroid's over the period [m/s]; invalid: a masked
        segment was asked for (it stays off). Never terminates: the time limit truncates."""
        wanted = np.asarray(actions).reshape(self.n, self.model.n).astype(bool)
        invalid = (wanted & self.masked).any(axis=1)
        active = wanted & ~self.masked
        velocity = np.empty(self.n)
        # copies at the same control step share the gait phase: one call per distinct step
        for step in np.unique(self.step_count):
            idx = np.flatnonzero(self.step_count == step)
            x, v = self.x[idx], self.v[idx]
            xc0 = x.mean(axis=1)
            xc = self.sim.advance(
                x, v, active[idx], int(step) * self.period_steps, self.period_steps, np.array([self.period_steps])
            )
            self.x[idx], self.v[idx] = x, v
            velocity[idx] = (xc[:, 0] - xc0) / self.period
        self.step_count += 1
        reward = self.reward.alpha * velocity + self.reward.beta * active.sum(axis=1)
        return StepResult(reward, np.zeros(self.n, dtype=bool), velocity, invalid, active)


class EarthwormEnv(gym.Env):
    """The earthworm robot choosing its active actuators every control period (MODEL.md 5).

    ## Observation: ``Box(2(N+1)+1,)`` float32, 25 for N = 11

    | index | meaning | unit |
    |---|---|---|
    | 0 .. N | ``u_i``: displacement of mass i relative to the centroid, minus its initial offset | m |
    | N+1 .. 2N+1 | ``x_i'``: velocity of mass i | m/s |
    | 2N+2 | centroid velocity | m/s |

    ## Actions: ``MultiDiscrete([2] * N)``; ``a_j = 1`` activates actuator j for the next period.
    Masked segments may only take 0 (``action_masks()``); if asked for 1 they stay off and the step's
    info has ``invalid_action: True``.

    ## Reward: ``alpha v_t + beta n_t``, v_t the centroid velocity over the period, n_t active actuators.

    ## Start: the chain at rest at its rest lengths (MODEL.md 1); there is no randomness.

    ## Episode end: none of its own; registration adds a time limit of ``H = 20`` periods (truncation).
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        model: WormModel | None = None,
        constraint: Constraint | None = None,
        reward: Reward | None = None,
        control_period_cycles: float = 1.0,
    ) -> None:
        model = model or WormModel()
        self.core = PaperCore(model, constraint or Constraint(model.n), reward or Reward(), 1, control_period_cycles)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (self.core.obs_size,), np.float32)
        self.action_space = gym.spaces.MultiDiscrete([2] * model.n)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.core.reset(np.array([0]))
        return self.core.observe()[0], {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        result = self.core.step(np.asarray(action)[None])
        return self.core.observe()[0], float(result.reward[0]), False, False, step_info(result, 0)

    def action_masks(self) -> np.ndarray:
        return self.core.action_masks()[0]
