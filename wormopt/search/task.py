"""A search of a problem by a method, and the oracle's optimum (the answer key) for the gap.

The runs layer writes what this returns: ``anytime_csv(result)`` as ``anytime.csv`` and the fields as
``result.json`` (with its provenance).
"""

from __future__ import annotations

from typing import Any, Callable

from wormopt.config.method import MethodConf, check
from wormopt.config.resolve import Problem
from wormopt.model.objective import Objective
from wormopt.search.problem import SearchProblem, velocity_problem
from wormopt.search.result import SearchResult, search, summary
from wormopt.simulator.answer import AnswerKeys
from wormopt.simulator.cache import VelocityCache
from wormopt.simulator.engine import Simulator
from wormopt.simulator.faults import failure_source

Searcher = Callable[[SearchProblem, MethodConf, int], SearchResult]
NO_ORACLE = dict.fromkeys(
    ("oracle_config", "oracle_velocity_mps", "gap", "gap_mps", "reached_optimum", "evaluations_to_optimum")
)


def search_and_compare(
    problem: Problem,
    method: MethodConf,
    objective: Objective,
    seed: int,
    keys: AnswerKeys,
    searcher: Searcher | None = None,
) -> tuple[SearchResult, dict[str, Any]]:
    """Run ``method`` on the problem's constraint with ``seed`` (by ``searcher``, a method from above this
    layer such as method=policy's, instead of :func:`search`), maximising ``objective`` (the one PPO's rewards
    use); returns the result and the fields of result.json. The search's cache starts empty, so its wall times and
    costs are honest; afterwards the answer key (not charged to the search) comes from the oracle's store, or is
    enumerated (and stored) within ``oracle.limit``; over it, with nothing stored, the oracle's fields are None."""
    check(method, problem.constraint)
    cache = VelocityCache(Simulator(problem.model, problem.constraint.mask_vector()))
    searched = velocity_problem(problem.model, problem.constraint, method.max_evaluations, objective, cache)
    result = (search if searcher is None else searcher)(searched, method, seed)
    table = keys.of(problem.model, problem.constraint)
    optimum, oracle_score = None, None
    if table is not None and objective.ranks_velocity:
        optimum = table.optimum()
    elif table is not None:  # an energy objective: the gap is the score's, against the oracle's best by it
        failed = None
        if objective.needs_failures:  # the answer key's failures are looked up or simulated, not charged
            failed = failure_source(problem.model, problem.constraint, table, keys.store, keys.limit)
        config, velocity, oracle_score = table.best(objective, failed)
        optimum = (config, velocity)
    fields = {"status": "done", "constraint": problem.constraint.label, **summary(result, optimum, oracle_score)}
    if objective.needs_failures:  # the mean over failures, beside the worst (the score)
        fields["mean_failure_velocity_mps"] = searched.mean_failure.get(result.best_config)
    if optimum is None:  # unknown: the keys stay, empty, for readers of records
        fields.update(NO_ORACLE)
    return result, fields
