"""Problem families (config group ``problems``): a distribution of design problems, and its seeded sampler.

A family gives ranges; :func:`sample` draws one :class:`DesignProblem` from a numpy Generator (PCG64: the same
draws on every machine, no ``hash()``), and :meth:`DesignProblem.overrides` is an ordinary override list that
``oracle``, ``search`` and ``train`` accept, so any sampled problem can be rerun by hand. The gait is given as
waves per body, ``w = dphi N / (2 pi)`` (docs/model.md §3): one wave per body is the model's default
``dphi = 2 pi / N`` at every N.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, List, Optional, Sequence

import numpy as np

from wormopt.errors import ConfigError
from wormopt.model.choice import Choice
from wormopt.model.constraint import Constraint
from wormopt.model.params import WormModel

MASK_LAYOUTS = ("uniform", "block", "central")
POOL_STREAM = 16  # the pool's random stream is (POOL_STREAM, seed): apart from any other use of the seed
SEED_RANGE = 1_000_000  # a sampled problem's own seed= is drawn in [0, SEED_RANGE)


@dataclass
class ProblemFamilyConf:
    """A family of design problems; every range is inclusive ``[min, max]`` (min = max fixes the value).

    ``budget``: a range of k, or empty to use ``budget_fraction`` (k = round(fraction N), within 1..free).
    ``masked``: how many segments are masked, placed by ``mask_layout``: ``uniform`` (any segments),
    ``block`` (contiguous, anywhere) or ``central`` (contiguous, in the middle). ``waves``: a range of waves
    per body, unless ``waves_values`` lists the values to choose from. ``mu``, ``beta``: ranges of
    ``dynamics.mu`` and ``dynamics.beta``, empty = the model's value."""

    name: str = "default"
    n_segments: List[int] = field(default_factory=lambda: [8, 32])
    budget: List[int] = field(default_factory=list)
    budget_fraction: List[float] = field(default_factory=lambda: [0.15, 0.5])
    masked: List[int] = field(default_factory=lambda: [0, 2])
    mask_layout: str = "uniform"
    waves: List[float] = field(default_factory=lambda: [0.75, 2.25])
    waves_values: List[float] = field(default_factory=list)
    f: List[float] = field(default_factory=lambda: [1.335, 1.335])
    a: List[float] = field(default_factory=lambda: [0.3, 0.3])
    mu: List[float] = field(default_factory=list)
    beta: List[float] = field(default_factory=list)


class PretrainReward(Choice):
    """``pretrain.reward``: what an episode's velocity is divided by, per pool problem (docs/design.md)."""

    full = "full"  # the problem's full activation (every free segment active), one evaluation per problem met
    best = "best"  # the best velocity of a configuration met so far in that problem, this step's included


@dataclass
class PretrainConf:
    """``wormopt pretrain``: ``pool`` training problems are drawn once from the family (seeded by ``seed``);
    every episode of every env copy draws one of them, and is paid its velocity over the ``reward`` scale."""

    pool: int = 64
    reward: PretrainReward = PretrainReward.full


@dataclass(frozen=True)
class DesignProblem:
    """One design problem: N, exactly ``budget`` actuators, masked segments (1-based), the gait and optionally
    the friction (None: the model's)."""

    n_segments: int
    budget: int
    masked: tuple[int, ...]
    waves: float  # waves per body: dphi = 2 pi waves / N
    f: float
    a: float
    mu: Optional[float] = None
    beta: Optional[float] = None
    seed: int = 0

    @property
    def dphi(self) -> float:
        return 2.0 * math.pi * self.waves / self.n_segments

    @property
    def free(self) -> int:
        return self.constraint().free

    def overrides(self) -> list[str]:
        """Hydra overrides that pose this problem to any command (floats as repr: they read back exactly)."""
        out = [
            f"dynamics.n_segments={self.n_segments}",
            f"budget={self.budget}",
            f"mask.segments=[{','.join(map(str, self.masked))}]",
            f"gait.dphi={self.dphi!r}",
            f"gait.f={self.f!r}",
            f"gait.a={self.a!r}",
        ]
        out += [] if self.mu is None else [f"dynamics.mu={self.mu!r}"]
        out += [] if self.beta is None else [f"dynamics.beta={self.beta!r}"]
        return [*out, f"seed={self.seed}"]

    def model(self, base: WormModel | None = None) -> WormModel:
        """``base`` (default: docs/model.md's model) posed as this problem; its sim settings are kept."""
        dynamics: dict[str, Any] = {"n_segments": self.n_segments}
        dynamics.update({} if self.mu is None else {"mu": self.mu})
        dynamics.update({} if self.beta is None else {"beta": self.beta})
        return (base or WormModel()).with_(dynamics=dynamics, gait={"dphi": self.dphi, "f": self.f, "a": self.a})

    def constraint(self) -> Constraint:
        return Constraint(self.n_segments, self.budget, frozenset(self.masked))

    @property
    def label(self) -> str:
        mask = f",mask={','.join(map(str, self.masked))}" if self.masked else ""
        return f"N={self.n_segments},budget={self.budget}{mask},waves={self.waves:g}"


def _range(key: str, values: Sequence[float], low: float | None = None, integer: bool = False) -> None:
    if len(values) != 2:
        raise ConfigError(f"problems.{key}={list(values)} must be a range [min, max]")
    lo, hi = values
    if integer and not all(float(v).is_integer() for v in values):
        raise ConfigError(f"problems.{key}={list(values)} must be whole numbers")
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
        raise ConfigError(f"problems.{key}={list(values)} is an empty range: min must be <= max")
    if low is not None and lo < low:
        raise ConfigError(f"problems.{key}={list(values)} is not physical: must be >= {low:g}")


