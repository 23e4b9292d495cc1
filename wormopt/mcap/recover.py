"""Recovery: the readable part of a truncated or unfinished MCAP file, rewritten as a complete one.

A chunk's records count only once the whole chunk is on disk and its CRC checks, so a file cut
anywhere (a crash, a killed run, a copy that stopped) gives back every complete chunk before the cut.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from mcap.exceptions import McapError
from mcap.records import Attachment, Channel, McapRecord, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from wormopt.atomic import write_with
from wormopt.mcap.writer import start_writer

MAGIC = b"\x89MCAP0\r\n"

# Errors a stream reader raises where a file stops being readable: end of file inside a record
# (EndOfFile is an McapError; a short fixed-width field is a struct.error) or a damaged chunk
# (CRC mismatch, broken UTF-8: ValueError).
_DAMAGE = (McapError, struct.error, ValueError)


@dataclass(frozen=True)
class RecoveryReport:
    """What :func:`recover` wrote: the file, its message count, and whether the input ended early."""

    path: Path
    messages: int
    truncated: bool


def _readable_records(path: Path) -> tuple[list[McapRecord], bool]:
    """Every complete record of ``path`` (chunks opened) up to the first damage, and whether there was any."""
    with open(path, "rb") as f:
        if f.read(len(MAGIC)) != MAGIC:
            raise ValueError(f"{path} is not an MCAP file")
        f.seek(0)
        records: list[McapRecord] = []
        try:
            # a chunk's records are yielded only once the whole chunk is read and its CRC checked
            for record in StreamReader(f, validate_crcs=True).records:
                records.append(record)
        except _DAMAGE:
            return records, True
        return records, False


def _default_target(path: Path) -> Path:
    if path.suffix == ".part":
        final = path.with_suffix("")
        if not final.exists():
            return final
        path = final
    return path.with_name(path.stem + ".recovered.mcap")


def recover(path: Path, out: Path | None = None) -> RecoveryReport:
    """Rewrite the readable part of a truncated or unfinished MCAP file as a complete file.

    Keeps schemas, channels, messages, attachments and metadata that were complete before the
    first damaged or missing byte, whatever their encodings. ``out`` defaults to ``path`` without
    ``.part``, or to ``<stem>.recovered.mcap`` if that exists or ``path`` is not a ``.part`` (an
    existing file of that name is replaced). Written atomically (:mod:`wormopt.atomic`).
    A file that does not start with the MCAP magic is a ValueError.
    """
    path = Path(path)
    records, truncated = _readable_records(path)
    target = _default_target(path) if out is None else Path(out)
    messages: list[int] = []  # the count, out of the writer callback
    write_with(target, lambda f: messages.append(_rewrite(records, f)))
    return RecoveryReport(target, messages[0], truncated)


def _rewrite(records: list[McapRecord], f: IO[bytes]) -> int:
    """Write ``records`` as a complete MCAP file into ``f``; returns how many messages it holds."""
    schemas: dict[int, int] = {0: 0}  # id in the input -> id in the output; 0 is "no schema"
    channels: dict[int, int] = {}
    messages = 0
    writer = start_writer(f)
    for record in records:  # a finished file repeats schemas and channels in its summary
        if isinstance(record, Schema) and record.id not in schemas:
            schemas[record.id] = writer.register_schema(record.name, record.encoding, record.data)
        elif isinstance(record, Channel) and record.id not in channels and record.schema_id in schemas:
            channels[record.id] = writer.register_channel(
                record.topic, record.message_encoding, schemas[record.schema_id], record.metadata
            )
        elif isinstance(record, Message) and record.channel_id in channels:
            writer.add_message(
                channels[record.channel_id], record.log_time, record.data, record.publish_time, record.sequence
            )
            messages += 1
        elif isinstance(record, Attachment):
            writer.add_attachment(record.create_time, record.log_time, record.name, record.media_type, record.data)
        elif isinstance(record, Metadata):
            writer.add_metadata(record.name, record.metadata)
    writer.finish()
    return messages
