"""The search problem: a constraint, the steady state per configuration, the objective that scores it, and the
bookkeeping of a search's cost.

A search's cost is the number of distinct configurations whose steady-state velocity it had simulated
(``evaluations``) and the gait cycles behind them (``cycles``); asking again for a configuration already
seen is free. Methods only call :meth:`SearchProblem.evaluate`; it records the anytime curve (best so far
after every new evaluation) and ends the method by raising :class:`StopSearch` once ``max_evaluations``
distinct configurations were simulated or every allowed configuration was, which the runner catches.
Under ``fault_tolerant`` the configurations with one actuator failed are simulated too and charged like any other
(up to k more a configuration; one already simulated is free), and the cap still holds exactly.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable, Optional

import numpy as np

from wormopt.model import configuration
from wormopt.model.constraint import Constraint
from wormopt.model.objective import Objective
from wormopt.model.objective import failures as failure_stats
from wormopt.model.params import WormModel

Velocities = Callable[[np.ndarray], np.ndarray]  # active (B, N) bool -> (B,) steady-state velocity [m/s]
# active (B, N) bool -> steady states with ``velocity`` [m/s], ``power_w`` [W], ``cost_of_transport`` [-], each
# (B,): a VelocityCache's ``states``
States = Callable[[np.ndarray], Any]
SPEED = Objective(name="speed")  # the default: the steady-state velocity itself [m/s]


class StopSearch(Exception):
    """The search is over; ``reason`` is ``'max_evaluations'`` or ``'complete'`` (all configurations seen)."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


@dataclass(frozen=True)
class AnytimeRow:
    """The state of a search after its ``evaluations``-th distinct configuration."""

    evaluations: int
    cycles: int  # gait cycles simulated so far
    wall_s: float  # seconds since the search started
    best_velocity_mps: float  # velocity of the best allowed configuration so far (NaN before the first)
    best_config: str  # "" before the first allowed configuration
    best_score: float = math.nan  # its score under the problem's objective (NaN before the first)


