"""From a composed config to the validated objects the work needs: the problem (the model and the constraint) and
the training env. Below ``runs/`` the work takes these, not the composed config."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wormopt.config.schema import EnvKind, WormoptConf, check_env
from wormopt.errors import ConfigError
from wormopt.model import configuration
from wormopt.model.constraint import Constraint
from wormopt.model.objective import Objective
from wormopt.model.params import WormModel


@dataclass(frozen=True)
class Problem:
    model: WormModel
    constraint: Constraint

    @classmethod
    def from_cfg(cls, cfg: WormoptConf) -> Problem:
        """Validate physics and constraint; raises a WormoptError subclass with one line."""
        model = WormModel.from_cfg(cfg)
        budget = cfg.budget
        constraint = Constraint(
            model.n, None if budget is None else int(budget), frozenset(int(s) for s in cfg.mask.segments)
        )
        Objective.from_conf(cfg.reward).check_budget(constraint.budget)  # fault_tolerant refuses budget=1
        return cls(model, constraint)

    def parse_config(self, text: str) -> np.ndarray:
        """A configuration string checked against the constraint, as booleans (N,)."""
        active = configuration.parse(text, self.model.n)
        if not self.constraint.allows(active):
            raise ConfigError(f"config={text} violates the constraint {self.constraint.label}")
        return active


@dataclass(frozen=True)
class EnvSpec:
    """The training env a run asks for, resolved: ``kind`` is ``paper`` or ``placement`` (never ``auto``);
    ``budgets`` is ``env.budgets`` (one placement policy across them), () for a run of one budget or none."""

    kind: EnvKind
    budgets: tuple[int, ...]
    objective: Objective
    n_envs: int
    vectorized: bool
    exploring_starts: float  # placement, training only
    control_period_cycles: float  # paper
    horizon: int  # paper
    seed: int

    @classmethod
    def from_cfg(cls, cfg: WormoptConf) -> EnvSpec:
        """docs/model.md §5, 6: ``paper`` without a budget, ``placement`` with one or with ``env.budgets``, unless
        env.kind says; one-line ConfigError for a kind that contradicts the budget, an ``env`` value out of range or
        an invalid objective. The budgets are checked against the mask by the env (``env.placement``)."""
        env = cfg.env
        check_env(env)
        has_budget = cfg.budget is not None or len(env.budgets) > 0
        kind = EnvKind(env.kind)
        if kind == EnvKind.auto:
            kind = EnvKind.placement if has_budget else EnvKind.paper
        elif kind == EnvKind.paper and has_budget:
            raise ConfigError(
                "env.kind=paper cannot hold an exact budget: use env.kind=placement (or auto) with budget=k"
            )
        elif kind == EnvKind.placement and not has_budget:
            raise ConfigError("env.kind=placement needs budget=k")
        return cls(
            kind=kind,
            budgets=tuple(int(k) for k in env.budgets),
            objective=Objective.from_conf(cfg.reward),
            n_envs=int(env.n_envs),
            vectorized=bool(env.vectorized),
            exploring_starts=float(env.exploring_starts),
            control_period_cycles=float(env.control_period_cycles),
            horizon=int(env.horizon),
            seed=int(cfg.seed),
        )
