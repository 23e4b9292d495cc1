"""``wormopt search``: one method under a cap of evaluations, as a run with a record.

A classical method (wormopt.config.method.SEARCH_METHODS) writes in its run directory:

- ``anytime.csv``: one row per distinct configuration simulated (evaluations, cycles, wall_s,
  best_velocity_mps, best_config), written atomically;
- ``search.mcap``: the same rows on ``/search/anytime``, logged at ``evaluations x 1 ms``
  (:data:`NS_PER_EVALUATION`, like training's ``timesteps x 1 ms``: Foxglove plots against evaluations
  and the file's times are the same for the same seed), then the best configuration's ``/worm/*``
  trajectory from that time on;
- ``result.json``: method, evaluations, cycles, max_evaluations, stop, config, velocity_mps and, when the
  oracle can enumerate the constraint, oracle_config, oracle_velocity_mps, gap, reached_optimum;
- ``front.csv`` (``method=poss``): the best configuration simulated of every size (``record.curves.FRONT_FILE``).

``method=ppo`` trains instead (``wormopt train`` with the same overrides); ``method=exhaustive`` with
``oracle.shards=n`` runs the oracle's shard ``oracle.shard`` of n instead, through the oracle's store (a
sweep over ``oracle.shard=0..n-1`` enumerates a large constraint on a cluster; ``wormopt oracle
oracle.shards=n`` merges the shards). A search is not resumable:
Ctrl-C or SIGTERM leave ``status: interrupted`` and the next run (or sweep job) starts it from zero;
searches are short. The oracle's answer key and the best configuration's trajectory are not charged.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from wormopt.config import enumeration
from wormopt.config.method import DESIGN_METHODS, TRAINING_METHODS, from_cfg
from wormopt.config.method import check as check_method
from wormopt.config.resolve import Problem
from wormopt.config.schema import WormoptConf
from wormopt.mcap import McapLog, write_trajectory
from wormopt.mcap.schemas import TOPICS
from wormopt.model import configuration
from wormopt.model.objective import Objective
from wormopt.record import record as records
from wormopt.record.curves import ANYTIME_FILE, FRONT_FILE
from wormopt.record.files import mcap_header, write_atomic
from wormopt.record.index import RunIndex
from wormopt.record.life import RunLife
from wormopt.record.record import RunRecord, Status
from wormopt.runs import parts

if TYPE_CHECKING:
    from wormopt.search.result import SearchResult
    from wormopt.search.task import Searcher

NS_PER_EVALUATION = 1_000_000  # /search/anytime log time per evaluation [ns]
MCAP_FILE = "search.mcap"
RECORD_FIELDS = ("status", "constraint", "seed")  # in search_and_compare's fields, but the record's own


def is_training(cfg: WormoptConf) -> bool:
    return from_cfg(cfg).name in TRAINING_METHODS


def is_oracle_shards(cfg: WormoptConf) -> bool:
    """``method=exhaustive`` with ``oracle.shards > 1``: the oracle's sharded enumeration, not a search
    (a shard with ``oracle.shard=i``, else the merge of the stored shards); its record is an oracle run's."""
    return from_cfg(cfg).name == "exhaustive" and enumeration.from_cfg(cfg).shards > 1


def command_of(cfg: WormoptConf) -> str:
    """The record's command of a job under ``cfg``: train, search, or oracle (sharded exhaustive)."""
    return "train" if is_training(cfg) else "oracle" if is_oracle_shards(cfg) else "search"


def check(cfg: WormoptConf) -> None:
    """Validate the problem and the method (training's checks for ``method=ppo``), before a run directory."""
    from wormopt.runs import train_task

    problem = Problem.from_cfg(cfg)
    check_method(from_cfg(cfg), problem.constraint)
    enumeration.from_cfg(cfg)  # the oracle's settings (every command reads the answer key)
    Objective.from_conf(cfg.reward)  # what the method maximises
    if is_training(cfg):
        train_task.check(cfg)
    elif from_cfg(cfg).name in DESIGN_METHODS:
        from wormopt.design import policy_search

        policy_search.check(from_cfg(cfg), problem)
    elif is_oracle_shards(cfg):
        from wormopt.runs import oracle_task

        oracle_task.check(cfg)


