"""A compact column of configurations: one bit per segment, ``ceil(N/8)`` bytes a row, for any N.

An oracle table of N = 24 holds 16,777,216 configurations; as Python strings they take about 80 bytes a row,
packed they take 3. :class:`Configurations` keeps the packed rows (``np.packbits`` of the boolean (R, N)
configurations, head first, padding bits zero) and behaves as a read-only sequence of configuration strings (``X``
active, ``.`` idle, as :func:`wormopt.model.configuration.format`), formatting a string only when one is asked for.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from typing import Any, overload

import numpy as np

from wormopt.model.configuration import ACTIVE, INACTIVE

BLOCK_ROWS = 65536  # rows formatted at a time when the column is iterated as strings
_ACTIVE, _INACTIVE = ord(ACTIVE), ord(INACTIVE)


def row_bytes(n_segments: int) -> int:
    """Bytes a packed configuration of ``n_segments`` segments takes: ``ceil(N/8)``."""
    return (n_segments + 7) // 8


class Configurations(Sequence[str]):
    """Configurations of ``n_segments`` segments, packed: ``bits`` is uint8 (R, ceil(N/8)), segment j (0-based) in
    byte j // 8, bit 7 - j % 8 (``np.packbits``' order), padding bits zero.

    ``c[i]`` is a string; ``c[slice]`` and ``c[index array]`` are Configurations; ``in``, ``index`` and ``find``
    compare packed rows (vectorised, no string per row); :meth:`active` unpacks to bool (R, N)."""

    __slots__ = ("bits", "n_segments")
    __hash__ = None  # type: ignore[assignment]  # equal columns compare equal, as lists do

    def __init__(self, bits: np.ndarray, n_segments: int) -> None:
        bits = np.ascontiguousarray(bits, dtype=np.uint8)
        if bits.ndim != 2 or bits.shape[1] != row_bytes(n_segments):
            raise ValueError(f"bits of shape {bits.shape} are not packed configurations of {n_segments} segments")
        self.bits = bits
        self.n_segments = int(n_segments)

    @classmethod
    def from_active(cls, active: np.ndarray) -> Configurations:
        """Pack boolean configurations (R, N)."""
        active = np.asarray(active, dtype=bool)
        if active.ndim != 2:
            raise ValueError(f"active of shape {active.shape} is not (R, N)")
        return cls(np.packbits(active, axis=1), active.shape[1])

    @classmethod
    def from_strings(cls, configs: Iterable[str], n_segments: int | None = None) -> Configurations:
        """Pack configuration strings (all of one length: ``n_segments``, else the first one's; 0 when empty).
        A string of another length or with characters other than X and . is a ValueError."""
        configs = list(configs)
        n = (len(configs[0]) if configs else 0) if n_segments is None else n_segments
        if not configs:
            return cls.empty(n)
        if any(len(c) != n for c in configs):
            raise ValueError(
                f"configurations of {n} segments expected, got lengths {sorted({len(c) for c in configs})}"
            )
        text = np.array(configs, dtype=f"U{max(n, 1)}")
        codes = text.view(np.uint32).reshape(len(configs), -1)[:, :n]
        if not np.isin(codes, (_ACTIVE, _INACTIVE)).all():
            raise ValueError(f"configurations are strings of {ACTIVE!r} and {INACTIVE!r}")
        return cls.from_active(codes == _ACTIVE)

    @classmethod
    def empty(cls, n_segments: int) -> Configurations:
        return cls(np.zeros((0, row_bytes(n_segments)), dtype=np.uint8), n_segments)

    @classmethod
    def concat(cls, parts: Sequence[Configurations]) -> Configurations:
        """The rows of ``parts`` one after another (all of one N)."""
        if not parts:
            return cls.empty(0)
        n = parts[0].n_segments
        if any(p.n_segments != n for p in parts):
            raise ValueError(f"cannot join configurations of {sorted({p.n_segments for p in parts})} segments")
        return cls(np.concatenate([p.bits for p in parts]), n)

    def __len__(self) -> int:
        return len(self.bits)

    def active(self) -> np.ndarray:
        """Boolean (R, N): True where a segment is active."""
        return np.unpackbits(self.bits, axis=1, count=self.n_segments).view(bool)

    def strings(self, lo: int = 0, hi: int | None = None) -> list[str]:
        """Rows lo..hi-1 (Python slice bounds) as configuration strings, formatted BLOCK_ROWS rows at a time (no
        Python loop over segments; temporaries of one block)."""
        lo, hi, _ = slice(lo, hi).indices(len(self))
        out: list[str] = []
        for a in range(lo, hi, BLOCK_ROWS):
            out.extend(self._format(self.bits[a : min(a + BLOCK_ROWS, hi)]))
        return out

    def _format(self, block: np.ndarray) -> list[str]:
        """Packed rows (B, ceil(N/8)) -> B strings: bytes of X and . viewed as one N-byte string a row."""
        n = self.n_segments
        if n == 0:
            return [""] * len(block)
        on = np.unpackbits(block, axis=1, count=n).view(bool)
        chars = np.where(on, np.uint8(_ACTIVE), np.uint8(_INACTIVE))  # uint8 (B, N), contiguous
        return chars.view(f"S{n}")[:, 0].astype(f"U{n}").tolist()

    @overload
    def __getitem__(self, i: int) -> str: ...
    @overload
    def __getitem__(self, i: slice | np.ndarray | list[int]) -> Configurations: ...
    def __getitem__(self, i: Any) -> Any:
        if isinstance(i, (int, np.integer)):
            r = int(i)
            if not -len(self) <= r < len(self):
                raise IndexError(f"configuration {r} of {len(self)}")
            return self._format(self.bits[r : r + 1 or None])[0]
        return Configurations(self.bits[i], self.n_segments)

    def __iter__(self) -> Iterator[str]:
        for lo in range(0, len(self), BLOCK_ROWS):
            yield from self._format(self.bits[lo : lo + BLOCK_ROWS])

    def pack(self, config: str) -> np.ndarray | None:
        """One configuration string as a packed row (ceil(N/8),); None unless it is N characters of X and ."""
        if not isinstance(config, str) or len(config) != self.n_segments or set(config) - {ACTIVE, INACTIVE}:
            return None
        return np.packbits(np.frombuffer(config.encode(), dtype=np.uint8) == _ACTIVE)

    def matches(self, config: str) -> np.ndarray:
        """Boolean (R,): the rows equal to ``config`` (all False for a string that is no configuration of N)."""
        row = self.pack(config)
        if row is None:
            return np.zeros(len(self), dtype=bool)
        equal = np.ones(len(self), dtype=bool)
        for b, byte in enumerate(row):  # one pass per byte column, R bytes of temporaries
            equal &= self.bits[:, b] == byte
        return equal

    def find(self, config: str) -> int:
        """The first row equal to ``config``, or -1."""
        equal = self.matches(config)
        i = int(np.argmax(equal)) if len(equal) else 0
        return i if len(equal) and equal[i] else -1

    def index(self, config: Any, start: int = 0, stop: int | None = None) -> int:
        """The first row equal to ``config`` (within start..stop-1); ValueError if there is none, as ``list``."""
        lo, hi, _ = slice(start, stop).indices(len(self))
        i = self[lo:hi].find(config)  # a row slice is a view: nothing copied
        if i < 0:
            raise ValueError(f"{config!r} is not in the configurations")
        return lo + i

    def __contains__(self, config: object) -> bool:
        return isinstance(config, str) and self.find(config) >= 0

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Configurations):
            return self.n_segments == other.n_segments and np.array_equal(self.bits, other.bits)
        if isinstance(other, (list, tuple)):
            return len(other) == len(self) and all(a == b for a, b in zip(self, other))
        return NotImplemented

    def __repr__(self) -> str:
        head = ", ".join(self.strings(0, 3)) + (", ..." if len(self) > 3 else "")
        return f"Configurations({len(self)} of {self.n_segments} segments: {head})"
