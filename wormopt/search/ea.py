"""``ea``: the (1+1) evolutionary algorithm for fixed-cardinality subset selection, with swap mutation.

One parent, a seeded uniformly random allowed configuration. Each step mutates it by s swaps (s distinct
active segments off, s distinct idle free ones on), so every offspring keeps the mask and exactly k active
by construction; without a budget the s moves are bit flips of distinct free segments. The offspring
replaces the parent if its score is at least the parent's (ties accepted: plateaus are crossed).

- ``standard``: s = 1 + Poisson(``rate``), the shifted form of standard bit mutation (Poisson(1) is the
  number of bits flipped at rate 1/n for large n; the shift skips the empty mutation, which costs a step).
- ``fast`` (Doerr, Le, Makhmara, Nguyen 2017, "Fast genetic algorithms"): s from the power law
  P(s) ~ s^-``beta`` on 1..s_max, s_max the most distinct swaps the parent allows; beta = 1.5 as they
  recommend. Large jumps stay likely enough to leave local optima that a single swap cannot.

An offspring already simulated costs nothing (its stored score decides); ``patience`` consecutive
repeats end the run (converged), and so does ``steps`` offspring. ``proposals`` and ``repeats`` go to
result.json (the start and every offspring; those already simulated): proposals = evaluations + repeats.
"""

from __future__ import annotations

import numpy as np

from wormopt.config.method import MethodConf
from wormopt.search.moves import most_moves, mutate, random_configuration
from wormopt.search.problem import SearchProblem


def power_law(s_max: int, beta: float, rng: np.random.Generator) -> int:
    """s in 1..s_max with P(s) proportional to s^-beta."""
    s = np.arange(1, max(s_max, 1) + 1)
    p = s ** -float(beta)
    return int(rng.choice(s, p=p / p.sum()))


def strength(conf: MethodConf, s_max: int, rng: np.random.Generator) -> int:
    """The number of swaps (or flips) of one mutation under ``conf.ea``'s variant."""
    e = conf.ea
    if e.variant == "fast":
        return power_law(s_max, e.beta, rng)
    return 1 + int(rng.poisson(e.rate))


def run(problem: SearchProblem, conf: MethodConf, seed: int) -> None:
    """Mutate, simulate if new, keep the better; until the problem stops the search or the EA converges."""
    e = conf.ea
    rng = np.random.default_rng(seed)
    budget = problem.constraint.budget
    notes = problem.notes
    notes.update(proposals=0, repeats=0)
    parent = random_configuration(problem.constraint, rng)
    notes["proposals"] += 1
    score = float(problem.evaluate(parent)[0])
    stale = 0
    for _ in range(int(e.steps)):
        s_max = most_moves(parent, problem.free, budget)
        if s_max == 0:  # nothing to move: the only allowed configuration
            return
        child = mutate(parent, problem.free, budget, strength(conf, s_max, rng), rng)
        notes["proposals"] += 1
        if problem.seen(child):
            notes["repeats"] += 1
            stale += 1
            if stale >= int(e.patience):
                return
        else:
            stale = 0
        s = float(problem.evaluate(child)[0])  # free for a repeat; may raise StopSearch after recording
        if s >= score:
            parent, score = child, s