def search_from_cfg(cfg: WormoptConf, searcher: Searcher | None = None) -> tuple[SearchResult, dict[str, Any]]:
    """``cfg.method`` on ``cfg``'s problem with ``cfg.seed``, maximising ``cfg.reward``'s objective, compared with
    the answer key (:func:`wormopt.search.task.search_and_compare`); ``searcher`` replaces the classical search."""
    from wormopt.search.task import search_and_compare

    objective = Objective.from_conf(cfg.reward)
    keys = parts.answer_keys(cfg)
    return search_and_compare(Problem.from_cfg(cfg), from_cfg(cfg), objective, int(cfg.seed), keys, searcher)


def write_mcap(cfg: WormoptConf, problem: Problem, result: SearchResult, path: Path) -> int:
    """``/search/anytime`` rows and the best configuration's trajectory; returns the messages written."""
    with McapLog(path, **mcap_header(cfg)) as log:
        log.register("/search/anytime", *TOPICS["/search/anytime"])
        for r in result.rows:
            velocity = None if math.isnan(r.best_velocity_mps) else r.best_velocity_mps
            score = None if not math.isfinite(r.best_score) else r.best_score
            message = {
                "evaluations": r.evaluations,
                "cycles": r.cycles,
                "wall_s": r.wall_s,
                "best_velocity_mps": velocity,
                "best_score": score,
                "best_config": r.best_config,
            }
            log.write("/search/anytime", r.evaluations * NS_PER_EVALUATION, message)
        count = len(result.rows)
        if result.best_config:
            from wormopt.simulator.engine import Simulator

            active = configuration.parse(result.best_config, problem.model.n)
            traj, _ = Simulator(problem.model, problem.constraint.mask_vector()).trajectory(active)
            offset = result.evaluations * NS_PER_EVALUATION
            count += write_trajectory(log, traj, problem.model.dynamics.L0, offset_ns=offset)
    return count


def run(cfg: WormoptConf, run_dir: Path, index: RunIndex | None = None, progress: bool = True) -> RunRecord:
    """Search (or train, for ``method=ppo``; or the oracle's shard or merge, for ``method=exhaustive`` with
    ``oracle.shards > 1``) in ``run_dir``; returns the record as written."""
    if is_training(cfg):
        from wormopt.runs import train_task

        return train_task.run(cfg, run_dir, index, progress=progress)
    if is_oracle_shards(cfg):
        from wormopt.runs import oracle_task

        return oracle_task.run(cfg, Path(run_dir), index, progress=progress)
    from wormopt.search.result import anytime_csv, front_csv

    run_dir = Path(run_dir)
    problem = Problem.from_cfg(cfg)
    method = from_cfg(cfg)
    with RunLife(records.for_run("search", cfg, run_dir, problem.constraint), index) as life:
        life.update(method=method.name, max_evaluations=method.max_evaluations)
        # an interrupted search in this directory starts from zero: nothing of its files is kept
        for stale in (ANYTIME_FILE, MCAP_FILE, MCAP_FILE + ".part", FRONT_FILE):
            (run_dir / stale).unlink(missing_ok=True)
        try:
            result, fields = search_from_cfg(cfg, parts.searcher(cfg))
            write_atomic(run_dir / ANYTIME_FILE, anytime_csv(result))
            if front := front_csv(result):
                write_atomic(run_dir / FRONT_FILE, front)
                fields["front_file"] = FRONT_FILE
            messages = write_mcap(cfg, problem, result, run_dir / MCAP_FILE)
        except KeyboardInterrupt:  # Ctrl-C, or SIGTERM (record.life.Preempted): nothing to resume from
            return life.finish(Status.interrupted)
        for key in RECORD_FIELDS:
            fields.pop(key, None)
        return life.finish(Status.done, **fields, anytime=ANYTIME_FILE, mcap=MCAP_FILE, mcap_messages=messages)
