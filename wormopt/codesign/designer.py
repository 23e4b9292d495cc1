"""What a design point costs and scores: the best placement at a point of the free keys (nested, fixed), or one
(placement, point) pair (joint, recovery).

One currency for every method: ``evaluations`` are the distinct (placement, point) pairs simulated, failed
configurations included under fault_tolerant (docs/model.md §10), and ``cycles`` the gait cycles behind them
(warm-up + measured, per pair). At a point the best placement is the oracle's table at that point where the
constraint allows at most ``oracle.limit`` configurations (every row charged), else the best of ``codesign.inner``
(its evaluations charged).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Callable, Optional

import numpy as np

from wormopt.calibrate.fit import PENALTY
from wormopt.calibrate.parameters import model_at
from wormopt.config.method import MethodName
from wormopt.config.resolve import Problem
from wormopt.errors import PhysicsError
from wormopt.model import configuration
from wormopt.model.objective import failures
from wormopt.model.params import WormModel
from wormopt.simulator.answer import answer_key
from wormopt.simulator.engine import Simulator, sim_cycles
from wormopt.simulator.faults import FailureSimulator, failure_source
from wormopt.simulator.store import OracleStore

from .space import CodesignJob


@dataclass(frozen=True)
class Point:
    """One evaluated design: the free keys' ``values``, the placement ``config`` ("" where the point is not physical,
    then ``error`` says why and the score is -PENALTY), its velocity [m/s], P+ [W], COT [-] (NaN where v <= 0), the
    objective's score, and what it cost (pairs simulated for it, and their cycles); where it is the best of a whole
    table, the placements ranked next there (``codesign.candidates`` - 1 of them)."""

    values: dict[str, float]
    config: str
    velocity_mps: float
    power_w: float
    cost_of_transport: float
    score: float
    evaluations: int
    cycles: int
    error: Optional[str] = None
    runners_up: tuple[str, ...] = ()  # a whole table's next best placements there (nested polishes them)


class Designer:
    """Evaluates points for a method and keeps the bill: ``evaluations`` and ``cycles`` in all, ``points`` in the
    order asked (a point asked again is free). ``store``: oracle tables are read from and written to it (for the
    fixed gait's answer key; a method's continuous points are not worth storing)."""

    def __init__(self, job: CodesignJob, store: OracleStore | None = None) -> None:
        self.job, self.design, self.objective = job, job.design, job.objective
        self.limit, self.seed, self.store = job.answer_keys.limit, job.seed, store
        self.constraint = job.design.problem.constraint
        self.evaluations = 0
        self.cycles = 0
        self.points: list[Point] = []
        self._memo: dict[tuple, Point] = {}

    def model(self, values: dict[str, float]) -> WormModel:
        return model_at(self.design.problem.model, values)

    def best_at(self, values: dict[str, float]) -> Point:
        """The best placement at ``values`` (the fixed placement, failed or not, where there is one)."""
        if self.design.placement is not None:
            return self.pair(values, self.design.placement, self.design.failed)
        return self._charged(("best", *values.items()), lambda: self._best(values))

    def pair(self, values: dict[str, float], config: str, failed: Optional[int] = None) -> Point:
        """One placement ``config`` at ``values``, its segment ``failed`` (1-based) behaving as dynamics.masked_as
        says."""
        return self._charged(("pair", config, failed, *values.items()), lambda: self._pair(values, config, failed))

    def _charged(self, key: tuple, evaluate: Any) -> Point:
        if key in self._memo:
            point = replace(self._memo[key], evaluations=0, cycles=0)
        else:
            point = self._memo[key] = evaluate()
            self.evaluations += point.evaluations
            self.cycles += point.cycles
        self.points.append(point)
        return point

    def _penalty(self, values: dict[str, float], error: str, evaluations: int = 0, cycles: int = 0) -> Point:
        return Point(dict(values), "", math.nan, math.nan, math.nan, -PENALTY, evaluations, cycles, error)

    def _best(self, values: dict[str, float]) -> Point:
        try:
            model = self.model(values)
        except PhysicsError as exc:
            return self._penalty(values, str(exc))
        if self.constraint.count > self.limit:
            return self._searched(model, values)
        count = self.constraint.count
        try:
            table = answer_key(model, self.constraint, self.store, self.limit)
            assert table is not None  # within the limit
            fails: Any = None
            if self.objective.needs_failures and self.store is None:  # a method's point: simulated, charged
                fails = FailureSimulator(model, self.constraint.mask_vector())
            elif self.objective.needs_failures:  # the answer key: from the store where it holds them
                fails = failure_source(model, self.constraint, table, self.store, self.limit)
            config, velocity, score = table.best(self.objective, fails)
            runners_up = tuple(table.ranked(self.objective, fails, self.job.conf.candidates)[1:])
        except PhysicsError as exc:  # a placement collapses at this point: every row was simulated
            return self._penalty(values, str(exc), count, count * sim_cycles(model))
        extra = fails.simulated if isinstance(fails, FailureSimulator) else 0
        energy = table.energy(config)
        cot = energy["cost_of_transport"]
        return Point(
            dict(values),
            config,
            velocity,
            float(energy["power_w"] or 0.0),
            math.nan if cot is None else float(cot),
            score,
            count + extra,
            (count + extra) * sim_cycles(model),
            runners_up=runners_up,
        )

    def _searched(self, model: WormModel, values: dict[str, float]) -> Point:
        """Beyond the oracle: the best of ``codesign.inner`` at this point, charged its evaluations. The pretrained
        policy (``policy``, method.policy) reads the problem at this point: its gait and physics as the values set."""
        from wormopt.search.problem import SearchProblem, velocity_problem
        from wormopt.search.result import SearchResult
        from wormopt.search.result import search as classical

        method = self.job.inner
        search: Callable[[SearchProblem, Any, int], SearchResult] = classical
        if method.name == MethodName.policy:
            from wormopt.design.policy_search import searcher

            search = searcher(Problem(model, self.constraint), method, self.job.torch_threads)
        try:
            problem = velocity_problem(model, self.constraint, method.max_evaluations, self.objective)
            result = search(problem, method, self.seed)
        except PhysicsError as exc:
            return self._penalty(values, str(exc), method.max_evaluations, method.max_evaluations * sim_cycles(model))
        assert problem.states_fn is not None  # velocity_problem's cache
        steady = problem.states_fn(configuration.parse(result.best_config, model.n)[None])  # cached: free
        return Point(
            dict(values),
            result.best_config,
            result.best_velocity_mps,
            float(steady.power_w[0]),
            float(steady.cost_of_transport[0]),
            result.best_score,
            result.evaluations,
            result.cycles,
        )

    def _pair(self, values: dict[str, float], config: str, failed: Optional[int]) -> Point:
        try:
            model = self.model(values)
        except PhysicsError as exc:
            return self._penalty(values, str(exc))
        active = configuration.parse(config, model.n)
        masked = self.constraint.mask_vector()
        if failed is not None:  # the failed actuator is masked: it behaves as dynamics.masked_as says
            masked[failed - 1], active[failed - 1] = True, False
        try:
            steady = Simulator(model, masked).steady_state(active[None])
            fails, extra = None, 0
            if self.objective.needs_failures:
                source = FailureSimulator(model, masked)
                fails = failures(active[None], steady.velocity, source)
                extra = source.simulated
        except PhysicsError as exc:
            return self._penalty(values, str(exc), 1, sim_cycles(model))
        n = np.array([active.sum()])
        score = self.objective.score(steady.velocity, steady.power_w, n, steady.cost_of_transport, fails)
        return Point(
            dict(values),
            config,
            float(steady.velocity[0]),
            float(steady.power_w[0]),
            float(steady.cost_of_transport[0]),
            float(score[0]),
            1 + extra,
            (1 + extra) * sim_cycles(model),
        )
