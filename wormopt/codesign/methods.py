"""The co-design methods. Each asks a :class:`~wormopt.codesign.evaluate.Designer` for points and is deterministic
per seed; the designer keeps the bill.

- ``nested``: CMA-ES (pycma) over the free keys scaled to [0, 1], from the config's own values; at every point the
  best placement (:meth:`Designer.best_at`). ``codesign.gaits`` points, rounded up to whole generations. With one
  free key (pycma needs two or more) scipy's bounded Brent search instead, at most ``codesign.gaits`` iterations.
- ``joint``: Optuna's TPE over the free keys and the placement (one categorical choice among the constraint's
  configurations), ask/tell, its first trial the config's own values; ``codesign.trials`` pairs.
- ``fixed``: the config's own values (docs/model.md §3's gait by default) and the best placement there: the baseline.
"""

from __future__ import annotations

from typing import Any, Callable

from wormopt.calibrate.space import Space
from wormopt.model import configuration

from .evaluate import Designer


def nested(designer: Designer, space: Space, x0: list[float], conf: Any, seed: int) -> None:
    import cma

    def loss(u: Any) -> float:
        return -designer.best_at(dict(zip(space.params, space.from_unit(u)))).score

    d = len(space.params)
    if d == 1:  # pycma does not do one dimension: bounded Brent over [0, 1] (deterministic), codesign.gaits at most
        from scipy.optimize import minimize_scalar

        minimize_scalar(lambda u: loss([u]), bounds=(0.0, 1.0), method="bounded", options={"maxiter": int(conf.gaits)})
        return
    options = {"bounds": [[0.0] * d, [1.0] * d], "seed": seed + 1, "verbose": -9, "maxfevals": int(conf.gaits)}
    es = cma.CMAEvolutionStrategy(space.to_unit(x0), float(conf.sigma0), options)  # seed + 1: pycma's 0 is random
    while not es.stop():
        population = es.ask()
        es.tell(population, [loss(u) for u in population])


def joint(designer: Designer, space: Space, x0: list[float], conf: Any, seed: int) -> None:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(direction="maximize", sampler=optuna.samplers.TPESampler(seed=seed))
    study.enqueue_trial(dict(zip(space.params, x0)))
    placement = designer.design.placement
    strings = [] if placement is not None else [configuration.format(c) for c in designer.constraint.configurations()]
    for _ in range(int(conf.trials)):
        trial = study.ask()
        values = {k: trial.suggest_float(k, lo, hi) for k, (lo, hi) in zip(space.params, space.bounds)}
        if placement is not None:
            point = designer.best_at(values)
        else:
            point = designer.pair(values, trial.suggest_categorical("config", strings))
        study.tell(trial, point.score)


def fixed(designer: Designer, space: Space, x0: list[float], conf: Any, seed: int) -> None:
    designer.best_at(dict(zip(space.params, x0)))


Method = Callable[[Designer, Space, list[float], Any, int], None]
METHODS: dict[str, Method] = {"nested": nested, "joint": joint, "fixed": fixed}
