"""Constraint-keeping building blocks shared by the methods: sampling, repair and neighbourhoods.

Configurations are boolean (N,) or (B, N), head first; ``free`` (N,) is True where a segment is not masked.
"""

from __future__ import annotations

import numpy as np

from wormopt.model.constraint import Constraint


def random_configuration(constraint: Constraint, rng: np.random.Generator) -> np.ndarray:
    """A uniformly random allowed configuration (N,): k free segments, or each free one with p = 1/2."""
    free = np.flatnonzero(~constraint.mask_vector())
    out = np.zeros(constraint.n_segments, dtype=bool)
    if constraint.budget is None:
        out[free] = rng.random(free.size) < 0.5
    else:
        out[rng.choice(free, size=constraint.budget, replace=False)] = True
    return out


def repair(active: np.ndarray, constraint: Constraint, rng: np.random.Generator) -> np.ndarray:
    """Each row of (B, N) made allowed: masked segments off, then random actives off or idle free
    segments on until exactly the budget is active. Rows already allowed are unchanged."""
    out = np.atleast_2d(np.array(active, dtype=bool))
    free = ~constraint.mask_vector()
    out &= free
    if constraint.budget is None:
        return out
    for row in out:
        surplus = int(row.sum()) - constraint.budget
        if surplus > 0:
            row[rng.choice(np.flatnonzero(row), size=surplus, replace=False)] = False
        elif surplus < 0:
            row[rng.choice(np.flatnonzero(free & ~row), size=-surplus, replace=False)] = True
    return out


def swaps(active: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Every configuration one swap away (an active segment off, an idle free one on), (S, N), in
    order of (active segment, idle segment)."""
    on, off = np.flatnonzero(active), np.flatnonzero(free & ~active)
    out = np.repeat(active[None, :], on.size * off.size, axis=0)
    for r, (i, j) in enumerate((i, j) for i in on for j in off):
        out[r, i], out[r, j] = False, True
    return out


def flips(active: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Every configuration one free segment toggled away, (F, N), in segment order."""
    idx = np.flatnonzero(free)
    out = np.repeat(active[None, :], idx.size, axis=0)
    out[np.arange(idx.size), idx] ^= True
    return out


def neighbours(active: np.ndarray, constraint: Constraint) -> np.ndarray:
    """The local-search neighbourhood that keeps the constraint: swaps under a budget; flips and swaps
    without one (a swap alone could never change the number of active segments)."""
    free = ~constraint.mask_vector()
    if constraint.budget is not None:
        return swaps(active, free)
    return np.concatenate([flips(active, free), swaps(active, free)])


def mutate(active: np.ndarray, free: np.ndarray, budget: int | None, s: int, rng: np.random.Generator) -> np.ndarray:
    """``active`` (N,) with ``s`` random swaps (s distinct active segments off, s distinct idle free ones on:
    the budget stays exact), or without a budget ``s`` distinct free segments toggled; ``s`` is clipped to
    what the configuration has (:func:`most_moves`)."""
    out = active.copy()
    s = min(s, most_moves(active, free, budget))
    if budget is None:
        out[rng.choice(np.flatnonzero(free), size=s, replace=False)] ^= True
        return out
    out[rng.choice(np.flatnonzero(active), size=s, replace=False)] = False
    out[rng.choice(np.flatnonzero(free & ~active), size=s, replace=False)] = True
    return out


def most_moves(active: np.ndarray, free: np.ndarray, budget: int | None) -> int:
    """The most distinct swaps ``active`` allows (min of active, idle free), or free segments without a budget."""
    if budget is None:
        return int(free.sum())
    return int(min(active.sum(), (free & ~active).sum()))
