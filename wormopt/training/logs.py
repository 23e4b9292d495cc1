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
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.reader import make_reader
from mcap.writer import Writer

from wormopt.record.files import write_atomic
from wormopt.runs.mcap_log import COMPRESSION, recover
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


@contextmanager
def _complete(path: Path) -> Iterator[Path]:
    """``path`` itself, or for a ``.part`` its readable prefix as a complete temporary file."""
    if path.suffix != ".part":
        yield path
        return
    with tempfile.TemporaryDirectory(dir=path.parent) as tmp:
        yield recover(path, Path(tmp) / "segment.mcap").path


def _kept(segs: list[Segment], until_ns: float) -> Iterator[tuple[Segment, float]]:
    """Each segment with the upper end of the log times it contributes."""
    for i, seg in enumerate(segs):
        yield seg, segs[i + 1].low_ns if i + 1 < len(segs) else until_ns


def earlier_messages(run_dir: Path, resume_at: int) -> list[tuple[str, int, dict[str, Any]]]:
    """(topic, log time [ns], message) of the JSON training topics a life resumed at ``resume_at`` keeps."""
    segs = [s for s in segments(run_dir) if s.start is None or s.start < resume_at]
    out = []
    for seg, high in _kept(segs, resume_at * NS_PER_TIMESTEP):
        with _complete(seg.path) as path, open(path, "rb") as f:
            for _, channel, message in make_reader(f).iter_messages():
                if seg.low_ns < message.log_time <= high and channel.topic.startswith("/train/"):
                    out.append((channel.topic, message.log_time, json.loads(message.data)))
    return out


def merge(run_dir: Path) -> Path:
    """Write every segment's kept messages into ``training.mcap`` (atomically) and remove the resumed segments.

    Metadata and attachments come from the last life (its config holds any extended ``total_timesteps``).
    """
    segs = segments(run_dir)
    if [s.start for s in segs] == [None] and segs[0].path.name == FINAL:
        return segs[0].path  # never resumed: already the whole log
    target = Path(run_dir) / FINAL
    with tempfile.TemporaryDirectory(dir=run_dir) as tmp:
        merged = Path(tmp) / FINAL
        with open(merged, "wb") as out:
            writer = Writer(out, compression=COMPRESSION)
            writer.start(profile="", library="wormopt")
            schemas: dict[tuple[str, str, bytes], int] = {}
            channels: dict[tuple[str, str, int], int] = {}
            for i, (seg, high) in enumerate(_kept(segs, math.inf)):
                with _complete(seg.path) as path, open(path, "rb") as f:
                    reader = make_reader(f)
                    if i == len(segs) - 1:
                        for meta in reader.iter_metadata():
                            writer.add_metadata(meta.name, meta.metadata)
                        for a in reader.iter_attachments():
                            writer.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
                    for schema, channel, message in reader.iter_messages(log_time_order=False):
                        if not seg.low_ns < message.log_time <= high:
                            continue
                        skey = (schema.name, schema.encoding, schema.data) if schema else ("", "", b"")
                        if skey not in schemas:
                            schemas[skey] = writer.register_schema(*skey) if schema else 0
                        ckey = (channel.topic, channel.message_encoding, schemas[skey])
                        if ckey not in channels:
                            channels[ckey] = writer.register_channel(*ckey, metadata=dict(channel.metadata))
                        writer.add_message(channels[ckey], message.log_time, message.data, message.publish_time)
            writer.finish()
        write_atomic(target, merged.read_bytes())
    for seg in segs:
        if seg.path != target:
            seg.path.unlink(missing_ok=True)
    return target


def clear(run_dir: Path) -> None:
    """Remove every segment: a run that starts from zero in a dead run's directory keeps none of its log."""
    for seg in segments(run_dir):
        seg.path.unlink(missing_ok=True)
