"""``greedy``: forward selection, then best-improvement local search until no move helps.

Forward selection starts from no active segment and adds, k times, the free segment that raises the
score most (ties: the lower segment). Under a budget the configurations it builds on the way have fewer
than k active segments; they are simulated and counted like any other (``partial``), but only
configurations with exactly k active can become the answer. Without a budget it adds while adding helps.
The local search then moves to the best neighbour (swaps under a budget; flips and swaps without one)
while that strictly improves the score, so it ends at a swap-local optimum.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from wormopt.config.method import MethodConf
from wormopt.search.moves import flips, neighbours
from wormopt.search.problem import SearchProblem


def forward_selection(problem: SearchProblem) -> np.ndarray:
    """The configuration (N,) built by adding the best segment one at a time."""
    c = problem.constraint
    free = problem.free
    current = np.zeros(c.n_segments, dtype=bool)
    if c.budget is None:  # add while adding helps: a climb whose moves only switch segments on
        return _climb(problem, current, lambda x: flips(x, free & ~x))
    for step in range(c.budget):
        cand = flips(current, free & ~current)  # each idle free segment switched on
        scores = problem.evaluate(cand, partial=step < c.budget - 1)
        current = cand[int(np.argmax(scores))]
    return current


def local_search(problem: SearchProblem, current: np.ndarray) -> np.ndarray:
    """Best-improvement descent from ``current`` (allowed) to a configuration no neighbour beats."""
    return _climb(problem, current, lambda x: neighbours(x, problem.constraint))


def _climb(problem: SearchProblem, current: np.ndarray, moves: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """Move to the best of ``moves(current)`` (M, N) while it strictly beats ``current``; stop when none does."""
    score = float(problem.evaluate(current)[0])
    while True:
        cand = moves(current)
        if len(cand) == 0:
            return current
        scores = problem.evaluate(cand)
        i = int(np.argmax(scores))
        if scores[i] <= score:
            return current
        current, score = cand[i], float(scores[i])


def run(problem: SearchProblem, conf: MethodConf, seed: int) -> None:
    """Deterministic (``seed`` unused): forward selection then local search, until it converges."""
    local_search(problem, forward_selection(problem))
