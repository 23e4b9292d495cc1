"""One env of a core's copy, gymnasium style, and the plain keywords ``gym.make`` passes to it."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from wormopt.env.core import BatchedCore, step_info
from wormopt.errors import ConfigError
from wormopt.model.constraint import Constraint
from wormopt.model.objective import Objective
from wormopt.model.params import Dynamics, Gait, SimSettings, WormModel


class CoreEnv(gym.Env):
    """A gymnasium env over a :class:`~wormopt.env.core.BatchedCore` of one copy.

    Contract (each subclass documents its own observation, actions, reward, start and end):

    - ``observation_space`` and ``action_space`` are the core's;
    - ``reset(seed=...)`` seeds ``self.np_random``, from which every random draw of the start comes;
    - ``step`` returns the core's reward, ``terminated`` (the MDP's own end) and ``truncated`` (the
      core's ``time_limit`` reached: the env truncates by itself, so ``gym.make`` adds no TimeLimit);
      the info has ``invalid_action``, ``configuration`` and, where measured, ``velocity`` [m/s];
    - ``action_masks()`` for sb3-contrib's MaskablePPO.
    """

    metadata = {"render_modes": []}

    def __init__(self, core: BatchedCore) -> None:
        if core.n != 1:
            raise ValueError(f"a single env needs a core of one copy, got {core.n}")
        self.core = core
        self.observation_space = core.observation_space
        self.action_space = core.action_space

    @property
    def time_limit(self) -> int:
        """Steps after which an episode is truncated."""
        return self.core.time_limit

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.core.reset(np.array([0]), self.np_random)
        return self.core.observe()[0], {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        result = self.core.step(np.asarray(action)[None])
        terminated, truncated = bool(result.terminated[0]), bool(result.truncated[0])
        return self.core.observe()[0], float(result.reward[0]), terminated, truncated, step_info(result, 0)

    def action_masks(self) -> np.ndarray:
        return self.core.action_masks()[0]


def build_model(
    model: WormModel | None,
    n_segments: int | None,
    dynamics: Mapping[str, Any] | None,
    gait: Mapping[str, Any] | None,
    sim: Mapping[str, Any] | None,
) -> WormModel:
    """``model`` as given, or the default model with plain overrides: ``n_segments`` and per-section
    field values (``sim={"warmup_cycles": 1}``). Both at once is an error."""
    plain = {"dynamics": dict(dynamics or {}), "gait": dict(gait or {}), "sim": dict(sim or {})}
    if n_segments is not None:
        plain["dynamics"]["n_segments"] = n_segments
    if model is not None:
        if any(plain.values()):
            raise ConfigError("give the env either model= or plain n_segments=/dynamics=/gait=/sim=, not both")
        return model
    for section, cls in (("dynamics", Dynamics), ("gait", Gait), ("sim", SimSettings)):
        unknown = sorted(set(plain[section]) - set(cls.__dataclass_fields__))
        if unknown:
            raise ConfigError(f"{section}={unknown} has unknown keys: allowed {', '.join(cls.__dataclass_fields__)}")
    return WormModel().with_(**{k: v for k, v in plain.items() if v})


def build_constraint(
    constraint: Constraint | None, n: int, mask: Iterable[int] | None, budget: int | None
) -> Constraint:
    """``constraint`` as given, or one of ``n`` segments from the plain ``mask`` (1-based) and ``budget``."""
    if constraint is not None:
        if mask is not None or budget is not None:
            raise ConfigError("give the env either constraint= or plain mask=/budget=, not both")
        if constraint.n_segments != n:
            raise ConfigError(f"constraint has {constraint.n_segments} segments but the model {n}")
        return constraint
    return Constraint(n, None if budget is None else int(budget), frozenset(int(s) for s in mask or ()))


def build_reward(
    reward: Objective | None,
    alpha: float | None,
    beta: float | None,
    objective: str | None = None,
    weight: float | None = None,
) -> Objective:
    """``reward`` as given, or docs/model.md's weights with the plain ``alpha`` [s/m] / ``beta`` replaced, and the
    plain ``objective`` name and ``weight`` lambda [m/s per W] (:mod:`wormopt.model.objective`)."""
    if reward is not None:
        if any(v is not None for v in (alpha, beta, objective, weight)):
            raise ConfigError("give the env either reward= or plain alpha=/beta=/objective=/weight=, not both")
        return reward
    default = Objective()
    return Objective(
        default.alpha if alpha is None else float(alpha),
        default.beta if beta is None else float(beta),
        default.name if objective is None else str(objective),
        default.weight if weight is None else float(weight),
    )
