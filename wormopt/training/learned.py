"""The learned configuration (docs/model.md §7) by sb3-contrib's masked evaluation; the watches' shared base
(:class:`Watch`), and the one-configuration watch that notes when training first reaches the oracle's optimum (or,
with the optimum unknown, only logs the learned configuration's velocity); a run's result fields of it."""

from __future__ import annotations

from abc import abstractmethod
from collections import Counter
from collections.abc import MutableMapping
from typing import Any

import gymnasium as gym
from sb3_contrib.common.maskable.evaluation import evaluate_policy
from stable_baselines3.common.callbacks import BaseCallback

from wormopt.config.resolve import Problem
from wormopt.mcap.schemas import TOPICS
from wormopt.model import configuration
from wormopt.model.gap import score_gap, unknown_gap, velocity_gap
from wormopt.model.objective import Objective
from wormopt.simulator.cache import VelocityCache
from wormopt.simulator.engine import Simulator
from wormopt.simulator.oracle import OracleTable
from wormopt.training.callbacks import NS_PER_TIMESTEP


def learned_configuration(model: Any, env: gym.Env) -> tuple[str, float]:
    """The deterministic masked policy's configuration and episode return on one episode of ``env``.

    paper: the configuration it applies most often over the episode (ties: the later one), the one it
    settles on. placement: the k segments it picks.
    """
    applied: list[str] = []

    def record(local: dict[str, Any], _: dict[str, Any]) -> None:
        applied.append(local["info"]["configuration"])

    returns, _ = evaluate_policy(
        model,
        env,
        n_eval_episodes=1,
        deterministic=True,
        use_masking=True,
        callback=record,
        return_episode_rewards=True,
        warn=False,
    )
    # placement passes through each partial set once and ends on the full one, so the rule holds there too
    counts = Counter(applied)
    top = max(counts.values())
    assert isinstance(returns, list)  # return_episode_rewards=True: one return per episode
    return next(c for c in reversed(applied) if counts[c] == top), float(returns[0])


def objective_fields(table: Any, learned: str, objective: Objective, known: bool = True) -> dict[str, Any]:
    """What the record of a learned configuration gains under ``objective``: its name and the score. Under an
    objective not ranked by velocity (the energy ones) and a ``known`` answer key also the oracle's best
    configuration by that objective (``oracle_config``, ``oracle_velocity_mps``, ``oracle_score``) and the score's
    gap (:func:`~wormopt.model.gap.score_gap`; ``gap_mps`` = its velocity minus the learned one's), in place
    of the velocity gap. ``table``: the constraint's :class:`~wormopt.simulator.oracle.OracleTable` (with
    ``known=False`` one holding at least the learned configuration)."""
    score = float(table.scores(objective)[table.row(learned)])
    out: dict[str, Any] = {"objective": objective.name, "score": score}
    if objective.ranks_velocity or not known:
        return out
    config, velocity, best = table.best(objective)
    out.update(oracle_config=config, oracle_velocity_mps=velocity, oracle_score=best, **score_gap(score, best))
    out["gap_mps"] = velocity - table.velocity(learned)  # one row looked up, no dict of every row
    return out


class Watch(BaseCallback):
    """What every watch does: after each update it checks the deterministic policy's choice and logs it as
    ``/train/eval`` (:meth:`check`); on resume it is fed an earlier life's messages (:meth:`replay`); at the end
    the run's result takes its fields (:meth:`result`). ``anytime``: its check is one configuration, the run's
    anytime curve (:class:`~wormopt.training.budget.EvaluationBudget`) and logged trajectory."""

    anytime = False

    def __init__(self, log: Any) -> None:
        super().__init__()
        self.log = log
        self.last_checked = -1  # a resumed run has checked its resume point already
        log.register("/train/eval", *TOPICS["/train/eval"])

    @abstractmethod
    def check(self, timesteps: int) -> None: ...

    @abstractmethod
    def replay(self, message: dict) -> None:
        """Feed one earlier life's ``/train/eval`` message (on resume)."""

    @abstractmethod
    def result(self) -> dict[str, Any]:
        """The run's result fields from the last check."""

    def _on_rollout_start(self) -> None:
        if self.model._n_updates > 0:
            self.check(self.num_timesteps)

    def _on_step(self) -> bool:
        return True