def check(conf: ProblemFamilyConf) -> None:
    """One line (ConfigError) for an empty or non-physical range; every problem the family can draw is valid."""
    _range("n_segments", conf.n_segments, 2, integer=True)
    _range("masked", conf.masked, 0, integer=True)
    n_min, m_max = int(conf.n_segments[0]), int(conf.masked[1])
    if m_max > n_min - 1:
        raise ConfigError(f"problems.masked={list(conf.masked)}: N = {n_min} would keep no free segment")
    if conf.mask_layout not in MASK_LAYOUTS:
        raise ConfigError(f"problems.mask_layout={conf.mask_layout!r} is unknown: choose {', '.join(MASK_LAYOUTS)}")
    if len(conf.budget):
        _range("budget", conf.budget, 1, integer=True)
        if conf.budget[1] > n_min - m_max:
            raise ConfigError(
                f"problems.budget={list(conf.budget)} is infeasible: N = {n_min} with {m_max} masked has only "
                f"{n_min - m_max} free segments"
            )
    else:
        _range("budget_fraction", conf.budget_fraction)
        if not (0 < conf.budget_fraction[0] and conf.budget_fraction[1] <= 1):
            raise ConfigError(f"problems.budget_fraction={list(conf.budget_fraction)} must lie in (0, 1]")
    if len(conf.waves_values):
        if not all(math.isfinite(w) and w > 0 for w in conf.waves_values):
            raise ConfigError(f"problems.waves_values={list(conf.waves_values)} must all be > 0")
    else:
        _range("waves", conf.waves, 0)
        if conf.waves[0] <= 0:
            raise ConfigError(f"problems.waves={list(conf.waves)} is not physical: waves per body must be > 0")
    _range("f", conf.f)
    if conf.f[0] <= 0:
        raise ConfigError(f"problems.f={list(conf.f)} is not physical: the gait frequency must be > 0")
    _range("a", conf.a, 0)
    if conf.a[1] >= 1:
        raise ConfigError(f"problems.a={list(conf.a)} is not physical: a >= 1 collapses the segment")
    for key in ("mu", "beta"):
        values = getattr(conf, key)
        if len(values):
            _range(key, values, 0)


def _uniform(rng: np.random.Generator, values: Sequence[float], digits: int) -> float:
    """A draw in [min, max], rounded so the problem reads back as written; a fixed value stays exact."""
    lo, hi = float(values[0]), float(values[1])
    return lo if lo == hi else round(float(rng.uniform(lo, hi)), digits)


def sample(conf: ProblemFamilyConf, rng: np.random.Generator) -> DesignProblem:
    """One problem of the family (validated first). Draw order: N, masked count and places, budget, waves, f, a,
    mu, beta, seed: a family that fixes a value still draws it, so the other draws do not shift."""
    check(conf)
    n = int(rng.integers(conf.n_segments[0], conf.n_segments[1] + 1))
    m = int(rng.integers(conf.masked[0], conf.masked[1] + 1))
    if conf.mask_layout == "uniform":
        places = np.sort(rng.choice(n, size=m, replace=False)) + 1
    else:
        start = int(rng.integers(0, n - m + 1)) if conf.mask_layout == "block" else (n - m) // 2
        places = np.arange(start, start + m) + 1
    free = n - m
    if len(conf.budget):
        k = min(int(rng.integers(conf.budget[0], conf.budget[1] + 1)), free)
    else:
        fraction = float(rng.uniform(conf.budget_fraction[0], conf.budget_fraction[1]))
        k = min(max(int(round(fraction * n)), 1), free)
    if len(conf.waves_values):
        waves = float(conf.waves_values[int(rng.integers(0, len(conf.waves_values)))])
    else:
        waves = _uniform(rng, conf.waves, 2)
    f, a = _uniform(rng, conf.f, 4), _uniform(rng, conf.a, 4)
    mu = _uniform(rng, conf.mu, 3) if len(conf.mu) else None
    beta = _uniform(rng, conf.beta, 3) if len(conf.beta) else None
    seed = int(rng.integers(0, SEED_RANGE))
    return DesignProblem(n, k, tuple(int(p) for p in places), waves, f, a, mu, beta, seed)


def sample_many(conf: ProblemFamilyConf, count: int, seed: int) -> list[DesignProblem]:
    """``count`` problems from the stream ``(POOL_STREAM, seed)`` (pretraining's pool)."""
    rng = np.random.default_rng([POOL_STREAM, int(seed)])
    return [sample(conf, rng) for _ in range(int(count))]


def from_cfg(cfg: Any) -> ProblemFamilyConf:
    """The ``problems`` section of a composed config as a validated :class:`ProblemFamilyConf`."""
    node = cfg["problems"] if not isinstance(cfg, ProblemFamilyConf) else cfg
    if isinstance(node, ProblemFamilyConf):
        conf = node
    else:
        from omegaconf import OmegaConf

        data = OmegaConf.to_container(node, resolve=True) if OmegaConf.is_config(node) else dict(node)
        assert isinstance(data, dict)
        conf = ProblemFamilyConf(**{str(k): v for k, v in data.items()})
    check(conf)
    return conf
