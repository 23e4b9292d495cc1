"""Actuator configurations: which segments carry an active actuator.

A configuration is a boolean vector of length N, head (segment 1) first, written as a string
with ``X`` for active and ``.`` for not (docs/model.md §1), e.g. ``....XXXXX..``.
Segment numbers shown to users are 1-based.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np

from wormopt.errors import ConfigError

ACTIVE, INACTIVE = "X", "."


def parse(text: str, n_segments: int) -> np.ndarray:
    """``'..XX'`` -> ``array([False, False, True, True])``; one-line error if malformed."""
    text = str(text).strip()
    if len(text) != n_segments or set(text) - {ACTIVE, INACTIVE}:
        example = INACTIVE * (n_segments // 2) + ACTIVE * (n_segments - n_segments // 2)
        raise ConfigError(
            f"config={text!r} is not a configuration: expected {n_segments} characters of "
            f"'{ACTIVE}' (active) and '{INACTIVE}' (not), head first, e.g. {example}"
        )
    return np.array([ch == ACTIVE for ch in text], dtype=bool)


def format(active: np.ndarray) -> str:  # noqa: A001 - the inverse of parse
    """Boolean vector (N,) -> configuration string."""
    return "".join(ACTIVE if a else INACTIVE for a in np.asarray(active, dtype=bool))


def enumerate_configs(n_segments: int, masked: frozenset[int] = frozenset(), budget: int | None = None) -> np.ndarray:
    """Every configuration a constraint allows, as a boolean array (n_configs, N).

    ``masked`` holds 1-based segment numbers that may not be active; ``budget`` fixes the number of
    active segments exactly. Order: by number of active segments, then lexicographic in segment numbers.
    """
    free = [j for j in range(n_segments) if j + 1 not in masked]
    counts = range(len(free) + 1) if budget is None else [budget]
    rows = []
    for k in counts:
        for chosen in combinations(free, k):
            row = np.zeros(n_segments, dtype=bool)
            row[list(chosen)] = True
            rows.append(row)
    return np.array(rows, dtype=bool).reshape(-1, n_segments)


@dataclass(frozen=True)
class Pattern:
    """The words of docs/model.md §7 describing where a configuration's actuators sit."""

    posterior_bias: float  # mean active position minus the middle, in units of half the body: -1 head .. +1 tail
    clusters: int  # number of contiguous runs of active segments
    symmetry: float  # fraction of segments equal to their mirror image about the middle, 0..1

    def words(self) -> str:
        if self.clusters == 0:
            return "no actuator"
        b = self.posterior_bias
        side = "posterior" if b > 0.1 else "anterior" if b < -0.1 else "central"
        sym = "symmetric" if self.symmetry == 1.0 else f"symmetry {self.symmetry:.2f}"
        runs = "1 cluster" if self.clusters == 1 else f"{self.clusters} clusters"
        return f"{side} bias {b:+.2f}, {runs}, {sym}"


def pattern(active: np.ndarray) -> Pattern:
    """Pattern words of a boolean configuration (N,)."""
    active = np.asarray(active, dtype=bool)
    n = active.size
    positions = np.flatnonzero(active) + 1
    half = (n - 1) / 2
    bias = float((positions.mean() - (n + 1) / 2) / half) if positions.size else 0.0
    clusters = int(np.count_nonzero(np.diff(np.concatenate(([0], active.astype(int)))) == 1))
    symmetry = float(np.mean(active == active[::-1]))
    return Pattern(bias, clusters, symmetry)
