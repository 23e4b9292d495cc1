"""``nevergrad``: any optimiser of Nevergrad's registry (DiscreteOnePlusOne, PortfolioDiscreteOnePlusOne,
NGOpt, ...) driven by ask/tell, with a repair to exactly k.

Encoding: one ``Choice([0, 1])`` per free segment (deterministic decoding, the discrete optimisers' own
domain), so a masked segment is never proposed. Nevergrad has no exactly-k parameter, and its discrete
mutations flip bits, which change the number of active segments. Such a proposal is repaired (random
actives off or idle free segments on, :func:`wormopt.search.moves.repair`) with a generator seeded by the
run's seed and the proposal itself, and the optimiser is told the score of the repaired configuration as a
candidate of its own (Lamarckian: its incumbent is always allowed, so a single bit flip of it repairs to a
swap, the other methods' local move); an optimiser that cannot be told a candidate it did not ask is told
the score for its proposal as asked (Baldwinian; ``lamarckian: false`` asks for it). Why repair rather
than a penalty: a penalty spends most proposals far from the budget (at N = 40, k = 10 only
C(40, 10) / 2^40 = 0.08 % of bit vectors are allowed). Lamarckian against Baldwinian side by side:
docs/baselines.md (bench/baselines/nevergrad_*.csv).

Counts in result.json: ``proposals`` (asked), ``repaired`` (asked with the wrong number of active segments),
``repeats`` (proposals whose configuration, after repair, was already simulated: told its stored score, no
simulation). Every proposal is simulated or a repeat, so proposals = evaluations + repeats. Nevergrad plans
with ``budget = max_evaluations``; it may keep asking after it, since repeats cost nothing; ``patience``
consecutive repeats end the run (converged). Seeded through the parametrization's ``random_state``.
"""

from __future__ import annotations

import warnings

import numpy as np

from wormopt.config.method import MethodConf
from wormopt.search.moves import repair
from wormopt.search.problem import SearchProblem


def repaired(raw: np.ndarray, problem: SearchProblem, seed: int) -> np.ndarray:
    """``raw`` (N,) if allowed, else its repair to exactly k, the same every time for the same proposal."""
    if problem.constraint.budget is None or int(raw.sum()) == problem.constraint.budget:
        return raw
    bits = int.from_bytes(np.packbits(raw).tobytes(), "big")
    return repair(raw, problem.constraint, np.random.default_rng([seed, bits]))[0]


def run(problem: SearchProblem, conf: MethodConf, seed: int) -> None:
    """Ask, repair, simulate if new, tell (Nevergrad minimises: the loss is -score)."""
    import nevergrad as ng

    free = np.flatnonzero(problem.free)
    param = ng.p.Choice([0, 1], repetitions=free.size, deterministic=True)
    param.random_state = np.random.RandomState(seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # settings advice (budget vs dimension): the budget is the study's cap
        optimizer = ng.optimizers.registry[conf.nevergrad.optimizer](
            parametrization=param, budget=problem.max_evaluations, num_workers=1
        )
    notes = problem.notes
    notes.update(proposals=0, repaired=0, repeats=0)
    stale = 0
    while stale < int(conf.nevergrad.patience):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            candidate = optimizer.ask()
        raw = np.zeros(problem.n_segments, dtype=bool)
        raw[free] = np.asarray(candidate.value, dtype=bool)
        active = repaired(raw, problem, seed)
        notes["proposals"] += 1
        notes["repaired"] += int(active is not raw)
        if problem.seen(active):
            notes["repeats"] += 1
            stale += 1
        else:
            stale = 0
        score = float(problem.evaluate(active)[0])  # free for a repeat; may raise StopSearch after recording
        lamarckian = conf.nevergrad.lamarckian and active is not raw
        tell(optimizer, candidate, active[free] if lamarckian else None, -score)


def tell(optimizer, candidate, repair: np.ndarray | None, loss: float) -> None:
    """Tell ``loss`` for the repaired configuration (its free segments ``repair``) as a candidate of its own,
    or for ``candidate`` as asked when there was no repair or the optimiser refuses candidates it did not ask."""
    import nevergrad as ng

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if repair is not None:
            try:
                optimizer.tell(optimizer.parametrization.spawn_child(new_value=tuple(int(x) for x in repair)), loss)
                return
            except ng.errors.TellNotAskedNotSupportedError:
                pass
        optimizer.tell(candidate, loss)
