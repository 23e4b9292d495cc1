"""``exhaustive``: the oracle as a method, every allowed configuration in enumeration order, its cost
counted like any other method's."""

from __future__ import annotations

from wormopt.config.method import MethodConf
from wormopt.search.problem import SearchProblem

BATCH = 256  # configurations per simulator call


def run(problem: SearchProblem, conf: MethodConf, seed: int) -> None:
    """Evaluate the constraint's configurations in the oracle's order (``seed`` is unused: deterministic)."""
    configs = problem.constraint.configurations()
    for start in range(0, len(configs), BATCH):
        problem.evaluate(configs[start : start + BATCH])
