"""The co-design methods. Each asks a :class:`~wormopt.codesign.designer.Designer` for points and is deterministic
per seed; the designer keeps the bill.

- ``nested``: at every point the best placement (:meth:`Designer.best_at`), over the free keys scaled to [0, 1]:
  the config's own values first, then ``codesign.gaits`` points: ``codesign.scan`` of them a scrambled Sobol scan
  (seeded), the rest CMA-ES (pycma) from the best of the start and the scan, restarted from the next best if it
  stops early (the last generation may overrun the count). With one free key (pycma needs two or more) a scan of
  a third of them, then scipy's bounded Brent search around the scan's best with the rest. Then the polish
  (:func:`polish`): the gait of each of ``codesign.candidates`` placements tuned with that placement fixed, one
  pair a point, and the best placement at the polished gait checked by a whole table.
- ``grid`` (:mod:`wormopt.codesign.grid`): the truth, every cell of a grid times every configuration.
- ``joint``: Optuna's TPE over the free keys and the placement (one categorical choice among the constraint's
  configurations), ask/tell, its first trial the config's own values; ``codesign.trials`` pairs.
- ``ga``: pymoo's mixed-variable GA over the same mixed space (real free keys, the placement one choice),
  seeded, population ``codesign.pop_size``, stopped after ``codesign.trials`` pairs asked.
- ``fixed``: the config's own values (docs/model.md §3's gait by default) and the best placement there: the baseline.
"""

from __future__ import annotations

from typing import Any, Callable

from wormopt.calibrate.parameters import Space
from wormopt.model import configuration

from .designer import Designer, Point


def nested(designer: Designer, space: Space, x0: list[float], conf: Any, seed: int) -> None:
    def loss(u: Any) -> float:
        return -designer.best_at(dict(zip(space.params, space.from_unit(u)))).score

    u0 = list(space.to_unit(x0))
    first = loss(u0)  # the start is a design too: the answer is never worse than the config's own values
    d = len(space.params)
    if d == 1:
        _scan_then_brent(loss, int(conf.gaits))
        polish(designer, space, conf, seed)
        return
    scan = _sobol_scan(loss, d, min(int(conf.scan), int(conf.gaits)), seed)
    left = int(conf.gaits) - len(scan)
    starts = sorted([(first, u0), *scan], key=lambda pair: pair[0])  # best first (ties: the start)
    start = 0
    while left > 0:  # CMA-ES from the best seen; a run that stops early restarts from the next best
        left -= _cma(loss, starts[start][1], float(conf.sigma0), left, seed + start)
        start = (start + 1) % len(starts)
    polish(designer, space, conf, seed)


