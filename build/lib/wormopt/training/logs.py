"""``training.mcap`` across process lives: one segment per life, merged when the run is done.

The first life writes ``training.mcap``; a life resumed at a resume point of ``C`` timesteps writes
``training.resume-C.mcap``. Either may be a ``.part`` left by a killed process. A life resumed at ``C``
keeps every earlier message logged at or before ``C`` (training topics are logged at
``timesteps x NS_PER_TIMESTEP``; what came after ``C`` is done again), so segment ``i`` contributes
its messages in ``(start_i, start_{i+1}]``. When the run is done the segments are merged into
``training.mcap``, exactly the file an uninterrupted run writes (the tests compare them).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.reader import make_reader

from wormopt.mcap.splice import complete, splice
from wormopt.training.callbacks import NS_PER_TIMESTEP

FINAL = "training.mcap"
_RESUMED = re.compile(r"^training\.resume-(\d+)\.mcap(\.part)?$")


@dataclass(frozen=True)
class Segment:
    """One life's log: ``start`` is the resume point it continued from [timesteps] (None: the first life)."""

    start: int | None
    path: Path

    @property
    def low_ns(self) -> float:
        return -math.inf if self.start is None else self.start * NS_PER_TIMESTEP


def segments(run_dir: Path) -> list[Segment]:
    """The run's segments in life order (first life first)."""
    run_dir = Path(run_dir)
    found = [Segment(None, p) for p in (run_dir / FINAL, run_dir / (FINAL + ".part")) if p.is_file()][:1]
    for path in run_dir.iterdir():
        match = _RESUMED.match(path.name)
        if match:
            found.append(Segment(int(match.group(1)), path))
    return sorted(found, key=lambda s: -1 if s.start is None else s.start)


def segment_path(run_dir: Path, resume_at: int | None) -> Path:
    """Where a new life's log goes; a stale segment of the same resume point is removed first."""
    if resume_at is None:
        return Path(run_dir) / FINAL
    path = Path(run_dir) / f"training.resume-{resume_at}.mcap"
    for stale in (path, path.with_name(path.name + ".part")):
        stale.unlink(missing_ok=True)
    return path


def _kept(segs: list[Segment], until_ns: float) -> Iterator[tuple[Segment, float]]:
    """Each segment with the upper end of the log times it contributes."""
    for i, seg in enumerate(segs):
        yield seg, segs[i + 1].low_ns if i + 1 < len(segs) else until_ns


def earlier_messages(run_dir: Path, resume_at: int) -> list[tuple[str, int, dict[str, Any]]]:
    """(topic, log time [ns], message) of the JSON training topics a life resumed at ``resume_at`` keeps."""
    segs = [s for s in segments(run_dir) if s.start is None or s.start < resume_at]
    out = []
    for seg, high in _kept(segs, resume_at * NS_PER_TIMESTEP):
        with complete(seg.path) as path, open(path, "rb") as f:
            for _, channel, message in make_reader(f).iter_messages():
                if seg.low_ns < message.log_time <= high and channel.topic.startswith("/train/"):
                    out.append((channel.topic, message.log_time, json.loads(message.data)))
    return out


def merge(run_dir: Path) -> Path:
    """Write every segment's kept messages into ``training.mcap`` and remove the resumed segments.

    Metadata and attachments come from the last life (its config holds any extended ``total_timesteps``).
    """
    segs = segments(run_dir)
    target = Path(run_dir) / FINAL
    if [s.start for s in segs] == [None] and segs[0].path == target:
        return target  # never resumed: already the whole log
    splice([(seg.path, seg.low_ns, high) for seg, high in _kept(segs, math.inf)], target)
    for seg in segs:
        if seg.path != target:
            seg.path.unlink(missing_ok=True)
    return target


def clear(run_dir: Path) -> None:
    """Remove every segment: a run that starts from zero in a dead run's directory keeps none of its log."""
    for seg in segments(run_dir):
        seg.path.unlink(missing_ok=True)
