"""MCAP logs of worm runs: JSON messages with jsonschema schemas, viewable in Foxglove.

Units are SI throughout: seconds, metres, metres per second, newtons. Log times are integer
nanoseconds since the start of the run (``t = 0 s`` is log time 0), and every message's
publish time equals its log time.

A log is written to ``<path>.part`` and renamed to ``<path>`` only when it is finished, so a
file at the final path is always complete. A ``.part`` left by a crash or a killed run keeps
every chunk that reached the disk; :func:`recover` turns it into a complete file.
"""

from __future__ import annotations

import json
import operator
import os
import struct
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Attachment, Channel, McapRecord, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from wormopt.simulator.engine import Trajectory

try:
    import zstandard  # noqa: F401

    COMPRESSION = CompressionType.ZSTD
except ImportError:  # pragma: no cover - depends on the environment
    try:
        import lz4.frame  # noqa: F401

        COMPRESSION = CompressionType.LZ4
    except ImportError:
        COMPRESSION = CompressionType.NONE

MAGIC = b"\x89MCAP0\r\n"
CHUNK_SIZE = 256 * 1024  # bytes of uncompressed records after which a chunk is written out
METADATA_NAME = "wormopt"
LIBRARY = "wormopt"

# Errors a stream reader raises where a file stops being readable: end of file inside a record
# (EndOfFile is an McapError; a short fixed-width field is a struct.error) or a damaged chunk
# (CRC mismatch, broken UTF-8: ValueError).
_DAMAGE = (McapError, struct.error, ValueError)


def _start_writer(stream: IO[bytes]) -> Writer:
    writer = Writer(stream, chunk_size=CHUNK_SIZE, compression=COMPRESSION)
    writer.start(profile="", library=LIBRARY)
    return writer


def _flush_writer(writer: Writer, stream: IO[bytes]) -> None:
    """Write the open chunk (with ``Writer.flush``, where the installed mcap has it) and flush ``stream``."""
    flush = getattr(writer, "flush", None)
    if flush is not None:
        flush()  # finishes the chunk in progress, then flushes the stream
    stream.flush()


def _fsync_close(stream: IO[bytes]) -> None:
    try:
        stream.flush()
        os.fsync(stream.fileno())
    finally:
        stream.close()


def _media_type(name: str) -> str:
    return "application/yaml" if name.endswith(".yaml") else "text/plain"


