"""Local optima under swaps: how many traps a problem sets for a method that moves by swapping segments.

A configuration is a local optimum when no swap of one active and one idle free segment (the move that keeps
the budget and the mask, the one annealing and greedy's local search make) gives a faster configuration:
ties count as not faster, so a plateau of equal velocities holds several. The global optimum is one, so
the count is at least 1 for any non-empty table.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from wormopt.simulator.configs import Configurations

# byte value -> the same 8 bits in reverse order: packed rows hold segment 8b + k in bit 7 - k of byte b
_REVERSED = np.array([int(f"{b:08b}"[::-1], 2) for b in range(256)], dtype=np.int64)


def _codes(configs: Sequence[str]) -> np.ndarray:
    """Configurations (``X`` active, ``.`` not, head first) as integers, bit ``j`` = segment ``j + 1``. Shape (M,).
    A packed column (:class:`Configurations`) is converted a byte column at a time, with no string per row."""
    if isinstance(configs, Configurations):
        codes = np.zeros(len(configs), dtype=np.int64)
        for b in range(configs.bits.shape[1]):
            codes |= _REVERSED[configs.bits[:, b]] << np.int64(8 * b)
        return codes
    active = np.array([[c == "X" for c in config] for config in configs], dtype=bool).reshape(len(configs), -1)
    weights = np.left_shift(np.int64(1), np.arange(active.shape[1], dtype=np.int64))
    return active.astype(np.int64) @ weights


def local_optima(configs: Sequence[str], velocities: Sequence[float] | np.ndarray) -> np.ndarray:
    """Which configurations of an oracle table are local optima under swaps. ``configs``: the allowed
    configurations (every one of the constraint: a swap leading outside the table is not allowed);
    ``velocities``: their steady-state velocities [m/s], shape (M,). Returns a boolean array, shape (M,)."""
    codes = _codes(configs)
    v = np.asarray(velocities, dtype=np.float64)
    if len(codes) == 0:
        return np.zeros(0, dtype=bool)
    n = configs.n_segments if isinstance(configs, Configurations) else len(configs[0])
    order = np.argsort(codes)
    sorted_codes, sorted_v = codes[order], v[order]
    optimum = np.ones(len(codes), dtype=bool)
    for i in range(n):  # the segment switched off
        on = (codes >> i) & 1 == 1
        for j in range(n):  # the segment switched on
            rows = on & ((codes >> j) & 1 == 0)
            if not rows.any():
                continue
            neighbour = codes[rows] ^ (np.int64(1) << i) ^ (np.int64(1) << j)
            at = np.clip(np.searchsorted(sorted_codes, neighbour), 0, len(codes) - 1)
            allowed = sorted_codes[at] == neighbour
            faster = allowed & (sorted_v[at] > v[rows])
            optimum[np.flatnonzero(rows)[faster]] = False
    return optimum


def count_local_optima(configs: Sequence[str], velocities: Sequence[float] | np.ndarray) -> int:
    """The number of local optima under swaps (see :func:`local_optima`)."""
    return int(local_optima(configs, velocities).sum())
