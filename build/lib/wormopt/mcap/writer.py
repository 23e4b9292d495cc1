"""Writing an MCAP log: :class:`McapLog`, its ``.part`` life and its flushes.

A log is written to ``<path>.part`` and renamed to ``<path>`` only when it is finished, so a file
at the final path is always complete. A ``.part`` left by a crash or a killed run keeps every
chunk that reached the disk; :func:`wormopt.mcap.recover` turns it into a complete file.
Log times are integer nanoseconds; every message's publish time equals its log time.
"""

from __future__ import annotations

import json
import operator
import os
from collections.abc import Callable
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from google.protobuf.message import Message as ProtobufMessage
from mcap.writer import CompressionType, Writer

from wormopt.mcap.schemas import file_descriptor_set

CHUNK_SIZE = 256 * 1024  # bytes of uncompressed records after which a chunk is written out
METADATA_NAME = "wormopt"
LIBRARY = "wormopt"

_Encoder = Callable[[Any, str], bytes]  # (message, where it goes, for errors) -> the message's bytes


def start_writer(stream: IO[bytes]) -> Writer:
    """An MCAP writer on ``stream`` with wormopt's chunking (zstd, :data:`CHUNK_SIZE`), header written."""
    writer = Writer(stream, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
    writer.start(profile="", library=LIBRARY)
    return writer


def _fsync_close(stream: IO[bytes]) -> None:
    try:
        stream.flush()
        os.fsync(stream.fileno())
    finally:
        stream.close()


def _media_type(name: str) -> str:
    return "application/yaml" if name.endswith(".yaml") else "text/plain"


def _json_bytes(message: dict[str, Any], where: str) -> bytes:
    try:
        return json.dumps(message, allow_nan=False, separators=(",", ":")).encode("utf-8")
    except (TypeError, ValueError) as e:
        raise type(e)(f"message on {where} is not JSON (NaN and infinity are not allowed): {e}") from e


def _protobuf_encoder(message_type: type[ProtobufMessage]) -> _Encoder:
    def encode(message: ProtobufMessage, where: str) -> bytes:
        if type(message) is not message_type:
            name = message_type.DESCRIPTOR.full_name
            raise TypeError(f"message on {where} must be a {name}, got {type(message).__name__}")
        return message.SerializeToString()

    return encode


class McapLog:
    """Context manager writing an MCAP file of JSON (jsonschema) and protobuf messages.

    ``metadata`` becomes one Metadata record named ``"wormopt"``; each ``attachments`` entry
    (file name -> text) an Attachment with log and create time 0. Every ``flush_every`` messages
    the open chunk is written and the file flushed, so a killed process loses at most that many.
    On a normal exit the file is finished, fsynced and renamed from :attr:`part_path` to
    :attr:`path`; on an exception the ``.part`` is flushed, closed and left for recovery.
    """

    def __init__(
        self,
        path: Path,
        *,
        metadata: dict[str, str] | None = None,
        attachments: dict[str, str] | None = None,
        flush_every: int = 256,
    ) -> None:
        if flush_every < 1:
            raise ValueError(f"flush_every must be >= 1, got {flush_every}")
        self._path = Path(path)
        self._part = self._path.with_name(self._path.name + ".part")
        self._flush_every = flush_every
        self._channels: dict[str, tuple[int, _Encoder]] = {}  # topic -> (channel id, encoder)
        self._unflushed = 0
        self._closed = False
        self._file = open(self._part, "wb")
        try:
            self._writer = start_writer(self._file)
            if metadata is not None:
                self._writer.add_metadata(METADATA_NAME, dict(metadata))
            for name, text in (attachments or {}).items():
                self._writer.add_attachment(
                    create_time=0, log_time=0, name=name, media_type=_media_type(name), data=text.encode("utf-8")
                )
            self._file.flush()  # header, metadata and attachments are on disk before any message
        except BaseException:  # no message was written: nothing in the .part is worth recovering
            self._file.close()
            self._part.unlink()
            raise

    @property
    def path(self) -> Path:
        """The final path, which exists once the log is closed."""
        return self._path

    @property
    def part_path(self) -> Path:
        """Where the log is written until it is closed: ``path`` + ``.part``."""
        return self._part

    def register(self, topic: str, schema_name: str, schema: dict[str, Any]) -> None:
        """Add a jsonschema-encoded schema and a ``json`` channel for ``topic``; it takes dicts."""
        data = json.dumps(schema).encode("utf-8")
        self._add_channel(topic, schema_name, "jsonschema", data, "json", _json_bytes)

    def register_protobuf(self, topic: str, message_type: type[ProtobufMessage]) -> None:
        """Add ``message_type``'s schema (its FileDescriptorSet, named by its full name) and a ``protobuf``
        channel for ``topic``; it takes instances of ``message_type``."""
        data = file_descriptor_set(message_type).SerializeToString()
        name = message_type.DESCRIPTOR.full_name
        self._add_channel(topic, name, "protobuf", data, "protobuf", _protobuf_encoder(message_type))

    def _add_channel(
        self, topic: str, name: str, schema_encoding: str, data: bytes, encoding: str, encode: _Encoder
    ) -> None:
        self._check_open()
        if topic in self._channels:
            raise ValueError(f"topic {topic!r} is already registered")
        schema_id = self._writer.register_schema(name=name, encoding=schema_encoding, data=data)
        channel_id = self._writer.register_channel(topic=topic, message_encoding=encoding, schema_id=schema_id)
        self._channels[topic] = (channel_id, encode)

    def write(self, topic: str, log_time_ns: int, message: Any) -> None:
        """Add ``message`` (a dict on a JSON topic, NaN and infinity refused; the registered protobuf
        type on a protobuf topic) to ``topic`` at ``log_time_ns`` [ns]."""
        self._check_open()
        channel = self._channels.get(topic)
        if channel is None:
            raise ValueError(f"topic {topic!r} is not registered; call register() first")
        log_time = operator.index(log_time_ns)
        if log_time < 0:
            raise ValueError(f"log time on {topic!r} must be >= 0 ns, got {log_time}")
        channel_id, encode = channel
        data = encode(message, f"{topic!r} at {log_time} ns")
        self._writer.add_message(channel_id=channel_id, log_time=log_time, data=data, publish_time=log_time)
        self._unflushed += 1
        if self._unflushed >= self._flush_every:
            self.flush()

    def flush(self) -> None:
        """Write the open chunk and flush the file, so everything written so far is recoverable."""
        self._check_open()
        self._writer.flush()  # finishes the chunk in progress, then flushes the stream
        self._unflushed = 0

    def close(self) -> None:
        """Finish the file (summary and footer), fsync it and rename it to :attr:`path`."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.finish()
        finally:
            _fsync_close(self._file)
        os.replace(self._part, self._path)

    def abort(self) -> None:
        """Flush and close without finishing: the ``.part`` stays, readable by recovery."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.flush()
        finally:
            self._file.close()

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"{self._path} is closed")

    def __enter__(self) -> McapLog:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if exc is None:
            self.close()
            return
        try:
            self.abort()
        except Exception as e:  # keep the original error; say the .part may be short
            if hasattr(exc, "add_note"):  # Python >= 3.11
                exc.add_note(f"flushing {self._part} also failed: {e!r}")
