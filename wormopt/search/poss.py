"""``poss``: POSS / GSEMO (Qian, Yu, Zhou 2015, "Subset selection by Pareto optimization"), which answers
every budget in one run.

Bi-objective over subsets of the free segments: maximise the score, minimise the number of active
segments. The archive holds the configurations no other simulated one dominates (at most one per size),
starting from none active. Each step picks an archive member uniformly, flips each free segment with
probability 1/(free segments) (standard bit mutation: masked segments are never touched) and, if no
member strictly dominates the child, adds it and drops the members it weakly dominates.

With a budget k, POSS's rule keeps only sizes below 2k: a larger child is rejected without simulation
(``rejected``). The configurations of other sizes are simulated and charged like any other
(``SearchProblem.evaluate(partial=True)``), but only exactly-k ones can be the answer: the run's answer is
the best exactly-k configuration simulated, which is the archive's member of size k whenever the archive
has one (POSS answers the best with at most k; here exactly k, as every other method). Without a budget
every size is allowed and the answer is the best of any size.

The front (``notes['front']``, written as front.csv) is the best configuration simulated of every size
met, ``pareto`` saying whether it is in the archive (a size whose best is beaten by a smaller
configuration is dominated and not). A repeated child costs nothing; ``patience`` consecutive children
without a new configuration (repeated or rejected) end the run (converged), and so does ``iterations``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from wormopt.config.method import MethodConf
from wormopt.model import configuration
from wormopt.search.problem import SearchProblem


def dominated(size: int, score: float, archive: dict[int, tuple[np.ndarray, float]]) -> bool:
    """Whether a member strictly dominates (size, score): no larger, no worse, and better in one."""
    return any(z <= size and s >= score and (z < size or s > score) for z, (_, s) in archive.items())


def front(problem: SearchProblem, archive: dict[int, tuple[np.ndarray, float]]) -> list[dict[str, Any]]:
    """The best simulated configuration of every size (ties: the first simulated), smallest size first."""
    best: dict[int, str] = {}
    for key, s in problem.score.items():  # in simulation order
        size = key.count(configuration.ACTIVE)
        if size not in best or s > problem.score[best[size]]:
            best[size] = key
    members = {configuration.format(row) for row, _ in archive.values()}
    return [
        {
            "budget": size,
            "config": key,
            "velocity_mps": problem.velocity[key],
            "score": problem.score[key],
            "pareto": key in members,
        }
        for size, key in sorted(best.items())
    ]


def run(problem: SearchProblem, conf: MethodConf, seed: int) -> None:
    """GSEMO steps until the problem stops the search, POSS converges or ``iterations`` are done."""
    p = conf.poss
    rng = np.random.default_rng(seed)
    budget = problem.constraint.budget
    free = np.flatnonzero(problem.free)
    limit = 2 * budget if budget is not None else free.size + 1  # sizes below it are kept
    notes = problem.notes
    notes.update(proposals=1, repeats=0, rejected=0)
    archive: dict[int, tuple[np.ndarray, float]] = {}
    try:
        empty = np.zeros(problem.n_segments, dtype=bool)
        archive[0] = (empty, float(problem.evaluate(empty, partial=True)[0]))
        stale = 0
        for _ in range(int(p.iterations)):
            if stale >= int(p.patience):
                return
            sizes = sorted(archive)
            parent = archive[sizes[int(rng.integers(len(sizes)))]][0]
            child = parent.copy()
            child[free[rng.random(free.size) < 1.0 / max(free.size, 1)]] ^= True
            notes["proposals"] += 1
            size = int(child.sum())
            if size >= limit:
                notes["rejected"] += 1
                stale += 1
                continue
            if problem.seen(child):
                notes["repeats"] += 1
                stale += 1
            else:
                stale = 0
            score = float(problem.evaluate(child, partial=True)[0])  # may raise StopSearch after recording
            if dominated(size, score, archive):
                continue
            for z in [z for z, (_, s) in archive.items() if z >= size and s <= score]:
                del archive[z]
            archive[size] = (child, score)
    finally:  # also when the cap ends the run: the front of everything simulated
        notes["front"] = front(problem, archive)
