"""Typed settings of the ``method`` config group: which optimiser picks the configuration, and its budget
of evaluations (distinct configurations simulated). conf/method/*.yaml documents every value.

These dataclasses live in config (not in wormopt.search) so the schema can hold them without importing
the search code, which itself reads them.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any, Optional

from wormopt.config.compose import typed
from wormopt.errors import ConfigError
from wormopt.model.choice import Choice, unknown
from wormopt.model.constraint import Constraint


class MethodName(Choice):
    """``method.name``: PPO trains, the classical methods search (wormopt/search), a pretrained policy designs
    (wormopt/design, above training and search)."""

    ppo = "ppo"
    random = "random"
    greedy = "greedy"
    anneal = "anneal"
    ga = "ga"
    tpe = "tpe"
    exhaustive = "exhaustive"
    nevergrad = "nevergrad"
    ea = "ea"
    poss = "poss"
    block = "block"
    policy = "policy"


TRAINING_METHODS = (MethodName.ppo.value,)
DESIGN_METHODS = (MethodName.policy.value,)
SEARCH_METHODS = tuple(m for m in MethodName.values() if m not in TRAINING_METHODS + DESIGN_METHODS)
METHOD_NAMES = MethodName.values()


@dataclass
class RandomConf:
    batch_size: int = 16  # configurations simulated per batched call


@dataclass
class AnnealConf:
    """Geometric cooling from ``t_start`` to ``t_end`` [m/s of objective] over ``steps`` proposals."""

    t_start: float = 0.005
    t_end: float = 0.0001
    steps: int = 5000  # proposals; revisits cost nothing, so max_evaluations usually ends the run


@dataclass
class GAConf:
    pop_size: int = 20
    crossover_prob: float = 0.9
    mutation_prob: float = 0.2  # per-individual probability of the bit-flip mutation
    generations: int = 1000  # upper bound; max_evaluations usually ends the run
    patience: int = 5  # consecutive generations without a new configuration that end the run (converged)


@dataclass
class TPEConf:
    n_startup_trials: int = 10  # random trials before TPE models the good and bad configurations
    multivariate: bool = True  # joint density over segments (the optimum depends on pairs of segments)
    patience: int = 30  # consecutive trials without a new configuration that end the run (converged)


@dataclass
class NevergradConf:
    optimizer: str = "DiscreteOnePlusOne"  # a name in nevergrad's optimizer registry
    patience: int = 100  # consecutive repeated proposals that end the run (converged)
    lamarckian: bool = True  # tell a repaired proposal's score for the repair (else for the proposal as asked)


class EAVariant(Choice):
    """``method.ea.variant``: the (1+1) EA's mutation (EAConf)."""

    standard = "standard"
    fast = "fast"


EA_VARIANTS = EAVariant.values()


@dataclass
class EAConf:
    """(1+1) EA: ``standard`` mutates by 1 + Poisson(``rate``) swaps (flips without a budget); ``fast`` by a
    power-law number s, P(s) ~ s^-``beta`` (Doerr et al. 2017)."""

    variant: EAVariant = EAVariant.standard
    rate: float = 1.0  # mean number of swaps beyond the first (standard)
    beta: float = 1.5  # the power law's exponent (fast), > 1
    steps: int = 100000  # offspring proposed at most; max_evaluations usually ends the run
    patience: int = 1000  # consecutive repeated offspring that end the run (converged)


@dataclass
class POSSConf:
    iterations: int = 100000  # offspring proposed at most; max_evaluations usually ends the run
    patience: int = 1000  # consecutive offspring without a new configuration that end the run (converged)


class SwapOrder(Choice):
    """``method.design.swap_order``: how method=policy's swap descent walks the neighbourhood (PolicyConf)."""

    all = "all"  # greedy's best-improvement: every swap of the current configuration, then the best one
    policy = "policy"  # first improvement: swaps in order of the policy's log-probability, a batch at a time
    adjacent = "adjacent"  # as policy, but first the swaps that move a run's end next to a run (block shifts)


@dataclass
class PolicyConf:
    """method=policy: after the policy's greedy choice, a beam of ``beam`` over its probabilities, then samples from it;
    ``patience`` consecutive samples already evaluated end the run (converged). Once ``finetune_after`` evaluations are
    spent (0: from the first samples; -1: never) each batch of samples fine-tunes a copy of the policy by one REINFORCE
    step with Adam at ``lr`` (wormopt/design/policy_search.py). ``local_search``: between the beam and the samples, a
    swap descent from the best configuration so far, in ``swap_order`` (``swap_batch`` swaps a step in the policy's
    order), with ``pattern`` each improving swap repeated a segment further. ``reheat``: the factor by which a batch of
    samples that brings nothing new raises the sampling temperature."""

    beam: int = 8  # with the ordered descent, the best after 32 evaluations on a validation set of problems
    patience: int = 200
    finetune_after: int = 0
    lr: float = 0.01
    local_search: bool = True  # ahead after 100 evaluations on the benchmark and a validation set of problems
    swap_order: SwapOrder = SwapOrder.adjacent  # with pattern: ahead after 32 and 100 on the validation sets
    swap_batch: int = 8  # swap_order=policy or adjacent: swaps evaluated per step, the best improving one taken
    pattern: bool = True  # the descent: after an improving swap, the same swap a segment further first, alone
    reheat: float = 1.0  # the sampling temperature's factor after a batch of samples with nothing new (1: never)


