"""Atomic file writes: a reader sees the old file or the whole new one, never part of one.

Every writer of the package goes through :func:`atomic_path`: the content goes to a temporary file beside the
target (same folder, so the rename never crosses file systems) with a unique name (two writers of one target never
share a temporary file), is flushed to disk with ``fsync``, gets the mode ``open()`` would give (0666 less the
umask: ``mkstemp`` alone gives 0600, unreadable to a group on a shared cluster) and is renamed over the target. On
any error, interrupts included, the temporary file is removed and the target is left as it was.

This module imports nothing of wormopt, so every layer can use it.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO


def file_mode() -> int:
    """0666 less the process's current umask, read without changing it (``os.umask`` would have to set it)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return 0o666 & ~int(line.split()[1], 8)
    except OSError:
        pass
    return 0o644  # no /proc: the usual umask 022's mode


@contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a new, empty temporary file beside ``path`` with ``path``'s suffix (writers that choose a format by
    name, such as ffmpeg or ``np.savez``, pick the right one). Write it under any name-taking API; when the block
    ends it is synced, given :func:`file_mode` and renamed onto ``path``; on an error it is removed. Missing parent
    folders are made."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{path.suffix}", dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        fd = os.open(tmp, os.O_RDONLY)  # the writer may have closed or replaced the file: sync what is there now
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.chmod(tmp, file_mode())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_with(path: str | os.PathLike[str], writer: Callable[[IO[bytes]], object]) -> Path:
    """Atomically write ``path`` with ``writer(f)``, ``f`` a binary file open for writing (stream blocks into
    it, ``np.savez(f, ...)``, an MCAP writer); returns ``path``."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            writer(f)
    return Path(path)


def write_atomic(path: str | os.PathLike[str], data: str | bytes) -> Path:
    """Atomically write ``data`` to ``path``: bytes as they are, text as UTF-8; returns ``path``."""
    payload = data.encode() if isinstance(data, str) else data
    return write_with(path, lambda f: f.write(payload))
