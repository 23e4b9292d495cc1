"""The optimisers: they only ask ``objective(point) -> loss`` and must be deterministic per seed.

scipy: every combination of option values in table order, each a bounded Nelder-Mead over the continuous
parameters scaled to the unit cube, started from the config's own values. optuna: one TPE sampler
(seeded) over continuous and categorical keys at once, its first trial the config's own values.
"""

from __future__ import annotations

from typing import Any, Callable

from wormopt.calibrate.parameters import Space
from wormopt.config.calibrate import CalibrateConf

Objective = Callable[[dict[str, Any]], float]


def initial_simplex(u0: list[float], step: float = 0.1) -> list[list[float]]:
    """u0 and one vertex per axis, ``step`` away inside the unit cube (d+1, d)."""
    out = [list(u0)]
    for i in range(len(u0)):
        v = list(u0)
        v[i] = v[i] + step if v[i] + step <= 1.0 else v[i] - step
        out.append(v)
    return out


def run_scipy(space: Space, objective: Objective, x0: list[float], settings: CalibrateConf) -> None:
    from scipy.optimize import minimize

    for combo in space.combinations():
        if not space.params:
            objective(dict(combo))
            continue

        def f(u: Any, combo: dict[str, str] = combo) -> float:
            return objective({**dict(zip(space.params, space.from_unit(u))), **combo})

        u0 = space.to_unit(x0)
        minimize(
            f,
            u0,
            method="Nelder-Mead",
            bounds=[(0.0, 1.0)] * len(u0),
            options={
                "maxfev": int(settings.max_evals),
                "xatol": float(settings.xtol),
                "fatol": float(settings.ftol),
                "initial_simplex": initial_simplex(u0),
            },
        )


def run_optuna(space: Space, objective: Objective, start: dict[str, Any], settings: CalibrateConf, seed: int) -> None:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=seed))
    study.enqueue_trial(start)

    def trial_objective(trial: Any) -> float:
        point: dict[str, Any] = {k: trial.suggest_float(k, lo, hi) for k, (lo, hi) in zip(space.params, space.bounds)}
        point.update({k: trial.suggest_categorical(k, list(v)) for k, v in zip(space.options, space.values)})
        return objective(point)

    study.optimize(trial_objective, n_trials=int(settings.max_evals), catch=())
