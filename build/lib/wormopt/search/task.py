"""A search from a composed config: the problem, the method, and the oracle's optimum for the gap.

The runs layer writes what this returns: ``anytime_csv(result)`` as ``anytime.csv`` and the fields as
``result.json`` (with its provenance).
"""

from __future__ import annotations

from typing import Any

from wormopt.config.method import check, from_cfg
from wormopt.config.problem import Problem
from wormopt.config.schema import WormoptConf
from wormopt.search.problem import count_configurations, velocity_problem
from wormopt.search.run import SearchResult, search, summary
from wormopt.simulator import oracle

ORACLE_LIMIT = 1 << 16  # the oracle enumerates at most this many configurations for the gap (2^11 = 2048)


def search_from_cfg(cfg: WormoptConf) -> tuple[SearchResult, dict[str, Any]]:
    """Run ``cfg.method`` on ``cfg``'s constraint with ``cfg.seed``; returns the result and the fields of
    result.json. The search simulates with its own cache, so its wall times are honest; the oracle runs
    afterwards (not charged to the search) whenever it can enumerate the constraint."""
    problem = Problem.from_cfg(cfg)
    method = from_cfg(cfg)
    check(method, problem.constraint)
    result = search(velocity_problem(problem.model, problem.constraint, method.max_evaluations), method, cfg.seed)
    optimum = None
    if count_configurations(problem.constraint) <= ORACLE_LIMIT:
        optimum = oracle.enumerate_velocities(problem.model, problem.constraint).optimum()
    fields = {"status": "done", "constraint": problem.constraint.label, **summary(result, optimum)}
    return result, fields