def polish(designer: Designer, space: Space, conf: Any, seed: int) -> None:
    """Block-coordinate ascent on (placement, gait). The best placement at a gait is a maximum over placements, so
    the search above stops at a kink where the ranking changes, or short of a bound (docs/codesign.md). Each
    placement has a smooth landscape of its own, a pair a point where a whole table costs C(N, k): CMA-ES with the
    placement fixed (sigma0 / 4: at N = 11 a placement's peak in dphi is about 0.1 rad wide), ``codesign.polish``
    pairs, from where it was ranked. Candidates (``codesign.candidates``): half the best point's placement and its
    runners-up, then the best placements of the other points by score. Then a whole table at the best pair's gait:
    a placement better there is polished too, until the table agrees (the answer: the best point asked)."""
    if designer.design.placement is not None or int(conf.polish) == 0:
        return  # one placement: the search above already tuned its gait
    tables = sorted((p for p in designer.points if p.config), key=lambda p: -p.score)
    if not tables:
        return
    best, others = tables[0], [p.config for p in tables[1:]]
    half = max(1, int(conf.candidates) // 2)
    order = [best.config, *best.runners_up[: half - 1], *others, *best.runners_up[half - 1 :]]
    starts: dict[str, dict[str, float]] = {}
    for config in order:
        starts.setdefault(config, best.values if config in best.runners_up else _where(tables, config))
    queue = list(starts.items())[: int(conf.candidates)]
    done: set[str] = set()
    while queue:
        for config, values in queue:
            _tune(
                _pair_loss(designer, space, config), list(space.to_unit([values[k] for k in space.params])), conf, seed
            )
            done.add(config)
        best = max((p for p in designer.points if p.config), key=lambda p: p.score)
        check = designer.best_at(best.values)
        queue = [(check.config, check.values)] if check.config and check.config not in done else []


def _pair_loss(designer: Designer, space: Space, config: str) -> Callable[[Any], float]:
    def loss(u: Any) -> float:
        return -designer.pair(dict(zip(space.params, space.from_unit(u))), config).score

    return loss


def _where(points: list[Point], config: str) -> dict[str, float]:
    """The values of the best point whose placement is ``config``."""
    return next(p.values for p in points if p.config == config)


def _tune(loss: Callable[[Any], float], u0: list[float], conf: Any, seed: int) -> None:
    """``codesign.polish`` points of a local search from ``u0`` in [0, 1]^d: CMA-ES, or with one key Brent's
    bounded search within sigma0 of it."""
    n, sigma = int(conf.polish), float(conf.sigma0) / 4
    if len(u0) == 1:
        from scipy.optimize import minimize_scalar

        lo, hi = max(u0[0] - 2 * sigma, 0.0), min(u0[0] + 2 * sigma, 1.0)
        minimize_scalar(lambda u: loss([u]), bounds=(lo, hi), method="bounded", options={"maxiter": n})
        return
    _cma(loss, u0, sigma, n, seed)


def _cma(loss: Callable[[Any], float], u0: list[float], sigma: float, n: int, seed: int) -> int:
    """pycma's CMA-ES over [0, 1]^d from ``u0`` with step ``sigma``, seeded ``seed + 1`` (pycma's 0 is random),
    until it stops or has asked ``n`` points (its last generation may overrun); returns the points asked."""
    import cma
    import numpy as np

    d = len(u0)
    options = {"bounds": [[0.0] * d, [1.0] * d], "seed": seed + 1, "verbose": -9, "maxfevals": n}
    es = cma.CMAEvolutionStrategy(np.asarray(u0), sigma, options)
    asked = 0
    while not es.stop() and asked < n:
        population = es.ask()
        es.tell(population, [loss(u) for u in population])
        asked += len(population)
    return asked


def _sobol_scan(loss: Callable[[Any], float], d: int, n: int, seed: int) -> list[tuple[float, list[float]]]:
    """``n`` points of a scrambled Sobol sequence over [0, 1]^d (seeded), each with its loss: the global look
    CMA-ES lacks when every point costs a whole oracle table (a local search from one start settled in a poorer
    basin, docs/codesign.md)."""
    if n <= 0:
        return []
    import warnings

    from scipy.stats import qmc

    with warnings.catch_warnings():  # a count that is not a power of 2 loses some balance, not correctness
        warnings.simplefilter("ignore", UserWarning)
        points = qmc.Sobol(d, scramble=True, seed=seed).random(n)
    return [(loss(list(map(float, u))), list(map(float, u))) for u in points]


def _scan_then_brent(loss: Callable[[Any], float], gaits: int) -> None:
    """One free key (pycma needs two or more): a third of the points evenly over [0, 1], then scipy's bounded Brent
    search on the best one's neighbours with the rest (Brent alone finds the optimum near where it starts)."""
    from scipy.optimize import minimize_scalar

    scan = max(3, gaits // 3)
    grid = [i / (scan - 1) for i in range(scan)]
    values = [loss([u]) for u in grid]
    i = min(range(scan), key=lambda k: values[k])
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, scan - 1)]
    if gaits > scan:
        minimize_scalar(lambda u: loss([u]), bounds=(lo, hi), method="bounded", options={"maxiter": gaits - scan})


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


def ga(designer: Designer, space: Space, x0: list[float], conf: Any, seed: int) -> None:
    from pymoo.core.mixed import MixedVariableGA
    from pymoo.core.problem import ElementwiseProblem
    from pymoo.core.variable import Choice, Real
    from pymoo.optimize import minimize

    placement = designer.design.placement
    variables: dict[str, Any] = {k: Real(bounds=(lo, hi)) for k, (lo, hi) in zip(space.params, space.bounds)}
    if placement is None:
        variables["config"] = Choice(options=[configuration.format(c) for c in designer.constraint.configurations()])

    class Mixed(ElementwiseProblem):
        def __init__(self) -> None:
            super().__init__(vars=variables, n_obj=1)

        def _evaluate(self, x: dict[str, Any], out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
            values = {k: float(x[k]) for k in space.params}
            point = designer.best_at(values) if placement is not None else designer.pair(values, str(x["config"]))
            out["F"] = -point.score

    algorithm = MixedVariableGA(pop_size=int(conf.pop_size))
    minimize(Mixed(), algorithm, ("n_evals", int(conf.trials)), seed=seed, verbose=False)


def fixed(designer: Designer, space: Space, x0: list[float], conf: Any, seed: int) -> None:
    designer.best_at(dict(zip(space.params, x0)))


Method = Callable[[Designer, Space, list[float], Any, int], None]
METHODS: dict[str, Method] = {"nested": nested, "joint": joint, "ga": ga, "fixed": fixed}