class OptimumWatch(Watch):
    """After every update, the deterministic policy's configuration and its velocity, logged as ``/train/eval``;
    remembers the first timestep that reached the optimum.

    Velocities come from ``table``, the oracle's answer key (exact: the same simulator; its
    :meth:`~wormopt.simulator.oracle.OracleTable.velocity_map` looks rows up, so a table of millions of rows makes no
    string per row); with no table (the answer key unknown) a cache of its own simulates the configurations the
    policy picks (not charged to training), each message leaves out the gap and says ``reached_optimum: null``
    (unknown) and ``first_reached`` stays None."""

    anytime = True

    def __init__(self, env: gym.Env, problem: Problem, table: OracleTable | None, objective: Objective, log: Any):
        super().__init__(log)
        self.env, self.problem, self.table, self.objective = env, problem, table, objective
        self.velocities: MutableMapping[str, float] = {} if table is None else table.velocity_map()
        self.optimum = None if table is None else table.optimum()[1]
        mask = problem.constraint.mask_vector()
        self.cache = VelocityCache(Simulator(problem.model, mask)) if table is None else None
        self.first_reached: int | None = None
        self.last_config: str | None = None  # the deterministic policy's configuration at last_checked

    def velocity(self, config: str) -> float:
        """The steady-state velocity [m/s] of ``config``: the table's, else simulated once by the cache."""
        if config not in self.velocities:
            if self.cache is None:
                raise KeyError(f"{config} is not in the oracle's table and the watch has no simulator")
            n = len(config)
            self.velocities[config] = float(self.cache.velocities(configuration.parse(config, n)[None])[0])
        return self.velocities[config]

    def check(self, timesteps: int) -> None:
        if timesteps == self.last_checked:
            return
        self.last_checked = timesteps
        config, ret = learned_configuration(self.model, self.env)
        self.last_config = config
        velocity = self.velocity(config)
        verdict = {"reached_optimum": None} if self.optimum is None else velocity_gap(velocity, self.optimum)
        if verdict["reached_optimum"] and self.first_reached is None:
            self.first_reached = timesteps
        self.log.write(
            "/train/eval",
            timesteps * NS_PER_TIMESTEP,
            {"timesteps": timesteps, "configuration": config, "return": ret, "velocity_mps": velocity, **verdict},
        )

    def replay(self, message: dict) -> None:
        self.last_checked, self.last_config = message["timesteps"], message["configuration"]
        self.velocities.setdefault(message["configuration"], message["velocity_mps"])  # no table: no re-run
        if message["reached_optimum"] and self.first_reached is None:
            self.first_reached = message["timesteps"]

    def result(self) -> dict[str, Any]:
        assert self.last_config is not None  # checked at the end
        return {
            **learned_fields(self.problem, self.last_config, self.table, self.objective),
            "timesteps_to_optimum": self.first_reached,
        }


def learned_fields(
    problem: Problem, learned: str, table: OracleTable | None, objective: Objective | None = None
) -> dict:
    """The learned configuration, its velocity by docs/model.md §4, the oracle optimum and the gap. The
    velocity is the oracle table's: the same steady-state simulation, already run for every allowed
    configuration (a test holds it equal to a fresh one). With no table (the answer key unknown) the
    configuration is simulated alone and the oracle's fields and the gap are None. With ``objective`` also
    its score; under an energy objective the gap is the score's (:func:`objective_fields`)."""
    active = configuration.parse(learned, problem.model.n)
    fields = {"config": learned, "pattern": configuration.pattern(active).words()}
    if table is None:
        steady = Simulator(problem.model, problem.constraint.mask_vector()).steady_state(active[None])
        alone = OracleTable.of(active[None], steady)
        velocity = float(alone.velocity_mps[0])
        unknown = {"oracle_config": None, "oracle_velocity_mps": None, **unknown_gap()}
        scored = {} if objective is None else objective_fields(alone, learned, objective, known=False)
        return {**fields, "velocity_mps": velocity, **unknown, **alone.energy(learned), **scored}
    i = table.row(learned)
    velocity = float(table.velocity_mps[i])
    best_config, best_velocity = table.optimum()
    return {
        **fields,
        "velocity_mps": velocity,
        "oracle_config": best_config,
        "oracle_velocity_mps": best_velocity,
        **table.energy(learned),
        **velocity_gap(velocity, best_velocity),
        **({} if objective is None else objective_fields(table, learned, objective)),
    }
