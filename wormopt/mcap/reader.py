"""Reading finished MCAP logs: messages decoded to dicts (or flat rows for pandas), the metadata record, the
attachments.

JSON messages are returned as parsed. Protobuf messages (``/worm/scene``) are decoded by the
schema stored in the file itself (its FileDescriptorSet), so a file needs nothing else to be read,
and returned by :func:`message_to_dict`.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from google.protobuf import descriptor_pool, message_factory
from google.protobuf.descriptor import Descriptor
from google.protobuf.descriptor_pb2 import FileDescriptorSet
from google.protobuf.message import Message as ProtobufMessage
from mcap.reader import make_reader
from mcap.records import Schema

from wormopt.mcap.writer import METADATA_NAME

_TIME_TYPES = ("google.protobuf.Timestamp", "google.protobuf.Duration")


@functools.lru_cache(maxsize=256)  # bounded: every file read builds its own descriptors
def _fields(descriptor: Descriptor) -> list[tuple[str, bool, bool]]:
    """(name, is a message, is repeated) of each field, worked out once per message type."""
    return [(f.name, f.message_type is not None, f.is_repeated) for f in descriptor.fields]


def message_to_dict(message: ProtobufMessage) -> dict[str, Any]:
    """Every field of ``message`` by its ``.proto`` name, unset ones at their defaults: nested
    messages as dicts, repeated fields as lists, enums as their numbers, and
    ``google.protobuf.Timestamp`` / ``Duration`` as ``{"sec": s, "nsec": ns}`` (Foxglove's time shape)."""
    descriptor = message.DESCRIPTOR
    if descriptor.full_name in _TIME_TYPES:
        return {"sec": message.seconds, "nsec": message.nanos}
    out: dict[str, Any] = {}
    for name, nested, repeated in _fields(descriptor):
        value = getattr(message, name)
        if nested:
            out[name] = [message_to_dict(v) for v in value] if repeated else message_to_dict(value)
        else:
            out[name] = list(value) if repeated else value
    return out


def protobuf_type(schema: Schema) -> type[ProtobufMessage]:
    """The message class that ``schema`` (encoding ``protobuf``: a FileDescriptorSet, dependencies
    first) defines under ``schema.name``, built in a pool of its own from the file's bytes alone."""
    pool = descriptor_pool.DescriptorPool()
    for file in FileDescriptorSet.FromString(schema.data).file:
        pool.Add(file)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


def _decoder(path: Path, schema: Schema | None, topic: str, encoding: str) -> Callable[[bytes], dict[str, Any]]:
    if encoding == "json":
        return json.loads
    if encoding == "protobuf" and schema is not None and schema.encoding == "protobuf":
        message_type = protobuf_type(schema)
        return lambda data: message_to_dict(message_type.FromString(data))
    raise ValueError(f"{path}: topic {topic!r} is {encoding!r}; only json and protobuf are read")


def read_messages(path: Path, topic: str | None = None) -> list[tuple[str, int, dict[str, Any]]]:
    """(topic, log time [ns], decoded message) of a finished file, in log-time order; only ``topic``'s
    if given. JSON messages as parsed, protobuf ones by :func:`message_to_dict`."""
    decoders: dict[int, Callable[[bytes], dict[str, Any]]] = {}  # channel id -> decoder
    out = []
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(topics=None if topic is None else [topic]):
            decode = decoders.get(channel.id)
            if decode is None:
                decode = decoders[channel.id] = _decoder(path, schema, channel.topic, channel.message_encoding)
            out.append((channel.topic, message.log_time, decode(message.data)))
    return out


def read_rows(path: Path, topic: str | None = None) -> list[dict[str, Any]]:
    """The messages of :func:`read_messages` as flat rows for ``pandas.DataFrame``: ``topic``, ``log_time_ns``
    and the message's own top-level fields (nested ones stay dicts and lists)."""
    return [{"topic": name, "log_time_ns": ns, **message} for name, ns, message in read_messages(path, topic)]


def read_metadata(path: Path) -> dict[str, str]:
    """The key-value pairs of the file's ``"wormopt"`` Metadata record(s)."""
    with open(path, "rb") as f:
        out: dict[str, str] = {}
        for record in make_reader(f).iter_metadata():
            if record.name == METADATA_NAME:
                out.update(record.metadata)
        return out


def read_attachments(path: Path) -> dict[str, str]:
    """Attachment name -> text (UTF-8)."""
    with open(path, "rb") as f:
        return {a.name: a.data.decode("utf-8") for a in make_reader(f).iter_attachments()}
