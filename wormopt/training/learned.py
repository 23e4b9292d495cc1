"""The learned configuration (docs/model.md §7) by sb3-contrib's masked evaluation, and a callback that
watches when training first reaches the oracle's optimum (or, with the optimum unknown, only logs the
learned configuration's velocity)."""

from __future__ import annotations

from collections import Counter
from collections.abc import MutableMapping
from typing import Any

import gymnasium as gym
from sb3_contrib.common.maskable.evaluation import evaluate_policy
from stable_baselines3.common.callbacks import BaseCallback

from wormopt.mcap.schemas import TOPICS
from wormopt.model import configuration
from wormopt.model.gap import score_gap, velocity_gap
from wormopt.model.objective import Objective
from wormopt.simulator.cache import VelocityCache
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


class OptimumWatch(BaseCallback):
    """After every update, the deterministic policy's configuration and its velocity, logged as ``/train/eval``;
    remembers the first timestep that reached the optimum.

    ``velocities``: configuration -> m/s, the oracle table's (exact: the same simulator; its
    :meth:`~wormopt.simulator.oracle.OracleTable.velocity_map` looks rows up, so a table of millions of rows makes no
    string per row) or a dict; ``optimum``: its best
    velocity, or None when the answer key is unknown: then ``cache`` simulates the configurations the policy
    picks (its own cache, not charged to training), each message leaves out the gap and says
    ``reached_optimum: null`` (unknown) and ``first_reached`` stays None."""

    def __init__(
        self,
        env: gym.Env,
        velocities: MutableMapping[str, float],
        optimum: float | None,
        log: Any,
        cache: VelocityCache | None = None,
    ) -> None:
        super().__init__()
        self.env, self.velocities, self.optimum, self.log, self.cache = env, velocities, optimum, log, cache
        self.first_reached: int | None = None
        self.last_checked = -1  # a resumed run has checked its resume point already
        self.last_config: str | None = None  # the deterministic policy's configuration at last_checked
        log.register("/train/eval", *TOPICS["/train/eval"])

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

    def _on_rollout_start(self) -> None:
        if self.model._n_updates > 0:
            self.check(self.num_timesteps)

    def _on_step(self) -> bool:
        return True