@dataclass
class MethodConf:
    """``name`` is one of METHOD_NAMES; ``max_evaluations`` bounds distinct configurations simulated (for
    ``ppo`` those simulated for rewards, counted as in wormopt.training.budget; its preset never binds)."""

    name: MethodName = MethodName.ppo
    max_evaluations: int = 100000
    random: RandomConf = field(default_factory=RandomConf)
    anneal: AnnealConf = field(default_factory=AnnealConf)
    ga: GAConf = field(default_factory=GAConf)
    tpe: TPEConf = field(default_factory=TPEConf)
    nevergrad: NevergradConf = field(default_factory=NevergradConf)
    ea: EAConf = field(default_factory=EAConf)
    poss: POSSConf = field(default_factory=POSSConf)
    policy: Optional[str] = None  # method=policy: a pretraining run directory or model.zip; null = the shipped one
    design: PolicyConf = field(default_factory=PolicyConf)  # method=policy: beam and sampling


# a method whose sections of ``method`` are not the one named after it (every other reads its own, if it has one)
OWN_SECTIONS: dict[str, tuple[str, ...]] = {MethodName.policy.value: ("policy", "design")}


def unread_sections(name: str) -> tuple[str, ...]:
    """The sections of ``method`` (every field but name and max_evaluations) that method ``name`` does not read:
    a run's setting leaves them out."""
    own = OWN_SECTIONS.get(name, (name,))
    return tuple(f.name for f in fields(MethodConf) if f.name not in ("name", "max_evaluations", *own))


def _positive(key: str, value: float) -> None:
    if not value > 0:
        raise ConfigError(f"{key}={value} is invalid: must be > 0")


def check(conf: MethodConf, constraint: Constraint) -> None:
    """Raise :class:`ConfigError` (one line) for an unknown method or a setting out of range.

    ``constraint`` is the one the method will search; a Constraint cannot be built with a budget larger
    than the free segments, but a hand-made one is checked here again.
    """
    if conf.name not in METHOD_NAMES:
        raise ConfigError(unknown("method.name", conf.name, MethodName))
    if int(conf.max_evaluations) < 1:
        raise ConfigError(f"method.max_evaluations={conf.max_evaluations} is invalid: must be >= 1")
    free = constraint.free
    if constraint.budget is not None and constraint.budget > free:
        raise ConfigError(f"budget={constraint.budget} is infeasible: only {free} segments are free")
    if conf.random.batch_size < 1:
        raise ConfigError(f"method.random.batch_size={conf.random.batch_size} is invalid: must be >= 1")
    a = conf.anneal
    _positive("method.anneal.t_end", a.t_end)
    if a.t_start < a.t_end:
        raise ConfigError(f"method.anneal.t_start={a.t_start} is invalid: must be >= t_end={a.t_end}")
    if a.steps < 1:
        raise ConfigError(f"method.anneal.steps={a.steps} is invalid: must be >= 1")
    g = conf.ga
    if g.pop_size < 2:
        raise ConfigError(f"method.ga.pop_size={g.pop_size} is invalid: must be >= 2")
    for key, p in (("crossover_prob", g.crossover_prob), ("mutation_prob", g.mutation_prob)):
        if not 0.0 <= p <= 1.0:
            raise ConfigError(f"method.ga.{key}={p} is invalid: must be in [0, 1]")
    if g.generations < 1:
        raise ConfigError(f"method.ga.generations={g.generations} is invalid: must be >= 1")
    if g.patience < 1:
        raise ConfigError(f"method.ga.patience={g.patience} is invalid: must be >= 1")
    t = conf.tpe
    if t.n_startup_trials < 0:
        raise ConfigError(f"method.tpe.n_startup_trials={t.n_startup_trials} is invalid: must be >= 0")
    if t.patience < 1:
        raise ConfigError(f"method.tpe.patience={t.patience} is invalid: must be >= 1")
    if conf.name == "nevergrad":  # nevergrad's registry is only imported for its method (a second to load)
        _check_optimizer(conf.nevergrad.optimizer)
    for key, value in (
        ("nevergrad.patience", conf.nevergrad.patience),
        ("ea.steps", conf.ea.steps),
        ("ea.patience", conf.ea.patience),
        ("poss.iterations", conf.poss.iterations),
        ("poss.patience", conf.poss.patience),
    ):
        if value < 1:
            raise ConfigError(f"method.{key}={value} is invalid: must be >= 1")
    e = conf.ea
    if e.variant not in EA_VARIANTS:
        raise ConfigError(unknown("method.ea.variant", e.variant, EAVariant))
    if not e.rate >= 0:
        raise ConfigError(f"method.ea.rate={e.rate} is invalid: must be >= 0")
    if not e.beta > 1:
        raise ConfigError(f"method.ea.beta={e.beta} is invalid: must be > 1 (a power law that can be normalised)")


def _check_optimizer(name: str) -> None:
    from nevergrad.optimization import registry

    if name not in registry:
        raise ConfigError(
            f"method.nevergrad.optimizer={name!r} is not in nevergrad's registry: try DiscreteOnePlusOne, "
            "PortfolioDiscreteOnePlusOne or NGOpt"
        )


def from_cfg(cfg: Any) -> MethodConf:
    """The ``method`` section of a composed config (a DictConfig, a dict or a MethodConf) as a MethodConf."""
    node = cfg["method"] if not isinstance(cfg, MethodConf) and "method" in cfg else cfg
    return typed(node, MethodConf, "method")
