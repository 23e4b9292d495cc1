"""An on-disk store of oracle tables, keyed by the physics that decides a velocity (docs/model.md §6: exact reuse).

The key hashes every parameter that changes a velocity: the dynamics (including how idle and masked segments
behave), the gait, ``sim.dt`` / ``warmup_cycles`` / ``measure_cycles`` / ``steady*`` and the masked set;
not ``sim.threads`` or ``sim.trajectory_hz``, which change no number; and the simulator's source, so tables
of an edited kernel are never read back. Files are written atomically (:mod:`wormopt.atomic`) with the umask's
mode, so concurrent training, search and report jobs can share one root directory.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict
from functools import lru_cache
from pathlib import Path

import numpy as np

from wormopt.atomic import write_with
from wormopt.model.constraint import Constraint
from wormopt.model.params import WormModel
from wormopt.simulator.configs import Configurations
from wormopt.simulator.oracle import COLUMNS, OracleTable

FORMAT = 2  # bump when the stored columns or the scheme change
# the code that turns parameters into velocities: an edited kernel must not read tables of the old one
SIMULATOR_SOURCES = ("kernels.py", "body_kernel.py", "engine.py", "steady.py")


@lru_cache(maxsize=1)
def simulator_digest() -> str:
    """Hex SHA-256 of the simulator's source files (:data:`SIMULATOR_SOURCES`)."""
    digest = hashlib.sha256()
    for name in SIMULATOR_SOURCES:
        digest.update((Path(__file__).parent / name).read_bytes())
    return digest.hexdigest()


def physics_key(model: WormModel, masked: frozenset[int]) -> str:
    """Hex SHA-256 of every parameter that changes a velocity, and of the simulator's code (see the module
    docstring)."""
    sim = model.sim
    content = {
        "format": FORMAT,
        "simulator": simulator_digest(),
        "dynamics": asdict(model.dynamics),
        "gait": {**asdict(model.gait), "dphi": model.gait.phase_step(model.n)},
        "sim": {
            "dt": sim.dt,
            "warmup_cycles": sim.warmup_cycles,
            "measure_cycles": sim.measure_cycles,
            "steady": [sim.steady, sim.steady_rtol, sim.steady_atol],  # the detector moves velocities slightly
        },
        "masked": sorted(masked),
    }
    return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()


class OracleStore:
    """Oracle tables under ``root``, one ``.npz`` per (physics, constraint, shard). ``simulated`` counts the
    configurations simulated by enumerations that missed the store. The configurations are stored packed
    (``config_bits``, uint8 (R, ceil(N/8)), :class:`~wormopt.simulator.configs.Configurations`' bits) and read
    back as they are: no row is decoded into a string."""

    def __init__(self, root: str | os.PathLike[str]) -> None:
        self.root = Path(root)
        self.simulated = 0

    def path(self, model: WormModel, constraint: Constraint, shard: tuple[int, int] | None = None) -> Path:
        budget = "all" if constraint.budget is None else f"k{constraint.budget}"
        part = "" if shard is None else f"-shard{shard[0]}of{shard[1]}"
        return self.root / f"{physics_key(model, constraint.masked)[:32]}-n{model.n}-{budget}{part}.npz"

    @contextmanager
    def lock(self, model: WormModel, constraint: Constraint, shard: tuple[int, int] | None = None) -> Iterator[None]:
        """Hold the entry's exclusive lock (``flock`` on a ``.lock`` file beside it, released by the system if
        the process dies): whoever enumerates an entry holds it, and the others wait, then read the table."""
        path = self.path(model, constraint, shard).with_suffix(".lock")
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            yield
        finally:
            os.close(fd)  # closing the descriptor releases the lock

    def load(
        self, model: WormModel, constraint: Constraint, shard: tuple[int, int] | None = None
    ) -> OracleTable | None:
        path = self.path(model, constraint, shard)
        if not path.exists():
            return None
        with np.load(path) as data:
            return OracleTable(  # asarray: no copy of a column that has its dtype already
                Configurations(data["config_bits"], model.n),
                np.asarray(data["n_active"], dtype=int),
                *(np.asarray(data[name], dtype=np.float64) for name in COLUMNS[2:]),
            )

    def save(
        self, table: OracleTable, model: WormModel, constraint: Constraint, shard: tuple[int, int] | None = None
    ) -> Path:
        path = self.path(model, constraint, shard)
        path.parent.mkdir(parents=True, exist_ok=True)
        columns = {name: getattr(table, name) for name in COLUMNS[2:]}
        if table.config.n_segments != model.n:
            raise ValueError(f"a table of {table.config.n_segments} segments is not stored as one of {model.n}")
        return write_with(
            path, lambda f: np.savez(f, config_bits=table.config.bits, n_active=table.n_active, **columns)
        )
