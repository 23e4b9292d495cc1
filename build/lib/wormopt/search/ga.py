"""``ga``: pymoo's genetic algorithm on a binary encoding, with a repair that keeps masks and exactly k.

Driven by ask/tell: pymoo proposes a population, :class:`SearchProblem` scores it (pymoo minimises
``-score``). Sampling draws uniform allowed configurations; uniform crossover and bit-flip mutation may
break the budget, and the repair restores it (masked segments off, random actives off or idle free
segments on), with its own generator seeded from the run's seed. Once the population has collapsed,
pymoo keeps breeding copies; ``patience`` generations without a new configuration end the run.
"""

from __future__ import annotations

import numpy as np
from pymoo.algorithms.soo.nonconvex.ga import GA
from pymoo.core.evaluator import Evaluator
from pymoo.core.problem import Problem
from pymoo.core.repair import Repair
from pymoo.core.sampling import Sampling
from pymoo.operators.crossover.ux import UniformCrossover
from pymoo.operators.mutation.bitflip import BitflipMutation
from pymoo.problems.static import StaticProblem

from wormopt.config.method import MethodConf
from wormopt.model.constraint import Constraint
from wormopt.search.moves import random_configuration, repair
from wormopt.search.problem import SearchProblem


class ConstraintRepair(Repair):
    """Rows of X (B, N) made allowed by :func:`wormopt.search.moves.repair`."""

    def __init__(self, constraint: Constraint, rng: np.random.Generator) -> None:
        super().__init__()
        self.constraint, self.rng = constraint, rng

    def _do(self, problem, X, **kwargs):
        return repair(np.asarray(X, dtype=bool), self.constraint, self.rng)


class ConstraintSampling(Sampling):
    """Uniform allowed configurations (B, N) from a seeded generator."""

    def __init__(self, constraint: Constraint, rng: np.random.Generator) -> None:
        super().__init__()
        self.constraint, self.rng = constraint, rng

    def _do(self, problem, n_samples, **kwargs):
        return np.array([random_configuration(self.constraint, self.rng) for _ in range(n_samples)])


def run(problem: SearchProblem, conf: MethodConf, seed: int) -> None:
    """Generations of pop_size until the problem stops the search or ``generations`` are done."""
    g = conf.ga
    rng = np.random.default_rng(seed)
    c = problem.constraint
    pop_size = int(min(g.pop_size, problem.n_configurations))  # duplicates are eliminated
    algorithm = GA(
        pop_size=pop_size,
        sampling=ConstraintSampling(c, rng),
        crossover=UniformCrossover(prob=g.crossover_prob),
        mutation=BitflipMutation(prob=g.mutation_prob, prob_var=1.0 / c.n_segments),
        repair=ConstraintRepair(c, rng),
        eliminate_duplicates=True,
    )
    encoding = Problem(n_var=c.n_segments, n_obj=1, xl=0, xu=1, vtype=bool)
    algorithm.setup(encoding, termination=("n_gen", int(g.generations)), seed=seed, verbose=False)
    stale = 0
    while algorithm.has_next() and stale < int(g.patience):
        pop = algorithm.ask()
        X = np.asarray(pop.get("X"), dtype=bool).reshape(-1, c.n_segments)
        before = problem.evaluations
        F = -problem.evaluate(X).reshape(-1, 1)
        Evaluator().eval(StaticProblem(encoding, F=F), pop)
        algorithm.tell(infills=pop)
        stale = stale + 1 if problem.evaluations == before else 0
