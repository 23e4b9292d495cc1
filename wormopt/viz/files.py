"""Atomic writes for the pictures, and the error raised when an animation cannot be written.

Every file appears complete or not at all: it is written to a temporary file in the same folder and moved into
place with ``os.replace``, with the run files' permissions (``wormopt.record.files``). Writers that want a path
of their own (ffmpeg) get one from :func:`atomic_target`.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from wormopt.errors import WormoptError
from wormopt.record.files import file_mode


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
        os.chmod(tmp, file_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
