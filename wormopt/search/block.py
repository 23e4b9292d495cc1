"""``block``: the heuristic an engineer tries first, the best contiguous block, then swap local search.

Under a budget k: every run of k consecutive segments that crosses no masked segment (at most N - k + 1),
simulated in one batch; without a budget every such block of any length 1..N. From the best block
(ties: the first, head first) greedy's best-improvement local search (swaps under a budget, flips and
swaps without one: :func:`wormopt.search.greedy.local_search`) runs until no neighbour improves or the cap
ends it. If the mask leaves no k consecutive free segments, the local search starts from the first k free
segments instead. Deterministic: the seed is unused.
"""

from __future__ import annotations

import numpy as np

from wormopt.config.method import MethodConf
from wormopt.search.greedy import local_search
from wormopt.search.problem import SearchProblem


def blocks(free: np.ndarray, length: int) -> np.ndarray:
    """Every run of ``length`` consecutive free segments (B, N), by its first segment, head first."""
    n = free.size
    starts = [i for i in range(n - length + 1) if free[i : i + length].all()]
    out = np.zeros((len(starts), n), dtype=bool)
    for r, i in enumerate(starts):
        out[r, i : i + length] = True
    return out


def run(problem: SearchProblem, conf: MethodConf, seed: int) -> None:
    free, budget = problem.free, problem.constraint.budget
    lengths = [budget] if budget is not None else range(1, int(free.sum()) + 1)
    cand = np.concatenate([np.zeros((0, free.size), dtype=bool), *(blocks(free, length) for length in lengths)])
    if len(cand) == 0:  # the mask splits the free segments into runs shorter than k
        assert budget is not None
        cand = np.zeros((1, free.size), dtype=bool)
        cand[0, np.flatnonzero(free)[:budget]] = True
    scores = problem.evaluate(cand)
    local_search(problem, cand[int(np.argmax(scores))])
