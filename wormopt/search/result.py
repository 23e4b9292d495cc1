"""Running a method on a problem: the result, its anytime curve as CSV, and the gap to the oracle."""

from __future__ import annotations

import io
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Optional

from wormopt.config.method import METHOD_NAMES, SEARCH_METHODS, MethodConf, check
from wormopt.errors import ConfigError
from wormopt.model import configuration
from wormopt.model.gap import score_gap, velocity_gap
from wormopt.record.curves import FRONT_COLUMNS, SEARCH_ANYTIME_COLUMNS
from wormopt.search import anneal, block, ea, exhaustive, ga, greedy, nevergrad_search, poss, random_search, tpe
from wormopt.search.problem import AnytimeRow, SearchProblem, StopSearch

Method = Callable[[SearchProblem, MethodConf, int], None]
METHODS: dict[str, Method] = {
    "random": random_search.run,
    "greedy": greedy.run,
    "anneal": anneal.run,
    "ga": ga.run,
    "tpe": tpe.run,
    "exhaustive": exhaustive.run,
    "nevergrad": nevergrad_search.run,
    "ea": ea.run,
    "poss": poss.run,
    "block": block.run,
}


@dataclass(frozen=True)
class SearchResult:
    """What a search found and what it cost. Velocities in m/s, wall time in s."""

    method: str
    seed: int
    best_config: str
    best_velocity_mps: float
    evaluations: int  # distinct configurations simulated
    cycles: int  # gait cycles behind them
    wall_s: float
    max_evaluations: int
    stop: str  # 'max_evaluations', 'complete' (every allowed configuration seen) or 'converged'
    rows: list[AnytimeRow] = field(default_factory=list)
    objective: str = "speed"  # the objective searched (wormopt.model.objective)
    best_score: float = math.nan  # the best configuration's score under it (NaN: nothing allowed evaluated)
    notes: dict[str, Any] = field(default_factory=dict)  # the method's own report (counts; poss's front)

    def evaluations_to(self, config: str) -> Optional[int]:
        """Evaluations after which ``config`` was first the best so far (None if never)."""
        return next((r.evaluations for r in self.rows if r.best_config == config), None)


def search(problem: SearchProblem, conf: MethodConf, seed: int) -> SearchResult:
    """Run method ``conf.name`` on ``problem`` with ``seed``; ConfigError (one line) on bad settings."""
    check(conf, problem.constraint)
    if conf.name not in SEARCH_METHODS:
        raise ConfigError(
            f"method.name={conf.name!r} is a training method, not a search: choose one of {', '.join(SEARCH_METHODS)}"
        )
    if int(conf.max_evaluations) != problem.max_evaluations:
        raise ValueError(f"problem built for {problem.max_evaluations} evaluations, method asks {conf.max_evaluations}")
    return run_search(problem, conf.name, seed, lambda: METHODS[conf.name](problem, conf, int(seed)))


def run_search(
    problem: SearchProblem, method: str, seed: int, body: Callable[[], None], notes: Optional[dict[str, Any]] = None
) -> SearchResult:
    """Run ``body`` (a method working on ``problem``) on a fresh clock until it returns (converged) or ends the
    search (:class:`StopSearch`), and what it found; ``notes`` go before the problem's own in the result's."""
    problem.start()
    stop = "converged"
    try:
        body()
    except StopSearch as done:
        stop = done.reason
    return SearchResult(
        method,
        int(seed),
        problem.best_config,
        problem.best_velocity,
        problem.evaluations,
        problem.cycles,
        problem.clock() - problem.t0,
        problem.max_evaluations,
        stop,
        list(problem.rows),
        problem.objective.name,
        problem.best_score if problem.best_config else math.nan,
        {**(notes or {}), **problem.notes},
    )


def anytime_csv(result: SearchResult) -> str:
    """The anytime curve, one row per distinct evaluation, columns SEARCH_ANYTIME_COLUMNS."""
    out = io.StringIO()
    out.write(",".join(SEARCH_ANYTIME_COLUMNS) + "\n")
    for r in result.rows:
        v = "" if math.isnan(r.best_velocity_mps) else f"{r.best_velocity_mps:.9g}"
        s = "" if math.isnan(r.best_score) else f"{r.best_score:.9g}"
        out.write(f"{r.evaluations},{r.cycles},{r.wall_s:.6f},{v},{r.best_config},{s}\n")
    return out.getvalue()


def front_csv(result: SearchResult) -> str:
    """POSS's front, one row per size (columns FRONT_COLUMNS); "" for a method without one."""
    if "front" not in result.notes:
        return ""
    out = io.StringIO()
    out.write(",".join(FRONT_COLUMNS) + "\n")
    for r in result.notes["front"]:
        out.write(f"{r['budget']},{r['config']},{r['velocity_mps']:.9g},{r['score']:.9g},{int(r['pareto'])}\n")
    return out.getvalue()


def summary(
    result: SearchResult, optimum: Optional[tuple[str, float]] = None, oracle_score: Optional[float] = None
) -> dict[str, Any]:
    """The fields a search adds to result.json; with the oracle's ``(config, velocity)`` also its optimum,
    the gap and the evaluations the search needed to first hold the optimal configuration.

    ``optimum`` is the fastest configuration under the objectives ranked by velocity (study, speed: the gap is
    the velocity gap). Under another objective it is the oracle's best configuration by that objective, and
    ``oracle_score`` its score: the gap is then the score's
    (:func:`~wormopt.model.gap.score_gap`, with ``gap_score`` in the objective's units and ``gap_mps``
    the velocity difference to that configuration)."""
    out: dict[str, Any] = {
        "method": result.method,
        "seed": result.seed,
        "config": result.best_config,
        "velocity_mps": None if math.isnan(result.best_velocity_mps) else result.best_velocity_mps,
        "evaluations": result.evaluations,
        "cycles": result.cycles,
        "wall_s": result.wall_s,
        "max_evaluations": result.max_evaluations,
        "stop": result.stop,
        "objective": result.objective,
        "score": None if math.isnan(result.best_score) else result.best_score,
        **result.notes,
    }
    if result.best_config:
        out["pattern"] = configuration.pattern(configuration.parse(result.best_config, len(result.best_config))).words()
    if optimum is not None:
        config, v_opt = optimum
        out.update(oracle_config=config, oracle_velocity_mps=v_opt)
        out.update(velocity_gap(result.best_velocity_mps, v_opt))
        if oracle_score is not None:
            out.update(oracle_score=oracle_score, **score_gap(result.best_score, oracle_score))
        out["evaluations_to_optimum"] = result.evaluations_to(config)
    return out


__all__ = [
    "METHODS",
    "METHOD_NAMES",
    "SearchResult",
    "anytime_csv",
    "front_csv",
    "search",
    "summary",
]
