"""From a composed config to the validated objects the work needs: the model and the constraint."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wormopt.config.schema import WormoptConf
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
