"""``tpe``: Optuna's TPE sampler (a Bayesian method) driven by ask/tell, with an exact-k repair.

Every free segment is a categorical parameter {0, 1}. A suggestion with the wrong number of active
segments is repaired (random actives off or idle free segments on, seeded); the asked trial is then
marked failed and the repaired configuration added as a completed trial, so TPE only learns from
configurations the constraint allows. Repeated suggestions cost no evaluation; after ``patience``
consecutive trials without a new configuration the sampler has converged and the run ends.
"""

from __future__ import annotations

import warnings

import numpy as np
import optuna

from wormopt.config.method import MethodConf
from wormopt.search.moves import repair
from wormopt.search.problem import SearchProblem


def run(problem: SearchProblem, conf: MethodConf, seed: int) -> None:
    """One trial at a time (TPE conditions each suggestion on every result before it)."""
    t = conf.tpe
    c = problem.constraint
    rng = np.random.default_rng(seed)
    free = np.flatnonzero(problem.free)
    names = [f"s{j + 1}" for j in free]  # 1-based segment numbers, as users see them
    dist = optuna.distributions.CategoricalDistribution([0, 1])
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        sampler = optuna.samplers.TPESampler(
            seed=seed, n_startup_trials=int(t.n_startup_trials), multivariate=bool(t.multivariate)
        )
    study = optuna.create_study(direction="maximize", sampler=sampler)
    repeats = 0
    while repeats < int(t.patience):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            trial = study.ask({n: dist for n in names})
        raw = np.zeros(c.n_segments, dtype=bool)
        raw[free] = [bool(trial.params[n]) for n in names]
        active = repair(raw, c, rng)[0]
        repeats = repeats + 1 if problem.seen(active) else 0
        value = float(problem.evaluate(active)[0])  # may raise StopSearch, after recording
        if np.array_equal(active, raw):
            study.tell(trial, value)
            continue
        study.tell(trial, state=optuna.trial.TrialState.FAIL)
        params = {n: int(active[j]) for n, j in zip(names, free)}
        study.add_trial(optuna.trial.create_trial(params=params, distributions={n: dist for n in names}, value=value))
