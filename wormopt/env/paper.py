"""The study's MDP (docs/model.md §5): every control period the agent switches actuators on or off."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from wormopt.env.core import StepResult
from wormopt.env.single import CoreEnv, build_constraint, build_model, build_reward
from wormopt.errors import ConfigError
from wormopt.model.constraint import Constraint
from wormopt.model.objective import Objective, cost_of_transport
from wormopt.model.params import WormModel
from wormopt.simulator import kernels
from wormopt.simulator.engine import Simulator

HORIZON = 20  # control periods per episode (docs/model.md §5)


class PaperCore:
    """B copies of the paper MDP advanced together: one simulator call per step for all of them.

    State: positions and velocities (B, M), and each copy's control step within its episode.
    """

    STATE = ("x", "v", "step_count")  # what a checkpoint saves
    rng = None  # the paper MDP draws nothing

    def __init__(
        self,
        model: WormModel,
        constraint: Constraint,
        reward: Objective,
        n: int,
        control_period_cycles: float = 1.0,
        horizon: int = HORIZON,
    ) -> None:
        self.model = model
        self.constraint = constraint
        self.reward = reward
        self.n = n
        self.time_limit = horizon
        self.masked = constraint.mask_vector()
        self.sim = Simulator(model, self.masked)
        self.period_steps = max(1, model.steps(control_period_cycles))
        self.period = self.period_steps * model.sim.dt  # [s]
        x, _ = self.sim.initial_state(1)
        self.x_init = x[0] - x[0].mean()  # initial offsets from the centroid
        self.x, self.v = self.sim.initial_state(n)
        self.step_count = np.zeros(n, dtype=np.int64)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (2 * (model.n + 1) + 1,), np.float32)
        self.action_space = gym.spaces.MultiDiscrete([2] * model.n)

    @property
    def obs_size(self) -> int:
        return int(self.observation_space.shape[0])

    def reset(self, index: np.ndarray, rng: np.random.Generator | None = None) -> None:
        x, v = self.sim.initial_state(len(index))
        self.x[index] = x
        self.v[index] = v
        self.step_count[index] = 0

    def seed(self, seed: int | None) -> None:
        pass  # nothing to draw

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
        segment was asked for (it stays off). Never terminates: truncated after ``horizon`` periods."""
        wanted = np.asarray(actions).reshape(self.n, self.model.n).astype(bool)
        invalid = (wanted & self.masked).any(axis=1)
        active = wanted & ~self.masked
        velocity = np.empty(self.n)
        power = np.full(self.n, np.nan)  # P+ over the period [W], only where the objective reads it
        # copies at the same control step share the gait phase: one call per distinct step
        for step in np.unique(self.step_count):
            idx = np.flatnonzero(self.step_count == step)
            x, v = self.x[idx], self.v[idx]
            xc0 = x.mean(axis=1)
            step0 = int(step) * self.period_steps
            energy = np.zeros((idx.size, kernels.N_ENERGY)) if self.reward.needs_energy else None
            xc = self.sim.advance(
                x, v, active[idx], step0, self.period_steps, np.array([self.period_steps]), energy, step0
            )
            self.x[idx] = x
            self.v[idx] = v
            velocity[idx] = (xc[:, 0] - xc0) / self.period
            if energy is not None:
                power[idx] = energy[:, kernels.E_POS] / self.period_steps
        self.step_count += 1
        d = self.model.dynamics
        # COT only where the objective reads it (study and speed do not: every step of the study's runs)
        cot = cost_of_transport(power, velocity, (self.model.n + 1) * d.m, d.g) if self.reward.needs_energy else np.nan
        reward = self.reward.score(velocity, power, active.sum(axis=1), cot).astype(np.float32)
        terminated = np.zeros(self.n, dtype=bool)
        return StepResult(reward, terminated, self.step_count >= self.time_limit, velocity, invalid, active)


class EarthwormEnv(CoreEnv):
    """The earthworm robot choosing its active actuators every control period (docs/model.md §5).

    ``gym.make("wormopt/Earthworm-v0", mask=[6, 7], n_segments=11, horizon=20, alpha=10, beta=0.33,
    objective="study", weight=0.0, control_period_cycles=1.0, sim={"warmup_cycles": 1})``: plain keywords,
    each optional (docs/model.md's defaults); ``model``, ``constraint`` and ``reward`` objects are accepted
    instead, for internal use.

    ## Observation: ``Box(2(N+1)+1,)`` float32, 25 for N = 11

    | index | meaning | unit |
    |---|---|---|
    | 0 .. N | ``u_i``: displacement of mass i relative to the centroid, minus its initial offset | m |
    | N+1 .. 2N+1 | ``x_i'``: velocity of mass i | m/s |
    | 2N+2 | centroid velocity | m/s |

    ## Actions: ``MultiDiscrete([2] * N)``; ``a_j = 1`` activates actuator j for the next period.
    Masked segments may only take 0 (``action_masks()``); if asked for 1 they stay off and the step's
    info has ``invalid_action: True``.

    ## Reward: the objective's score of the period (:mod:`wormopt.model.objective`): by default ``alpha v_t +
    beta n_t``, v_t the centroid velocity over the period, n_t active actuators; the energy objectives read
    the period's mean positive actuator power P+ and its cost of transport P+ / (M g v_t) (docs/model.md §9).

    ## Start: the chain at rest at its rest lengths (docs/model.md §1); there is no randomness.

    ## Episode end: never terminated; truncated after ``horizon`` periods (default 20).
    """

    def __init__(
        self,
        model: WormModel | None = None,
        constraint: Constraint | None = None,
        reward: Objective | None = None,
        control_period_cycles: float = 1.0,
        *,
        horizon: int = HORIZON,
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
        constraint = build_constraint(constraint, model.n, mask, None)
        if constraint.budget is not None:
            raise ConfigError(
                f"the paper env cannot hold budget={constraint.budget}: use wormopt/EarthwormPlacement-v0"
            )
        reward = build_reward(reward, alpha, beta, objective, weight)
        super().__init__(PaperCore(model, constraint, reward, 1, control_period_cycles, horizon))
