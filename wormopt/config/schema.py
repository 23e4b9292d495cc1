"""Typed schema behind ``conf/``: a wrong type or an unknown key fails at composition, before any work.

The physical sections reuse the model's own dataclasses, so docs/model.md's defaults live in one place.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Optional

from wormopt.config.calibrate import CalibrateConf, TargetConf
from wormopt.config.codesign import CodesignConf
from wormopt.config.enumeration import OracleConf
from wormopt.config.method import MethodConf
from wormopt.config.problem_family import PretrainConf, ProblemFamilyConf
from wormopt.errors import ConfigError
from wormopt.model.choice import Choice
from wormopt.model.objective import ObjectiveName
from wormopt.model.params import Dynamics, Gait, SimSettings


@dataclass
class MaskConf:
    """Unavailable segments, 1-based (``mask=center2`` is ``[6, 7]``)."""

    segments: List[int] = field(default_factory=list)


class EnvKind(Choice):
    """``env.kind``: which MDP trains (docs/model.md §5, 6); ``auto`` is placement with a budget, else paper."""

    auto = "auto"
    paper = "paper"
    placement = "placement"


@dataclass
class EnvConf:
    """docs/model.md §5 and 6. kind: auto (placement when a budget or budgets are set, else paper), paper, placement.

    budgets: one placement policy trained across these budgets (each episode draws its k from the list,
    seeded); [] trains the one ``budget``. Set one of ``budget`` and ``budgets``."""

    kind: EnvKind = EnvKind.auto
    horizon: int = 20  # control periods per paper episode
    control_period_cycles: float = 1.0  # gait periods per control period (paper)
    n_envs: int = 32  # copies stepped together in one simulator call
    vectorized: bool = True  # false: a DummyVecEnv of single envs (same transitions, slower)
    exploring_starts: float = 0.8  # placement, training only: chance an episode starts with one random pick
    budgets: List[int] = field(default_factory=list)  # placement across budgets, e.g. [1, 2, ..., 10]


def check_env(conf: EnvConf) -> None:
    """Raise :class:`ConfigError` (one line) for an ``env`` setting out of range; ``EnvSpec.from_cfg``
    (wormopt.config.resolve) checks the kind against the budget, wormopt.env.placement.check_budgets the budgets
    against the mask."""
    for key, low in (("horizon", 1), ("n_envs", 1)):
        value = getattr(conf, key)
        if value < low:
            raise ConfigError(f"env.{key}={value} must be >= {low}")
    if not conf.control_period_cycles > 0:
        raise ConfigError(f"env.control_period_cycles={conf.control_period_cycles} must be > 0")
    if not 0 <= conf.exploring_starts < 1:
        raise ConfigError(f"env.exploring_starts={conf.exploring_starts} must be in [0, 1)")


@dataclass
class RewardConf:
    alpha: float = 10.0  # weight of the velocity [s/m]
    beta: float = 0.33  # weight of the number of active actuators (the study's sign)
    # what is maximised: study, speed, cost_of_transport, speed_per_watt, speed_minus_power, fault_tolerant
    objective: ObjectiveName = ObjectiveName.study
    weight: float = 0.0  # lambda of speed_minus_power [m/s per W] (wormopt/model/objective.py)


class Regularizer(Choice):
    """What PPO's ``ent_coef`` term maximises (wormopt/training/regularizer.py)."""

    entropy = "entropy"
    log_barrier = "log_barrier"


class PolicyKind(Choice):
    """``ppo.policy``: dense layers over the observation (``mlp``) or per-segment features (``segments``, placement)."""

    mlp = "mlp"
    segments = "segments"