class SearchProblem:
    """Maximise ``objective``'s score (:class:`~wormopt.model.objective.Objective`, default the velocity) over
    the configurations ``constraint`` allows.

    ``velocities`` maps configurations (B, N) bool to (B,) m/s (a :class:`VelocityCache` in production,
    anything deterministic in tests); ``states`` (optional, needed by objectives that read power or COT)
    maps them to steady states (:data:`States`) and is used instead when given; ``cycles_per_evaluation``
    gait cycles are charged per distinct configuration (warmup + measure). ``failures`` (needed by objectives
    that read failures) simulates failed configurations (:class:`~wormopt.simulator.faults.FailureSimulator`:
    ``key(row, segment)``, ``known`` and ``idle``) and is charged for each it simulates.
    """

    def __init__(
        self,
        constraint: Constraint,
        velocities: Velocities,
        max_evaluations: int,
        cycles_per_evaluation: int = 0,
        objective: Optional[Objective] = None,
        clock: Callable[[], float] = time.perf_counter,
        states: Optional[States] = None,
        failures: Any = None,
    ) -> None:
        if max_evaluations < 1:
            raise ValueError(f"max_evaluations must be >= 1, got {max_evaluations}")
        self.objective = objective or SPEED
        if self.objective.needs_energy and states is None:
            raise ValueError(f"objective {self.objective.name} reads power or COT: the problem needs states=")
        if self.objective.needs_failures and failures is None:
            raise ValueError(f"objective {self.objective.name} reads failed configurations: it needs failures=")
        self.failures = failures
        self.failure_only = 0  # failed configurations simulated that were never asked for themselves
        self.mean_failure: dict[str, float] = {}  # fault_tolerant: the mean velocity over failures, beside the score
        self.states_fn = states
        self.constraint = constraint
        self.velocities_fn = velocities
        self.max_evaluations = int(max_evaluations)
        self.cycles_per_evaluation = int(cycles_per_evaluation)
        self.clock = clock
        self.n_segments = constraint.n_segments
        self.free = ~constraint.mask_vector()  # (N,) True where a segment may be active
        self.n_configurations = constraint.count
        self.velocity: dict[str, float] = {}  # every configuration simulated, by string
        self.score: dict[str, float] = {}
        self.allowed_seen = 0  # simulated configurations the constraint allows (not greedy's partial ones)
        self.rows: list[AnytimeRow] = []
        self.notes: dict[str, Any] = {}  # what a method reports beyond its cost (counts, POSS's front): result.json
        self.best_config = ""
        self.best_velocity = math.nan
        self.best_score = -math.inf
        self.start()

    def start(self) -> None:
        """Restart the wall clock (the runner calls it just before the method)."""
        self.t0 = self.clock()

    @property
    def evaluations(self) -> int:
        return len(self.velocity) + self.failure_only

    @property
    def cycles(self) -> int:
        return self.evaluations * self.cycles_per_evaluation

    @property
    def remaining(self) -> int:
        return self.max_evaluations - self.evaluations

    def seen(self, active: np.ndarray) -> bool:
        return configuration.format(active) in self.velocity

    def _check(self, row: np.ndarray, partial: bool) -> None:
        c = self.constraint
        if np.any(row & ~self.free):
            raise ValueError(f"configuration {configuration.format(row)} activates a masked segment")
        n = int(row.sum())
        if c.budget is not None and not (n == c.budget or partial):
            raise ValueError(f"configuration {configuration.format(row)} has {n} active segments, budget {c.budget}")

    def evaluate(self, active: np.ndarray, *, partial: bool = False) -> np.ndarray:
        """Scores (B,) of configurations (B, N) bool, simulating those not seen before in one call.

        ``partial=True`` also accepts configurations with another number of active segments than the budget
        (greedy's forward selection builds smaller ones, POSS's archive holds every size); they cost like any
        other but never become the best. A configuration that breaks the constraint otherwise (a masked
        segment, or another size without ``partial``) is a bug in the method: ValueError. Raises
        :class:`StopSearch` after recording once the budget of evaluations is spent: if a batch holds more
        new configurations than remain, only the first ones (in row order) are simulated.
        """
        active = np.atleast_2d(np.asarray(active, dtype=bool))
        if active.shape[1] != self.n_segments:
            raise ValueError(f"configurations must have {self.n_segments} segments, got {active.shape[1]}")
        for row in active:
            self._check(row, partial)
        keys = [configuration.format(row) for row in active]
        new: list[int] = []
        for i, k in enumerate(keys):
            if k not in self.velocity and all(keys[j] != k for j in new):
                new.append(i)
        if self.failures is None:
            truncated = len(new) > self.remaining
            new = new[: self.remaining]
        else:
            affordable = self._affordable(active, new)
            truncated, new = len(affordable) < len(new), affordable
        if new:
            v, power, cot = self._measure(active[new])
            n_active = active[new].sum(axis=1)
            fails = self._failures(active[new], v) if self.failures is not None else None
            scores = self.objective.score(v, power, n_active, cot, fails).tolist()
            if fails is not None:
                self.mean_failure.update(zip((keys[i] for i in new), fails.mean.tolist()))
            wall = self.clock() - self.t0
            for i, vel, s in zip(new, v.tolist(), scores):
                self._record(keys[i], active[i], vel, s, wall)
        if not truncated and self.allowed_seen == self.n_configurations:
            raise StopSearch("complete")  # nothing left to learn, even if the budget was spent just now
        if truncated or self.remaining == 0:
            raise StopSearch("max_evaluations")
        return np.array([self.score[k] for k in keys])

    def _affordable(self, active: np.ndarray, new: list[int]) -> list[int]:
        """The first of the ``new`` rows whose simulations, with those of their failures, fit in what remains."""
        planned: set[Any] = set()
        cost, out = 0, []
        for i in new:
            row = active[i]
            own = self.failures.key(row, -1)
            keys = {self.failures.key(np.where(np.arange(row.size) == j, False, row), j) for j in np.flatnonzero(row)}
            # in idle physics a configuration simulated (or planned) as another's failure costs nothing more itself
            extra = 1 - int(self.failures.idle and (own in self.failures.known or own in planned))
            extra += len(keys - planned - set(self.failures.known) - ({own} if self.failures.idle else set()))
            if cost + extra > self.remaining:
                break
            cost += extra
            planned |= keys | {own}
            out.append(i)
        return out

    def _failures(self, active: np.ndarray, velocity: np.ndarray) -> Any:
        """:class:`~wormopt.model.objective.Failures` of new configurations, charging the failed ones simulated."""
        fs = self.failures
        if fs.idle:  # a configuration simulated for itself is the failure of one with an actuator more: free
            for row, v in zip(active, velocity.tolist()):
                own = fs.key(row, -1)
                if own in fs.known:
                    self.failure_only -= 1  # charged as a failure before; from now on counted as itself
                fs.known[own] = v
        before = len(fs.known)
        out = failure_stats(active, velocity, fs)
        self.failure_only += len(fs.known) - before
        return out

    def _measure(self, active: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Velocity [m/s], P+ [W] and COT [-] (B,) of new configurations (B, N); NaN energy without ``states``."""
        if self.states_fn is None:
            v = np.asarray(self.velocities_fn(active), dtype=float).reshape(-1)
            return v, np.full(v.shape, np.nan), np.full(v.shape, np.nan)
        s = self.states_fn(active)
        v, power, cot = (np.asarray(a, dtype=float).reshape(-1) for a in (s.velocity, s.power_w, s.cost_of_transport))
        return v, power, cot

    def _record(self, key: str, row: np.ndarray, velocity: float, score: float, wall: float) -> None:
        n = int(row.sum())
        self.velocity[key] = velocity
        self.score[key] = s = float(score)
        if self.constraint.budget is None or n == self.constraint.budget:
            self.allowed_seen += 1
            if s > self.best_score:
                self.best_config, self.best_velocity, self.best_score = key, velocity, s
        best = self.best_score if self.best_config else math.nan
        self.rows.append(AnytimeRow(self.evaluations, self.cycles, wall, self.best_velocity, self.best_config, best))


def velocity_problem(
    model: WormModel,
    constraint: Constraint,
    max_evaluations: int,
    objective: Optional[Objective] = None,
    cache: Any = None,
    failures: Any = None,
) -> SearchProblem:
    """The production problem: docs/model.md §4's steady state (velocity, power, COT) from a :class:`VelocityCache`
    over a Simulator, scored by ``objective`` (default: the velocity).

    Pass ``cache`` to share one (e.g. with the oracle afterwards); the cost is still counted per distinct
    configuration this search asked for. Objectives that read failures get a
    :class:`~wormopt.simulator.faults.FailureSimulator` unless ``failures`` is given.
    """
    if cache is None:
        from wormopt.simulator.cache import VelocityCache
        from wormopt.simulator.engine import Simulator

        cache = VelocityCache(Simulator(model, constraint.mask_vector()))
    if failures is None and objective is not None and objective.needs_failures:
        from wormopt.simulator.faults import FailureSimulator

        failures = FailureSimulator(model, constraint.mask_vector())
    cycles = model.sim.warmup_cycles + model.sim.measure_cycles
    return SearchProblem(
        constraint, cache.velocities, max_evaluations, cycles, objective, states=cache.states, failures=failures
    )