class McapLog:
    """Context manager writing an MCAP file of JSON messages (channels encoded ``json``).

    ``metadata`` becomes one Metadata record named ``"wormopt"``; each ``attachments`` entry
    (file name -> text) an Attachment with log and create time 0. Every ``flush_every`` messages
    the open chunk is written and the file flushed, so a killed process loses at most that many.
    On a normal exit the file is finished, fsynced and renamed from :attr:`part_path` to
    :attr:`path`; on an exception the ``.part`` is flushed, closed and left for :func:`recover`.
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
        self._channels: dict[str, int] = {}
        self._unflushed = 0
        self._closed = False
        self._file = open(self._part, "wb")
        try:
            self._writer = _start_writer(self._file)
            if metadata is not None:
                self._writer.add_metadata(METADATA_NAME, dict(metadata))
            for name, text in (attachments or {}).items():
                self._writer.add_attachment(
                    create_time=0, log_time=0, name=name, media_type=_media_type(name), data=text.encode("utf-8")
                )
            self._file.flush()  # header, metadata and attachments are on disk before any message
        except BaseException:
            self._file.close()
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
        """Add a jsonschema-encoded schema and a ``json`` channel for ``topic``."""
        self._check_open()
        if topic in self._channels:
            raise ValueError(f"topic {topic!r} is already registered")
        schema_id = self._writer.register_schema(
            name=schema_name, encoding="jsonschema", data=json.dumps(schema).encode("utf-8")
        )
        self._channels[topic] = self._writer.register_channel(topic=topic, message_encoding="json", schema_id=schema_id)

    def write(self, topic: str, log_time_ns: int, message: dict[str, Any]) -> None:
        """Add ``message`` to ``topic`` at ``log_time_ns`` [ns]; NaN and infinity are refused."""
        self._check_open()
        channel_id = self._channels.get(topic)
        if channel_id is None:
            raise ValueError(f"topic {topic!r} is not registered; call register() first")
        log_time = operator.index(log_time_ns)
        if log_time < 0:
            raise ValueError(f"log time on {topic!r} must be >= 0 ns, got {log_time}")
        try:
            data = json.dumps(message, allow_nan=False, separators=(",", ":")).encode("utf-8")
        except (TypeError, ValueError) as e:
            raise type(e)(
                f"message on {topic!r} at {log_time} ns is not JSON (NaN and infinity are not allowed): {e}"
            ) from e
        self._writer.add_message(channel_id=channel_id, log_time=log_time, data=data, publish_time=log_time)
        self._unflushed += 1
        if self._unflushed >= self._flush_every:
            self.flush()

    def flush(self) -> None:
        """Write the open chunk and flush the file, so everything written so far is recoverable."""
        self._check_open()
        _flush_writer(self._writer, self._file)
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
        """Flush and close without finishing: the ``.part`` stays, readable by :func:`recover`."""
        if self._closed:
            return
        self._closed = True
        try:
            _flush_writer(self._writer, self._file)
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


# -- schemas ---------------------------------------------------------------------------------


def _number(description: str) -> dict[str, Any]:
    return {"type": "number", "description": description}


def _array(items: dict[str, Any], description: str) -> dict[str, Any]:
    return {"type": "array", "items": items, "description": description}


def _object(title: str, description: str, properties: dict[str, Any]) -> dict[str, Any]:
    return {
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
        "required": list(properties),
    }


_FLOATS = {"type": "number"}
_BOOLS = {"type": "boolean"}
_T = _number("Simulation time [s]")

STATE_SCHEMA: dict[str, Any] = _object(
    "wormopt.State",
    "The M = N + 1 masses, head first",
    {
        "t": _T,
        "x": _array(_FLOATS, "Mass positions [m]"),
        "v": _array(_FLOATS, "Mass velocities [m/s]"),
        "centroid_x": _number("Mean of the mass positions [m]"),
        "centroid_v": _number("Mean of the mass velocities [m/s]"),
    },
)

SEGMENTS_SCHEMA: dict[str, Any] = _object(
    "wormopt.Segments",
    "The N segments, head first",
    {
        "t": _T,
        "length": _array(_FLOATS, "Segment lengths [m]"),
        "target": _array(_FLOATS, "Target lengths of the contraction wave [m]"),
        "active": _array(_BOOLS, "Whether each segment's actuator follows the wave"),
        "S": _array(_FLOATS, "Radial factor L0 / length [-]"),
    },
)

FORCES_SCHEMA: dict[str, Any] = _object(
    "wormopt.Forces",
    "Actuator and friction forces",
    {
        "t": _T,
        "actuator": _array(_FLOATS, "Actuator force of each segment [N]"),
        "friction": _array(_FLOATS, "Friction on each mass [N], positive opposes +x motion"),
        "stick": _array(_BOOLS, "Whether each mass is at rest after the step"),
    },
)


def _vector3(description: str) -> dict[str, Any]:
    return _object("foxglove.Vector3", description, {axis: _number(f"{axis} coordinate length") for axis in "xyz"})


def _pose(description: str) -> dict[str, Any]:
    quaternion = _object(
        "foxglove.Quaternion",
        "Quaternion denoting orientation in 3D space",
        {axis: _number(f"{axis} value") for axis in "xyzw"},
    )
    return _object(
        "foxglove.Pose",
        description,
        {"position": _vector3("Point denoting position in 3D space"), "orientation": quaternion},
    )


def _color(description: str) -> dict[str, Any]:
    return _object(
        "foxglove.Color",
        description,
        {
            name: _number(f"{word} value between 0 and 1")
            for name, word in (("r", "Red"), ("g", "Green"), ("b", "Blue"), ("a", "Alpha"))
        },
    )


def _time(title: str, description: str, signed: bool = False) -> dict[str, Any]:
    sec = {"type": "integer"} if signed else {"type": "integer", "minimum": 0}
    return {
        "type": "object",
        "title": title,
        "description": description,
        "properties": {"sec": sec, "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}},
    }


def _box_primitive(title: str, what: str) -> dict[str, Any]:
    return _object(
        title,
        f"A primitive representing a {what}",
        {
            "pose": _pose(f"Position of the center of the {what} and orientation of the {what}"),
            "size": _vector3(f"Size of the {what} along each axis"),
            "color": _color(f"Color of the {what}"),
        },
    )


def _unused(kind: str) -> dict[str, Any]:
    return _array({"type": "object"}, f"{kind} primitives (see foxglove.{kind}Primitive; wormopt sends none)")


def _string(description: str) -> dict[str, Any]:
    return {"type": "string", "description": description}


_DELETION_TYPE = {
    "title": "foxglove.SceneEntityDeletionType",
    "description": "What to delete",
    "oneOf": [
        {"title": "MATCHING_ID", "const": 0, "description": "The entity on this topic with the given id"},
        {"title": "ALL", "const": 1, "description": "Every entity on this topic"},
    ],
}

# Foxglove's published jsonschema for foxglove.SceneUpdate (foxglove-sdk schemas/jsonschema/SceneUpdate.json):
# the same structure, titles, types and required fields; the item schemas of primitive kinds wormopt
# never sends are reduced to plain objects, and the optional newer message_id/lineage fields are left out.
SCENE_SCHEMA: dict[str, Any] = _object(
    "foxglove.SceneUpdate",
    "Entities to add to or remove from a 3D scene",
    {
        "deletions": _array(
            _object(
                "foxglove.SceneEntityDeletion",
                "Removes previously published entities",
                {
                    "timestamp": _time("time", "Only matching entities older than this are deleted"),
                    "type": _DELETION_TYPE,
                    "id": _string("Entity id to match when type is MATCHING_ID"),
                },
            ),
            "Entities to delete",
        ),
        "entities": _array(
            _object(
                "foxglove.SceneEntity",
                "A visual element made of primitives in one frame",
                {
                    "timestamp": _time("time", "Timestamp of the entity"),
                    "frame_id": _string("Frame of reference"),
                    "id": _string("Entity id; replaces an earlier entity with the same id on the same topic"),
                    "lifetime": _time(
                        "duration", "How long after timestamp the entity is removed; zero keeps it", signed=True
                    ),
                    "frame_locked": {
                        "type": "boolean",
                        "description": "Follow frame_id as it moves (true) or stay put",
                    },
                    "metadata": _array(
                        _object(
                            "foxglove.KeyValuePair",
                            "A key and its value",
                            {"key": _string("Key"), "value": _string("Value")},
                        ),
                        "User metadata of the entity; keys are unique",
                    ),
                    "arrows": _unused("Arrow"),
                    "cubes": _array(_box_primitive("foxglove.CubePrimitive", "cube"), "Cube primitives"),
                    "spheres": _array(_box_primitive("foxglove.SpherePrimitive", "sphere"), "Sphere primitives"),
                    "cylinders": _unused("Cylinder"),
                    "lines": _unused("Line"),
                    "triangles": _unused("TriangleList"),
                    "texts": _unused("Text"),
                    "models": _unused("Model"),
                },
            ),
            "Entities to add or replace",
        ),
    },
)

# topic -> (schema name, schema)
TOPICS: dict[str, tuple[str, dict[str, Any]]] = {
    "/worm/state": ("wormopt.State", STATE_SCHEMA),
    "/worm/segments": ("wormopt.Segments", SEGMENTS_SCHEMA),
    "/worm/forces": ("wormopt.Forces", FORCES_SCHEMA),
    "/worm/scene": ("foxglove.SceneUpdate", SCENE_SCHEMA),
}

REST_WIDTH = 0.02  # width and height of a segment's cube at rest length [m]
ACTIVE_COLOR = {"r": 1.0, "g": 0.5, "b": 0.1, "a": 1.0}  # orange
INACTIVE_COLOR = {"r": 0.6, "g": 0.6, "b": 0.6, "a": 1.0}  # grey
_IDENTITY = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


def scene_update(
    log_time_ns: int, x: list[float], length: list[float], active: list[bool], L0: float
) -> dict[str, Any]:
    """A foxglove.SceneUpdate with one cube per segment, in frame ``world``.

    Segment j spans masses j and j + 1: its cube is centred at their midpoint on the x axis, is
    ``length[j]`` [m] long and ``REST_WIDTH * L0 / length[j]`` [m] wide and high (the model's
    radial factor S, so contracted segments bulge), orange when active and grey when not.
    """
    sec, nsec = divmod(log_time_ns, 1_000_000_000)
    cubes = []
    for j, (l, on) in enumerate(zip(length, active)):
        width = REST_WIDTH * L0 / l
        cubes.append(
            {
                "pose": {
                    "position": {"x": 0.5 * (x[j] + x[j + 1]), "y": 0.0, "z": 0.0},
                    "orientation": dict(_IDENTITY),
                },
                "size": {"x": l, "y": width, "z": width},
                "color": dict(ACTIVE_COLOR if on else INACTIVE_COLOR),
            }
        )
    entity = {
        "timestamp": {"sec": sec, "nsec": nsec},
        "frame_id": "world",
        "id": "worm",
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": False,
        "metadata": [],
        "arrows": [],
        "cubes": cubes,
        "spheres": [],
        "cylinders": [],
        "lines": [],
        "triangles": [],
        "texts": [],
        "models": [],
    }
    return {"deletions": [], "entities": [entity]}


def write_trajectory(log: McapLog, traj: Trajectory, L0: float, offset_ns: int = 0) -> int:
    """Register the four ``/worm/*`` topics and log every row of ``traj``; returns messages written.

    Row r is logged at ``offset_ns + round(traj.time[r] * 1e9)`` ns (``t`` in the messages stays the
    simulated time). ``L0`` is the segment rest length [m] that sizes the scene's cubes.
    """
    for topic, (name, schema) in TOPICS.items():
        log.register(topic, name, schema)
    active = traj.active.tolist()
    count = 0
    for r in range(traj.time.shape[0]):
        t = float(traj.time[r])
        ns = offset_ns + round(t * 1e9)
        x, v, length = traj.x[r].tolist(), traj.v[r].tolist(), traj.length[r].tolist()
        log.write(
            "/worm/state",
            ns,
            {"t": t, "x": x, "v": v, "centroid_x": float(traj.x[r].mean()), "centroid_v": float(traj.v[r].mean())},
        )
        log.write(
            "/worm/segments",
            ns,
            {"t": t, "length": length, "target": traj.target[r].tolist(), "active": active, "S": traj.S[r].tolist()},
        )
        log.write(
            "/worm/forces",
            ns,
            {
                "t": t,
                "actuator": traj.actuator[r].tolist(),
                "friction": traj.friction[r].tolist(),
                "stick": traj.stick[r].tolist(),
            },
        )
        log.write("/worm/scene", ns, scene_update(ns, x, length, active, L0))
        count += 4
    return count


# -- reading ---------------------------------------------------------------------------------


def read_messages(path: Path, topic: str | None = None) -> list[tuple[str, int, dict[str, Any]]]:
    """(topic, log time [ns], decoded message) of a finished file, in log-time order."""
    with open(path, "rb") as f:
        out = []
        for _, channel, message in make_reader(f).iter_messages(topics=None if topic is None else [topic]):
            if channel.message_encoding != "json":
                raise ValueError(f"{path}: topic {channel.topic!r} is {channel.message_encoding!r}, not json")
            out.append((channel.topic, message.log_time, json.loads(message.data)))
        return out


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


# -- recovery --------------------------------------------------------------------------------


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
    first damaged or missing byte. ``out`` defaults to ``path`` without ``.part``, or to
    ``<stem>.recovered.mcap`` if that exists or ``path`` is not a ``.part`` (an existing file of
    that name is replaced). Written atomically: ``<out>.tmp``, then renamed.
    """
    path = Path(path)
    records, truncated = _readable_records(path)
    target = _default_target(path) if out is None else Path(out)
    tmp = target.with_name(target.name + ".tmp")
    schemas: dict[int, int] = {0: 0}  # id in the input -> id in the output; 0 is "no schema"
    channels: dict[int, int] = {}
    messages = 0
    try:
        with open(tmp, "wb") as f:
            writer = _start_writer(f)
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
                    writer.add_attachment(
                        record.create_time, record.log_time, record.name, record.media_type, record.data
                    )
                elif isinstance(record, Metadata):
                    writer.add_metadata(record.name, record.metadata)
            writer.finish()
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return RecoveryReport(target, messages, truncated)
