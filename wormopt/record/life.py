"""One owner of a run's life: its lock, its record from ``running`` to a final status, and signals.

    with RunLife(run_dir, record) as life:       # lock run_dir, write status running
        ...                                      # life.update(timesteps=...) at resume points
        life.finish(Status.done, config=..., velocity_mps=...)

- Liveness: the process that owns a run holds an exclusive ``flock`` on ``run_dir/.lock`` for the
  whole life; the kernel drops it when the process dies, even by SIGKILL. A record that says
  ``running`` while nobody holds the lock is a dead run (:func:`is_alive`), to be resumed.
- SIGTERM (a cluster's time limit, ``scancel``, a preempting scheduler) is raised as
  :class:`Preempted`, a ``KeyboardInterrupt``, so it ends a run the way Ctrl-C does: ``interrupted``,
  resumable from its last resume point.
- Leaving the block without ``finish``: Ctrl-C or SIGTERM write ``interrupted``, any other exception
  ``failed`` with its first line; the exception goes on up.
"""

from __future__ import annotations

import fcntl
import os
import signal
import socket
import threading
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import replace
from datetime import datetime, timezone
from pathlib import Path
from types import FrameType, TracebackType
from typing import Any

from wormopt.errors import WormoptError
from wormopt.record import record as records
from wormopt.record.files import provenance
from wormopt.record.record import Marker, RunRecord, Status

LOCK = ".lock"


class Preempted(KeyboardInterrupt):
    """SIGTERM arrived: stop like Ctrl-C, leaving a resumable run."""


class RunBusy(WormoptError):
    """Another live process owns the run directory."""


def now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _try_lock(run_dir: Path) -> int | None:
    """An fd holding the run's exclusive lock, or None if a live process holds it."""
    fd = os.open(Path(run_dir) / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None
    return fd


def is_alive(run_dir: Path) -> bool:
    """Whether a live process owns ``run_dir`` (holds its lock); this process counts."""
    if holds(run_dir):
        return True
    if not (Path(run_dir) / LOCK).exists():
        return False
    fd = _try_lock(run_dir)
    if fd is None:
        return True
    os.close(fd)  # closing drops the lock we just took
    return False


def _raise_preempted(signum: int, frame: FrameType | None) -> None:
    raise Preempted(f"signal {signum}")


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Within the block SIGTERM raises :class:`Preempted` (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGTERM, _raise_preempted)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


class RunLife:
    """Context manager owning ``record.run_dir`` for one process; see the module docstring."""

    def __init__(self, record: RunRecord, index: Any = None) -> None:
        self.record = record
        self.index = index  # a RunIndex to register the run in, or None
        self._held = False
        self._signals = ExitStack()  # SIGTERM as an interrupt for the life of the run
        self.finished = False

    @property
    def run_dir(self) -> Path:
        return self.record.path

    def __enter__(self) -> RunLife:
        if not acquire(self.run_dir):
            raise RunBusy(f"{self.run_dir} is in use by another live process")
        self._held = True
        prov = provenance()
        self.record = replace(
            self.record,
            status=Status.running,
            host=socket.gethostname(),
            pid=os.getpid(),
            started=self.record.started or now(),
            versions=prov["versions"],
            git_commit=prov["git_commit"],
        )
        self._write()
        if self.index is not None:
            self.index.register(self.record)
        self._signals.enter_context(sigterm_as_interrupt())
        return self

    def update(self, **result: Any) -> None:
        """Merge ``result`` into the record and write it (a resume point, progress)."""
        self.record.result.update(result)
        self._write()

    def finish(self, status: Status | Marker = Status.done, error: str | None = None, **result: Any) -> RunRecord:
        self.record.result.update(result)
        self.record.status, self.record.error = status, error
        self._write()
        self.finished = True
        return self.record

    def _write(self) -> None:
        self.record.updated = now()
        records.write(self.record)

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        try:
            if not self.finished:
                if exc is None or isinstance(exc, KeyboardInterrupt):
                    self.finish(Status.interrupted)
                else:
                    line = (str(exc).strip().splitlines() or [""])[0]
                    self.finish(Status.failed, error=f"{type(exc).__name__}: {line}")
        finally:
            self._signals.close()
            if self._held:
                release(self.run_dir)
                self._held = False


# -- claims: a process may take the same run's lock again (a sweep job claims its directory, then the run
# it starts there claims it too); other processes are kept out until the last release.
_HELD: dict[Path, list[int]] = {}  # run_dir -> [fd, count]


def acquire(run_dir: Path) -> bool:
    """Take ``run_dir``'s lock for this process (reentrant); False if another live process holds it."""
    key = Path(run_dir).resolve()
    if key in _HELD:
        _HELD[key][1] += 1
        return True
    key.mkdir(parents=True, exist_ok=True)
    fd = _try_lock(key)
    if fd is None:
        return False
    _HELD[key] = [fd, 1]
    return True


def release(run_dir: Path) -> None:
    key = Path(run_dir).resolve()
    held = _HELD.get(key)
    if held is None:
        return
    held[1] -= 1
    if held[1] == 0:
        os.close(held[0])
        del _HELD[key]


def holds(run_dir: Path) -> bool:
    """Whether this process holds ``run_dir``'s lock."""
    return Path(run_dir).resolve() in _HELD


@contextmanager
def claim(run_dir: Path) -> Iterator[bool]:
    """``with claim(d) as held:`` held is False when another live process owns ``d``."""
    held = acquire(run_dir)
    try:
        yield held
    finally:
        if held:
            release(run_dir)
