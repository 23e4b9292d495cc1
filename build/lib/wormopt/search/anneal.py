"""``anneal``: simulated annealing with moves that keep the constraint.

A move swaps a random active segment with a random idle free one (the budget stays exact); without a
budget it toggles one random free segment half of the time instead, so the number of active segments can
change. Metropolis acceptance at temperature T [units of the score, m/s for velocity], cooled
geometrically from ``t_start`` to ``t_end`` over ``steps`` proposals. Proposals already simulated cost
nothing, so ``max_evaluations`` usually ends the run.
"""

from __future__ import annotations

import math

import numpy as np

from wormopt.config.method import MethodConf
from wormopt.search.moves import random_configuration
from wormopt.search.problem import SearchProblem


def propose(current: np.ndarray, free: np.ndarray, budget: int | None, rng: np.random.Generator) -> np.ndarray:
    """A random neighbour (N,) of ``current``; returns ``current`` itself if it has none."""
    out = current.copy()
    on, off = np.flatnonzero(current), np.flatnonzero(free & ~current)
    if budget is None and (rng.random() < 0.5 or on.size == 0 or off.size == 0):
        idx = np.flatnonzero(free)
        if idx.size:
            out[rng.choice(idx)] ^= True
        return out
    if on.size and off.size:
        out[rng.choice(on)], out[rng.choice(off)] = False, True
    return out


def run(problem: SearchProblem, conf: MethodConf, seed: int) -> None:
    """Anneal from a seeded random allowed configuration."""
    a = conf.anneal
    rng = np.random.default_rng(seed)
    c = problem.constraint
    current = random_configuration(c, rng)
    score = float(problem.evaluate(current)[0])
    ratio = a.t_end / a.t_start
    for step in range(int(a.steps)):
        t = a.t_start * ratio ** (step / max(int(a.steps) - 1, 1))
        cand = propose(current, problem.free, c.budget, rng)
        s = float(problem.evaluate(cand)[0])
        if s >= score or rng.random() < math.exp((s - score) / t):
            current, score = cand, s
