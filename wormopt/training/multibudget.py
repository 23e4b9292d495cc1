"""One placement policy across budgets (``env.budgets``, docs/model.md §6): the oracle per budget, and the
deterministic policy evaluated per budget after every update and at the end.

A run's ``result.json`` then holds ``per_budget``, one row per budget k in ``env.budgets`` order::

    {"budget": k, "config": "..XXXXXXXX.", "pattern": {...}, "velocity_mps": v, "oracle_config": ...,
     "oracle_velocity_mps": v_opt, "gap": 1 - v/v_opt (None where v_opt <= 0), "gap_mps": v_opt - v,
     "reached_optimum": bool, "timesteps_to_optimum": first update at the optimum (None: never)}

(``config`` is the deterministic policy's choice at the true start with k remaining; velocities [m/s]
are docs/model.md §4's, looked up in the oracle's table: the same simulator; a budget over ``oracle.limit`` with
nothing stored has its oracle fields, gap and reached_optimum None), with ``budgets``,
``budgets_at_optimum`` (how many rows reached it) and ``timesteps_to_optimum``, the first update at
which every budget was at its optimum.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from wormopt.config.resolve import Problem
from wormopt.env.placement import PlacementCore
from wormopt.model import configuration
from wormopt.model.constraint import Constraint
from wormopt.model.gap import unknown_gap, velocity_gap
from wormopt.model.objective import Objective
from wormopt.simulator.answer import AnswerKeys, progress_bar
from wormopt.simulator.cache import VelocityCache
from wormopt.simulator.engine import Simulator
from wormopt.simulator.oracle import OracleTable
from wormopt.training.callbacks import NS_PER_TIMESTEP
from wormopt.training.learned import Watch


def budget_tables(
    problem: Problem, budgets: Sequence[int], keys: AnswerKeys, progress: bool = False
) -> dict[int, OracleTable | None]:
    """The answer key of each budget under the problem's mask (stored, else enumerated within the oracle's limit,
    else None); ``progress`` shows a bar per enumeration on a terminal."""
    c = problem.constraint
    tables: dict[int, OracleTable | None] = {}
    for k in budgets:
        constraint = Constraint(c.n_segments, k, c.masked)
        with progress_bar(f"oracle {constraint.label}", progress) as bar:
            tables[k] = keys.of(problem.model, constraint, bar)
    return tables


def greedy_configurations(model: Any, core: PlacementCore) -> list[tuple[str, float]]:
    """The deterministic masked policy's configuration and episode return for each copy of ``core``,
    all copies rolled out together from the true start (copy b with budget ``core.budget[b]``).

    A copy whose episode ended gets an all-allowed mask for the policy (a masked-out row would have no
    action); its pick is not allowed by the core, so it is ignored."""
    done: dict[int, tuple[str, float]] = {}
    for _ in range(core.time_limit):
        masks = core.action_masks()
        masks[list(done)] = True
        actions, _ = model.predict(core.observe(), action_masks=masks, deterministic=True)
        result = core.step(actions)
        for b in np.flatnonzero(result.terminated):
            done[int(b)] = (configuration.format(result.active[b]), float(result.reward[b]))
        if len(done) == core.n:
            break
    return [done[b] for b in range(core.n)]


class BudgetsWatch(Watch):
    """After every update, the deterministic policy's configuration for each budget, logged as one
    ``/train/eval`` message per budget (with its ``budget``); remembers when each budget, and when all
    of them at once, first reached the optimum. The budgets are rolled out together, one policy call
    per pick, and read their velocities from a cache filled with the oracle's tables (no simulation)."""

    def __init__(self, reward: Objective, problem: Problem, tables: dict[int, OracleTable | None], log: Any) -> None:
        super().__init__(log)
        self.problem = problem
        self.tables = tables
        self.budgets = list(tables)
        # a budget whose answer key is unknown (None) simulates its picks here, once each, not charged
        known = VelocityCache(Simulator(problem.model, problem.constraint.mask_vector()))
        for table in tables.values():
            if table is not None:
                known.values.update(table.velocities())  # a dict of C(N, k) strings: small for placement's N
        self.known = known
        self.optima = {k: None if t is None else t.optimum() for k, t in tables.items()}
        self.core = PlacementCore(
            problem.model, problem.constraint, reward, len(self.budgets), known, 0.0, 0, self.budgets
        )
        self.latest: dict[int, tuple[int, str, bool]] = {}  # budget -> (timesteps, configuration, reached)
        self.first_reached: dict[int, int | None] = {k: None for k in self.budgets}
        self.first_all: int | None = None

    def learned(self) -> list[tuple[str, float]]:
        """Per budget (in ``budgets`` order): the deterministic policy's configuration and return."""
        everyone = np.arange(self.core.n)
        self.core.reset(everyone)
        self.core.budget[:] = self.budgets  # every budget once, from the true start
        self.core.remaining[:] = self.budgets
        return greedy_configurations(self.model, self.core)

    def _note(self, timesteps: int, budget: int, config: str, reached: bool) -> None:
        self.last_checked = timesteps
        self.latest[budget] = (timesteps, config, reached)
        if reached and self.first_reached[budget] is None:
            self.first_reached[budget] = timesteps
        now = [self.latest.get(k) for k in self.budgets]
        if self.first_all is None and all(e is not None and e[0] == timesteps and e[2] for e in now):
            self.first_all = timesteps

    def replay(self, message: dict) -> None:
        self._note(message["timesteps"], message["budget"], message["configuration"], bool(message["reached_optimum"]))

    def check(self, timesteps: int) -> None:
        if timesteps == self.last_checked:
            return
        for k, (config, ret) in zip(self.budgets, self.learned()):
            velocity = self.velocity(config)
            optimum = self.optima[k]
            # reached_optimum null: no answer key for this budget, never counted as reached
            verdict = {"reached_optimum": None} if optimum is None else velocity_gap(velocity, optimum[1])
            self.log.write(
                "/train/eval",
                timesteps * NS_PER_TIMESTEP,
                {
                    "timesteps": timesteps,
                    "budget": k,
                    "configuration": config,
                    "return": ret,
                    "velocity_mps": velocity,
                    **verdict,
                },
            )
            self._note(timesteps, k, config, bool(verdict["reached_optimum"]))

    def velocity(self, config: str) -> float:
        """The steady-state velocity [m/s] of ``config``: its budget's table, else simulated once."""
        return float(self.known.velocities(configuration.parse(config, self.problem.model.n)[None])[0])

    def per_budget(self) -> list[dict[str, Any]]:
        """One row per budget from the last check (the module docstring lists the fields)."""
        rows = []
        for k in self.budgets:
            config = self.latest[k][1]
            velocity = self.velocity(config)
            optimum = self.optima[k]
            best_config, best_velocity = (None, None) if optimum is None else optimum
            rows.append(
                {
                    "budget": k,
                    "config": config,
                    "pattern": configuration.pattern(configuration.parse(config, self.problem.model.n)).words(),
                    "velocity_mps": velocity,
                    "oracle_config": best_config,
                    "oracle_velocity_mps": best_velocity,
                    **(unknown_gap() if optimum is None else velocity_gap(velocity, optimum[1])),
                    "timesteps_to_optimum": self.first_reached[k],
                }
            )
        return rows

    def result(self) -> dict[str, Any]:
        """The multi-budget fields of the run's result."""
        rows = self.per_budget()
        return {
            "budgets": list(self.budgets),
            "per_budget": rows,
            "budgets_at_optimum": sum(bool(r["reached_optimum"]) for r in rows),  # None: unknown, not counted
            "timesteps_to_optimum": self.first_all,
        }
