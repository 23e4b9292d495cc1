"""The error raised when an animation cannot be written. (The pictures are written by :mod:`wormopt.atomic`:
each file appears complete or not at all.)"""

from __future__ import annotations

from pathlib import Path

from wormopt.errors import WormoptError


class AnimationError(WormoptError):
    """An animation that cannot be written (codec missing, disk full, folder not writable); the run goes on.

    ``written`` holds the paths that were written all the same (e.g. the GIF when the MP4 had no codec).
    """

    def __init__(self, message: str, written: list[Path] | None = None) -> None:
        super().__init__(message)
        self.written = list(written or [])
