"""The design space of ``wormopt codesign``: the free keys, their box, and the fixed placement (recovery), validated
before a run directory exists (one-line ConfigError). The box and its physical limits are calibration's rules
(:func:`wormopt.calibrate.parameters.box_of`); a point is a dict of dotted keys, as calibration's."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

from wormopt.calibrate.parameters import OPTIONS, PHYSICAL, Space, box_of
from wormopt.config.codesign import CodesignConf
from wormopt.config.method import DESIGN_METHODS, SEARCH_METHODS, MethodConf
from wormopt.config.resolve import Problem
from wormopt.errors import ConfigError
from wormopt.model.constraint import Constraint
from wormopt.model.objective import Objective
from wormopt.simulator.answer import AnswerKeys

JOINT_LIMIT = 4096  # joint: TPE picks the placement as one categorical choice among at most this many


@dataclass(frozen=True)
class Design:
    """A validated codesign config: the ``space`` of free keys (calibration's :class:`Space`, no options), the
    problem, and the fixed ``placement`` with its ``failed`` segment (1-based), if any."""

    space: Space
    problem: Problem
    placement: Optional[str]
    failed: Optional[int]


@dataclass(frozen=True)
class CodesignJob:
    """What a codesign run is handed, resolved once from the composed config (``wormopt.runs.parts.codesign_job``):
    the design, the ``codesign`` settings, the objective and seed, the answer keys (the oracle's store and limit),
    the grid's ``shard`` (index, count; None: every cell), and ``inner``, the search per point beyond the oracle's
    limit (``codesign.inner`` under ``codesign.inner_evaluations``) with ``torch_threads`` for the policy's."""

    design: Design
    conf: CodesignConf
    objective: Objective
    seed: int
    answer_keys: AnswerKeys
    shard: Optional[tuple[int, int]]
    inner: MethodConf
    torch_threads: int


def build(problem: Problem, conf: CodesignConf, method_conf: MethodConf, limit: int) -> Design:
    """Validate the ``codesign`` settings ``conf`` on ``problem`` (module docstring), ``method_conf`` being the
    ``method`` section the policy reads when it is ``codesign.inner`` and ``limit`` the oracle's; one-line
    ConfigError / PhysicsError."""
    method = str(conf.method)  # one of CodesignMethod: the schema checked it at composition
    for key, low in (
        ("gaits", 1),
        ("scan", 0),
        ("candidates", 1),
        ("polish", 0),
        ("trials", 1),
        ("inner_evaluations", 1),
        ("pop_size", 2),
    ):
        if int(getattr(conf, key)) < low:
            raise ConfigError(f"codesign.{key}={getattr(conf, key)} is out of range: allowed >= {low}")
    if not 0 < float(conf.sigma0) <= 1:
        raise ConfigError(f"codesign.sigma0={conf.sigma0} is out of range: allowed (0, 1] (the box scaled to [0, 1])")
    inner = str(conf.inner)
    allowed = [*(m for m in SEARCH_METHODS if m != "exhaustive"), *DESIGN_METHODS]
    if inner not in allowed:
        choices = ", ".join(allowed)
        raise ConfigError(f"codesign.inner={conf.inner!r} is not a classical search or the policy: allowed {choices}")
    if inner in DESIGN_METHODS:
        from wormopt.design.policy_search import check as check_policy

        # the policy reads the problem (a budget, gait.phase=index) and method.policy loads
        check_policy(method_conf, problem)
    free = tuple(str(k) for k in conf.free)
    if not free and method != "fixed":
        raise ConfigError("codesign.free=[]: nothing to design; name a gait or physical key, or codesign.method=fixed")
    for key in free:
        if key in OPTIONS:
            raise ConfigError(f"codesign.free has {key}: it is categorical, not a design variable")
        if key not in PHYSICAL:
            raise ConfigError(f"codesign.free has unknown key {key!r}: allowed {', '.join(PHYSICAL)}")
    if len(set(free)) < len(free):
        raise ConfigError(f"codesign.free={list(free)}: a key is repeated")
    bounds = tuple(box_of(problem.model, key, conf.bounds, "codesign") for key in free)
    for key, (lo, hi) in zip(free, bounds):
        if key == "gait.dphi" and not (0 < lo and hi < 2 * math.pi):  # a phase: 0 and 2 pi are one gait
            raise ConfigError(f"codesign.bounds.gait.dphi=[{lo:g}, {hi:g}] is not inside (0, 2 pi)")
    placement, failed = _placement(conf, problem)
    if method == "grid":
        _check_grid(conf, free, problem, placement, limit)
    if method in ("joint", "ga") and placement is None:
        count = problem.constraint.count
        if count > JOINT_LIMIT:
            raise ConfigError(
                f"codesign.method={method} chooses among {count:,} placements of {problem.constraint.label}, over "
                f"{JOINT_LIMIT:,}: use a budget, a mask, or codesign.method=nested"
            )
    return Design(Space(free, bounds, (), ()), problem, placement, failed)


def _check_grid(
    conf: CodesignConf, free: tuple[str, ...], problem: Problem, placement: Optional[str], limit: int
) -> None:
    sizes = list(conf.grid)
    if len(sizes) != len(free) or any(not isinstance(v, int) or v < 1 for v in sizes):
        raise ConfigError(f"codesign.grid={sizes}: one integer >= 1 per free key {list(free)}")
    if placement is not None:
        raise ConfigError("codesign.method=grid enumerates every placement: drop codesign.placement")
    whole = Constraint(problem.constraint.n_segments, None, problem.constraint.masked)
    if whole.count > limit:  # the limit answer_key enumerates a cell's table within
        raise ConfigError(f"codesign.method=grid: {whole.count:,} configurations a cell, over oracle.limit={limit:,}")


def _placement(conf: CodesignConf, problem: Problem) -> tuple[Optional[str], Optional[int]]:
    if conf.placement is None:
        if conf.failed is not None:
            raise ConfigError(f"codesign.failed={conf.failed} needs codesign.placement: whose actuator failed?")
        return None, None
    placement = str(conf.placement)
    problem.parse_config(placement)  # obeys the constraint
    if conf.failed is None:
        return placement, None
    failed = int(conf.failed)
    if not (1 <= failed <= len(placement) and placement[failed - 1] == "X"):
        raise ConfigError(
            f"codesign.failed={conf.failed} is not an actuator of codesign.placement={placement}: allowed its "
            f"active segments {[j + 1 for j, c in enumerate(placement) if c == 'X']}"
        )
    return placement, failed
