"""Atomic writes for the pictures, and the error raised when an animation cannot be written.

Every file appears complete or not at all: it is written to a temporary file in the same folder and moved into
place with ``os.replace`` (the same scheme as the run directory's files, kept here so that viz imports nothing above
the simulator).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from wormopt.errors import WormoptError


class AnimationError(WormoptError):
    """An animation that cannot be written (codec missing, disk full, folder not writable); the run goes on.

    ``written`` holds the paths that were written all the same (e.g. the GIF when the MP4 had no codec).
    """

    def __init__(self, message: str, written: list[Path] | None = None) -> None:
        super().__init__(message)
        self.written = list(written or [])


@contextmanager
def atomic_target(path: Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (same suffix, so writers pick the right format); on success it
    replaces ``path``, on any error it is removed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_bytes_atomic(path: Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically and durably; returns ``path``."""
    path = Path(path)
    with atomic_target(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
    return path
