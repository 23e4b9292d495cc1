"""``random``: uniform allowed configurations without repetition, simulated in batches."""

from __future__ import annotations

import numpy as np

from wormopt.config.method import MethodConf
from wormopt.search.moves import random_configuration
from wormopt.search.problem import SearchProblem

ENUMERATE_LIMIT = 1 << 16  # up to this many configurations, a shuffled enumeration; above, rejection sampling


def run(problem: SearchProblem, conf: MethodConf, seed: int) -> None:
    """Evaluate configurations in a seeded uniformly random order until the problem stops the search."""
    rng = np.random.default_rng(seed)
    batch = int(conf.random.batch_size)
    if problem.n_configurations <= ENUMERATE_LIMIT:
        order = problem.constraint.configurations()[rng.permutation(problem.n_configurations)]
        for start in range(0, len(order), batch):
            problem.evaluate(order[start : start + batch])
        return
    while True:  # a huge space: repeats are rare, and the problem ends the loop at max_evaluations
        rows: list[np.ndarray] = []
        keys: set[bytes] = set()
        while len(rows) < batch:
            row = random_configuration(problem.constraint, rng)
            if not problem.seen(row) and row.tobytes() not in keys:
                rows.append(row)
                keys.add(row.tobytes())
        problem.evaluate(np.array(rows))
