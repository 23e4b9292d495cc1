"""From the composed config to the typed parts the work below this layer takes, resolved once at a task's entry:
the problem, the env, PPO's settings, the method, the answer keys and the run's place (its new record and the
header of its logs). Below ``runs/`` only ``config/``, the model's physics sections (``WormModel.from_cfg``) and the
record's identity and log header (``record/settings.py``, ``records.for_run``, ``mcap_header``) read the composed
config (tests/test_layers.py).

Heavy layers (torch, via training and design) are imported inside the functions that need them, as the tasks do.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

from omegaconf import OmegaConf

from wormopt.config import enumeration, problem_family
from wormopt.config.codesign import CodesignConf
from wormopt.config.method import DESIGN_METHODS, MethodName, from_cfg
from wormopt.config.resolve import EnvSpec, Problem
from wormopt.config.schema import PPOConf, WormoptConf
from wormopt.model.objective import Objective
from wormopt.model.params import WormModel
from wormopt.record import record as records
from wormopt.record.files import mcap_header
from wormopt.simulator.answer import AnswerKeys
from wormopt.simulator.store import OracleStore

if TYPE_CHECKING:
    from wormopt.codesign.space import CodesignJob
    from wormopt.design.pretrain import PretrainingJob
    from wormopt.search.task import Searcher
    from wormopt.training.job import TrainingJob


def answer_keys(cfg: WormoptConf) -> AnswerKeys:
    """The oracle's store (``oracle.store``, else ``<runs_root>/oracle-store``) and ``oracle.limit``."""
    return AnswerKeys(OracleStore(enumeration.store_root(cfg)), enumeration.from_cfg(cfg).limit)


def ppo_settings(cfg: WormoptConf) -> PPOConf:
    """``cfg.ppo`` as the schema's dataclass (its Enums included)."""
    return cast(PPOConf, OmegaConf.to_object(cfg.ppo))


def _place(cfg: WormoptConf, command: str, run_dir: Path, problem: Problem | None) -> dict[str, Any]:
    return {
        "record": records.for_run(command, cfg, Path(run_dir), None if problem is None else problem.constraint),
        "log_header": mcap_header(cfg),
        "resume": cfg.resume is not None,
    }


def training_job(cfg: WormoptConf, run_dir: Path) -> TrainingJob:
    """``wormopt train`` (and a sweep's or ``method=ppo``'s training job) in ``run_dir``."""
    from wormopt.training.job import TrainingJob

    problem = Problem.from_cfg(cfg)
    return TrainingJob(
        ppo=ppo_settings(cfg),
        env=EnvSpec.from_cfg(cfg),
        problem=problem,
        max_evaluations=from_cfg(cfg).max_evaluations,
        answer_keys=answer_keys(cfg),
        **_place(cfg, "train", run_dir, problem),
    )


def pretraining_job(cfg: WormoptConf, run_dir: Path) -> PretrainingJob:
    """``wormopt pretrain`` in ``run_dir``: the family, the pool's size and the base model the pool is posed on."""
    from wormopt.design.pretrain import PretrainingJob

    return PretrainingJob(
        ppo=ppo_settings(cfg),
        env=EnvSpec.from_cfg(cfg),
        family=problem_family.from_cfg(cfg),
        pool=int(cfg.pretrain.pool),
        base=WormModel.from_cfg(cfg),
        reward=problem_family.PretrainReward(cfg.pretrain.reward),
        **_place(cfg, "pretrain", run_dir, None),
    )


def searcher(cfg: WormoptConf) -> Searcher | None:
    """method=policy's search (wormopt.design, above the search package); None for the classical methods."""
    method = from_cfg(cfg)
    if method.name not in DESIGN_METHODS:
        return None
    from wormopt.design import policy_search

    return policy_search.searcher(Problem.from_cfg(cfg), method, int(cfg.ppo.torch_threads))


def codesign_job(cfg: WormoptConf) -> CodesignJob:
    """``wormopt codesign``: the design (validated: one line, before a run directory), its settings, the objective,
    the answer keys, the grid's shard, and the search per point beyond the oracle's limit."""
    from wormopt.codesign.space import CodesignJob, build

    problem = Problem.from_cfg(cfg)
    objective = Objective.from_conf(cfg.reward)
    oracle = enumeration.from_cfg(cfg)
    conf = cast(CodesignConf, OmegaConf.to_object(cfg.codesign))
    method = from_cfg(cfg)
    design = build(problem, conf, method, oracle.limit)
    inner = replace(method, name=MethodName(conf.inner), max_evaluations=int(conf.inner_evaluations))
    shard = (int(oracle.shard or 0), int(oracle.shards)) if enumeration.is_sharded(oracle) else None
    threads = int(cfg.ppo.torch_threads)
    return CodesignJob(design, conf, objective, int(cfg.seed), answer_keys(cfg), shard, inner, threads)