@dataclass
class PPOConf:
    """MaskablePPO settings; conf/ppo/paper.yaml documents each choice."""

    learning_rate: float = 1e-3  # actor
    critic_learning_rate: float = 1e-2
    gamma: float = 0.98
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    n_steps: int = 20
    batch_size: int = 128
    n_epochs: int = 10
    regularizer: Regularizer = Regularizer.log_barrier  # what ent_coef weights
    ent_coef: float = 0.03
    ent_coef_final: Optional[float] = 0.0  # linear schedule to this value; null = constant
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    shared_layers: List[int] = field(default_factory=lambda: [64])
    actor_layers: List[int] = field(default_factory=lambda: [64])
    critic_layers: List[int] = field(default_factory=lambda: [64])
    total_timesteps: int = 40000
    torch_threads: int = 1
    policy: PolicyKind = PolicyKind.mlp  # mlp: dense layers over the observation; segments: per segment (placement)
    segment_channels: int = 32  # segments policy: channels per segment
    segment_kernel: int = 5  # segments policy: convolution width along the body (odd)
    segment_depth: int = 2  # segments policy: convolutions; each sees (segment_kernel - 1) / 2 more segments per side
    init_from: Optional[str] = None  # a run directory (or model.zip) whose policy weights start this run


def check_ppo(conf: PPOConf) -> None:
    """Raise :class:`ConfigError` (one line) for a ``ppo`` setting out of range; the train task checks the rollout
    against ``env.n_envs`` and the policy against the env."""
    positive = ("learning_rate", "critic_learning_rate", "total_timesteps", "n_steps", "batch_size", "n_epochs",
                "torch_threads", "clip_range")  # fmt: skip
    for key, ok, allowed in (  # one table: every range and the words that name it
        *((key, getattr(conf, key) > 0, "> 0") for key in positive),
        ("gamma", 0 < conf.gamma <= 1, "in (0, 1]"),
        ("gae_lambda", 0 <= conf.gae_lambda <= 1, "in [0, 1]"),
        *((key, getattr(conf, key) >= 1, ">= 1") for key in ("segment_channels", "segment_depth")),
        ("segment_kernel", conf.segment_kernel >= 1 and conf.segment_kernel % 2 == 1, "odd and >= 1"),
    ):
        if not ok:
            raise ConfigError(f"ppo.{key}={getattr(conf, key)} must be {allowed}")


@dataclass
class WormoptConf:
    dynamics: Dynamics = field(default_factory=Dynamics)
    gait: Gait = field(default_factory=Gait)
    sim: SimSettings = field(default_factory=SimSettings)
    mask: MaskConf = field(default_factory=MaskConf)
    budget: Optional[int] = None  # exactly this many active actuators; null = any number
    seed: int = 0
    config: Optional[str] = None  # one configuration, head first, e.g. ....XXXXX.. (simulate)
    env: EnvConf = field(default_factory=EnvConf)
    reward: RewardConf = field(default_factory=RewardConf)
    ppo: PPOConf = field(default_factory=PPOConf)
    method: MethodConf = field(default_factory=MethodConf)  # ppo trains; the others search (wormopt/search)
    oracle: OracleConf = field(default_factory=OracleConf)  # the answer key: limit, disk store, shards
    resume: Optional[str] = None  # train: a run directory to continue
    force: bool = False  # sweep: run a job even if a done run with the same configuration exists
    animation: bool = True  # simulate: also write trajectory.mp4 and trajectory.gif (--no-animation: false)
    runs_root: str = "runs"  # where the index of runs lives (runs_root/index.jsonl); sweeps look for earlier runs there
    target: TargetConf = field(default_factory=TargetConf)  # calibrate: measured velocities to fit
    calibrate: CalibrateConf = field(default_factory=CalibrateConf)  # calibrate: what to fit and how
    problems: ProblemFamilyConf = field(default_factory=ProblemFamilyConf)  # pretrain: the family of problems
    pretrain: PretrainConf = field(default_factory=PretrainConf)  # pretrain: its pool of training problems
    codesign: CodesignConf = field(default_factory=CodesignConf)  # codesign: design variables, box, method


SCHEMA = "wormopt_schema"


def register() -> None:
    """Put the schema in Hydra's ConfigStore as ``wormopt_schema`` (conf/wormopt.yaml extends it), once: storing
    turns the dataclasses into a config node, about a fifth of a whole composition's time."""
    from hydra.core.config_store import ConfigStore

    store = ConfigStore.instance()
    if f"{SCHEMA}.yaml" not in store.repo:
        store.store(name=SCHEMA, node=WormoptConf)
