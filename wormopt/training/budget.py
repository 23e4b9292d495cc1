"""PPO under a cap of evaluations, counted in the classical searches' units (wormopt.search.problem).

What training is charged for (only the simulations behind its rewards):

- placement: ``evaluations`` = distinct configurations whose steady-state velocity was simulated for a
  reward (the misses of the training env's :class:`VelocityCache`); ``cycles`` = evaluations x
  (warmup + measure) gait cycles, exactly as a search is charged.
- paper: the env simulates continuously and no configuration has a velocity of its own, so
  ``evaluations`` = distinct configurations applied (any copy, any control period) and ``cycles`` =
  control periods simulated across copies x ``env.control_period_cycles``, the gait cycles behind them.

Not charged: the deterministic policy's per-update check (:class:`OptimumWatch`, its own env and cache),
the oracle's answer key and the final trajectory.

The cap is exact: a guard in front of the simulator lets a step through while its new configurations fit
under ``method.max_evaluations``. A placement step with more new configurations than remain simulates the
first ones that fit (sorted, as the cache orders them) and raises :class:`CapReached`; a paper step that
would pass the cap is not simulated at all (a control period moves every copy together) and raises it.
A step that reaches the cap exactly ends training through the callback (``_on_step`` returns False).
Either way the partial rollout is not trained on, and ``train`` finishes the run as done with
``stop: max_evaluations``. The anytime curve (``anytime.csv``): after every per-update check of the
deterministic policy, the best velocity it has chosen so far against evaluations, cycles and wall time.
Placement also keeps the curve a search would report (``anytime_simulated.csv``, same columns): the best
configuration simulated for a reward so far, a row whenever a step's new configurations beat it (counted at the
end of that step's batch), so PPO can be read both as a policy and, more generously, as a search.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any, Callable, cast

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecEnvWrapper

from wormopt.config.resolve import EnvSpec, Problem
from wormopt.env.vec import BatchedVecEnv
from wormopt.model import configuration
from wormopt.record.curves import ANYTIME_COLUMNS, ANYTIME_FILE, SIMULATED_FILE
from wormopt.record.files import write_atomic, write_json

FILE = "budget.json"  # the counts at the last resume point, so a resumed run keeps charging the same set
Row = tuple[int, float, float, float, str]  # one row of ANYTIME_COLUMNS


class CapReached(Exception):
    """The next simulation would pass ``method.max_evaluations``: training stops here."""


def _cores(env: VecEnv) -> list[Any]:
    """The MDP cores behind ``env``: one for the batched env, one per copy for a DummyVecEnv."""
    while isinstance(env, VecEnvWrapper):  # the episode monitor over the batched env
        env = env.venv
    if isinstance(env, BatchedVecEnv):
        return [env.core]
    if isinstance(env, DummyVecEnv):
        return [cast(Any, e.unwrapped).core for e in env.envs]
    raise TypeError(f"cannot count the simulations of a {type(env).__name__}")


class EvaluationBudget(BaseCallback):
    """Counts what training simulates, stops it at ``max_evaluations`` and keeps the anytime curve.

    ``kind`` is ``placement`` or ``paper``; ``cycles_per_evaluation`` the gait cycles of one steady-state
    velocity (placement); ``control_period_cycles`` the gait cycles of one control period (paper).
    ``watch`` is the run's :class:`OptimumWatch` (read after it checks); ``clock`` gives seconds.
    """

    def __init__(
        self,
        kind: str,
        max_evaluations: int,
        cycles_per_evaluation: int,
        control_period_cycles: float,
        watch: Any = None,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        super().__init__()
        self.kind, self.max_evaluations = kind, int(max_evaluations)
        self.cycles_per_evaluation, self.control_period_cycles = int(cycles_per_evaluation), control_period_cycles
        self.watch, self.clock = watch, clock
        self.seen: set[str] = set()  # configurations charged
        self.periods = 0  # paper: control periods simulated, summed over copies
        self.rows: list[Row] = []
        self.best: tuple[float, str] | None = None  # (velocity [m/s], configuration) of the best check so far
        self.simulated_rows: list[Row] = []  # placement: a row per improvement of the best simulated configuration
        self.stop = "total_timesteps"
        self.observed_at = -1  # timesteps of the last row (a resumed life must not add its resume point again)
        self.t0, self.wall_before = clock(), 0.0  # wall_before: seconds of earlier lives (resume)
        self.saved: tuple[int, float | int] = (0, 0)  # (evaluations, cycles) at the last resume point

    @classmethod
    def for_training(
        cls,
        spec: EnvSpec,
        max_evaluations: int,
        problem: Problem,
        env: VecEnv,
        watch: Any,
        resume_dir: Path | None,
    ) -> EvaluationBudget:
        """The budget (``method.max_evaluations``) of a training run in the env ``spec``, its guard in front of
        ``env``; with ``resume_dir`` the counts of that run's last resume point."""
        sim = problem.model.sim
        cycles = sim.warmup_cycles + sim.measure_cycles
        budget = cls(spec.kind.value, max_evaluations, cycles, spec.control_period_cycles, watch)
        budget.guard(env)
        if resume_dir is not None:
            budget.load(resume_dir)
        return budget

    # -- cost ----------------------------------------------------------------------------------
    @property
    def evaluations(self) -> int:
        return len(self.seen)

    @property
    def cycles(self) -> float | int:
        if self.kind == "placement":
            return self.evaluations * self.cycles_per_evaluation
        c = self.periods * self.control_period_cycles
        return int(c) if float(c).is_integer() else c

    @property
    def remaining(self) -> int:
        return self.max_evaluations - self.evaluations

    def guard(self, env: VecEnv) -> None:
        """Put the counting guard in front of ``env``'s simulations (the cache or the paper step)."""
        done: set[int] = set()
        for core in _cores(env):
            target = core.cache if self.kind == "placement" else core
            if id(target) in done:  # DummyVecEnv copies share one cache
                continue
            done.add(id(target))
            if self.kind == "placement":
                core.cache.velocities = self._capped_velocities(core.cache.velocities)
            else:
                core.step = self._capped_step(core, core.step)

    def _capped_velocities(self, velocities: Callable[[np.ndarray], np.ndarray]) -> Callable:
        def capped(active: np.ndarray) -> np.ndarray:
            active = np.atleast_2d(np.asarray(active, dtype=bool))
            keys = [configuration.format(r) for r in active]
            new = sorted(set(keys) - self.seen)
            if len(new) > self.remaining:
                fit = new[: self.remaining]
                if fit:
                    got = velocities(np.array([configuration.parse(k, active.shape[1]) for k in fit]))
                    self.seen.update(fit)
                    self._simulated(dict(zip(fit, np.asarray(got, dtype=float).tolist())))
                self.stop = "max_evaluations"
                raise CapReached
            out = velocities(active)
            self.seen.update(new)
            fresh = set(new)
            self._simulated({k: v for k, v in zip(keys, np.asarray(out, dtype=float).tolist()) if k in fresh})
            return out

        return capped

    def _capped_step(self, core: Any, step: Callable[[np.ndarray], Any]) -> Callable:
        def capped(actions: np.ndarray) -> Any:
            wanted = np.asarray(actions).reshape(core.n, core.model.n).astype(bool)
            new = {configuration.format(r) for r in wanted & ~core.masked} - self.seen
            if len(new) > self.remaining:
                self.stop = "max_evaluations"
                raise CapReached
            out = step(actions)
            self.seen.update(new)
            self.periods += core.n
            return out

        return capped

    def _on_step(self) -> bool:
        if self.remaining <= 0:
            self.stop = "max_evaluations"
            return False
        return True

    # -- anytime curves --------------------------------------------------------------------------
    def _simulated(self, velocities: dict[str, float]) -> None:
        """A row of the simulated curve when the best of ``velocities`` (configurations just simulated ->
        velocity [m/s]) beats every configuration simulated before (ties: the earlier one stays)."""
        if not velocities:
            return
        config = max(velocities, key=lambda k: velocities[k])  # the first of equals
        best = self.simulated_rows[-1][3] if self.simulated_rows else -np.inf
        if velocities[config] > best:
            wall = self.wall_before + self.clock() - self.t0
            self.simulated_rows.append((self.evaluations, self.cycles, wall, velocities[config], config))

    def observe(self, timesteps: int) -> None:
        """Add a row if the watch has just checked the policy at ``timesteps``."""
        w = self.watch
        if w is None or w.last_checked != timesteps or w.last_config is None or timesteps == self.observed_at:
            return
        self.observed_at = timesteps
        v = float(w.velocities[w.last_config])
        if self.best is None or v > self.best[0]:
            self.best = (v, w.last_config)
        wall = self.wall_before + self.clock() - self.t0
        self.rows.append((self.evaluations, self.cycles, wall, self.best[0], self.best[1]))

    def _on_rollout_start(self) -> None:
        self.observe(self.num_timesteps)  # after OptimumWatch in the chain, before the resume point

    def csv(self, rows: list[Row] | None = None) -> str:
        """The policy's curve (or ``rows``), columns ANYTIME_COLUMNS (velocity in m/s, wall time in s)."""
        lines = [",".join(ANYTIME_COLUMNS)]
        for evaluations, cycles, wall, velocity, config in self.rows if rows is None else rows:
            lines.append(f"{evaluations},{cycles},{wall:.6f},{velocity:.9g},{config}")
        return "\n".join(lines) + "\n"

    def fields(self, at_resume_point: bool = False) -> dict[str, Any]:
        """What result.json gains: method, the cost, the cap and why training stopped. An interrupted run
        reports the cost at its last resume point, where it will continue (like its ``timesteps``)."""
        evaluations, cycles = self.saved if at_resume_point else (self.evaluations, self.cycles)
        return {
            "method": "ppo",
            "evaluations": evaluations,
            "cycles": cycles,
            "max_evaluations": self.max_evaluations,
            "stop": self.stop,
        }

    # -- resume ------------------------------------------------------------------------------------
    def save(self, run_dir: Path) -> None:
        """Write the counts at a resume point (called right after the checkpoint)."""
        state = {
            "seen": sorted(self.seen),
            "periods": self.periods,
            "wall_s": self.wall_before + self.clock() - self.t0,
            "rows": [list(r) for r in self.rows],
            "simulated_rows": [list(r) for r in self.simulated_rows],
            "observed_at": self.observed_at,
        }
        write_json(Path(run_dir) / FILE, state)
        self.saved = (self.evaluations, self.cycles)

    def load(self, run_dir: Path) -> None:
        """Continue from the counts of the last resume point (absent: an older run, counted from here)."""
        path = Path(run_dir) / FILE
        if not path.is_file():
            return
        state = json.loads(path.read_text())
        self.seen, self.periods = set(state["seen"]), int(state["periods"])
        self.wall_before, self.t0 = float(state["wall_s"]), self.clock()
        self.rows = [(int(e), c, float(w), float(v), str(b)) for e, c, w, v, b in state["rows"]]
        self.simulated_rows = [
            (int(e), c, float(w), float(v), str(b)) for e, c, w, v, b in state.get("simulated_rows", [])
        ]
        self.observed_at = int(state["observed_at"])
        self.saved = (self.evaluations, self.cycles)
        if self.rows:
            self.best = (self.rows[-1][3], self.rows[-1][4])

    def write_csv(self, run_dir: Path) -> list[Path]:
        """``anytime.csv`` and, for placement, ``anytime_simulated.csv`` in ``run_dir``."""
        paths = [write_atomic(Path(run_dir) / ANYTIME_FILE, self.csv())]
        if self.kind == "placement":
            paths.append(write_atomic(Path(run_dir) / SIMULATED_FILE, self.csv(self.simulated_rows)))
        return paths
