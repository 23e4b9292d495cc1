"""A search from a composed config: the problem, the method, and the oracle's optimum for the gap.

The runs layer writes what this returns: ``anytime_csv(result)`` as ``anytime.csv`` and the fields as
``result.json`` (with its provenance).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from wormopt.config.method import check, from_cfg
from wormopt.config.problem import Problem
from wormopt.config.schema import WormoptConf
from wormopt.model import configuration
from wormopt.model.constraint import Constraint
from wormopt.search.problem import count_configurations, velocity_problem
from wormopt.search.run import SearchResult, search, summary
from wormopt.simulator.cache import VelocityCache
from wormopt.simulator.engine import Simulator

ORACLE_LIMIT = 1 << 16  # the oracle enumerates at most this many configurations for the gap (2^11 = 2048)
NO_ORACLE = dict.fromkeys(
    ("oracle_config", "oracle_velocity_mps", "gap", "gap_mps", "reached_optimum", "evaluations_to_optimum")
)


def oracle_optimum(constraint: Constraint, cache: VelocityCache) -> tuple[str, float]:
    """The oracle's optimum (ties: first in enumeration order) from ``cache``, which simulates only the
    allowed configurations it has not seen yet (the same deterministic simulator: the same numbers)."""
    configs = constraint.configurations()
    velocities = cache.velocities(configs)
    i = int(np.argmax(velocities))
    return configuration.format(configs[i]), float(velocities[i])


def search_from_cfg(cfg: WormoptConf) -> tuple[SearchResult, dict[str, Any]]:
    """Run ``cfg.method`` on ``cfg``'s constraint with ``cfg.seed``; returns the result and the fields of
    result.json. The search's cache starts empty, so its wall times are honest; afterwards the oracle
    (not charged to the search) completes that cache whenever it can enumerate the constraint."""
    problem = Problem.from_cfg(cfg)
    method = from_cfg(cfg)
    check(method, problem.constraint)
    cache = VelocityCache(Simulator(problem.model, problem.constraint.mask_vector()))
    searched = velocity_problem(problem.model, problem.constraint, method.max_evaluations, velocities=cache.velocities)
    result = search(searched, method, cfg.seed)
    optimum = None
    if count_configurations(problem.constraint) <= ORACLE_LIMIT:
        optimum = oracle_optimum(problem.constraint, cache)
    fields = {"status": "done", "constraint": problem.constraint.label, **summary(result, optimum)}
    if optimum is None:  # too many configurations to enumerate: the keys stay, empty, for readers of records
        fields.update(NO_ORACLE)
    return result, fields
