"""Schemas of wormopt's MCAP topics, and the table that maps each topic to its schema.

The JSON topics (``/worm/state``, ``/worm/segments``, ``/worm/forces``, the training topics
``/train/update``, ``/train/episode``, ``/train/eval`` and the searches' ``/search/anytime``) carry
wormopt's own jsonschema schemas, so Foxglove's Plot panel reads every field. ``/worm/scene`` is
Foxglove's own ``foxglove.SceneUpdate`` in protobuf, taken from ``foxglove_schemas_protobuf``; its
schema is the FileDescriptorSet of that message and everything it imports. Units are SI: seconds,
metres, metres per second, newtons.
"""

from __future__ import annotations

from typing import Any

from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf.descriptor import FileDescriptor
from google.protobuf.descriptor_pb2 import FileDescriptorSet
from google.protobuf.message import Message as ProtobufMessage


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

UPDATE_SCHEMA: dict[str, Any] = {
    "type": "object",
    "title": "wormopt.Update",
    "properties": {
        "timesteps": {"type": "integer"},
        "update": {"type": "integer"},
        "metrics": {"type": "object", "additionalProperties": {"type": "number"}},
    },
    "required": ["timesteps", "metrics"],
}

EPISODE_SCHEMA: dict[str, Any] = {
    "type": "object",
    "title": "wormopt.Episode",
    "properties": {
        "timesteps": {"type": "integer"},
        "return": {"type": "number"},
        "length": {"type": "integer"},
        "configuration": {"type": "string"},
        "velocity_mps": {"type": ["number", "null"]},
    },
    "required": ["timesteps", "return", "length", "configuration"],
}

EVAL_SCHEMA: dict[str, Any] = {
    "type": "object",
    "title": "wormopt.Eval",
    "properties": {
        "timesteps": {"type": "integer"},
        "configuration": {"type": "string"},
        "return": {"type": "number"},
        "velocity_mps": {"type": "number"},
        "gap": {"type": ["number", "null"]},
        "gap_mps": {"type": "number"},
        "reached_optimum": {"type": ["boolean", "null"]},  # null: no answer key (over the oracle's limit)
    },
    "required": ["timesteps", "configuration", "velocity_mps", "reached_optimum"],
}

ANYTIME_SCHEMA: dict[str, Any] = {
    "type": "object",
    "title": "wormopt.Anytime",
    "description": "A search after its evaluations-th distinct configuration (the rows of anytime.csv)",
    "properties": {
        "evaluations": {"type": "integer", "description": "Distinct configurations simulated so far"},
        "cycles": {"type": "number", "description": "Gait cycles simulated so far"},
        "wall_s": _number("Seconds since the search started [s]"),
        "best_velocity_mps": {"type": ["number", "null"], "description": "Best allowed velocity so far [m/s]"},
        "best_score": {"type": ["number", "null"], "description": "Its score under reward.objective"},
        "best_config": {"type": "string", "description": "Its configuration, '' before the first"},
    },
    "required": ["evaluations", "cycles", "wall_s", "best_velocity_mps", "best_score", "best_config"],
}

# JSON topic -> (schema name, jsonschema); register with McapLog.register(topic, *TOPICS[topic])
TOPICS: dict[str, tuple[str, dict[str, Any]]] = {
    "/worm/state": ("wormopt.State", STATE_SCHEMA),
    "/worm/segments": ("wormopt.Segments", SEGMENTS_SCHEMA),
    "/worm/forces": ("wormopt.Forces", FORCES_SCHEMA),
    "/train/update": ("wormopt.Update", UPDATE_SCHEMA),
    "/train/episode": ("wormopt.Episode", EPISODE_SCHEMA),
    "/train/eval": ("wormopt.Eval", EVAL_SCHEMA),
    "/search/anytime": ("wormopt.Anytime", ANYTIME_SCHEMA),
}

# protobuf topic -> message type; register with McapLog.register_protobuf(topic, PROTOBUF_TOPICS[topic])
PROTOBUF_TOPICS: dict[str, type[ProtobufMessage]] = {"/worm/scene": SceneUpdate}


def file_descriptor_set(message_type: type[ProtobufMessage]) -> FileDescriptorSet:
    """The ``.proto`` file of ``message_type`` and every file it imports, dependencies first, once each:
    the self-contained schema a reader (Foxglove, :func:`wormopt.mcap.read_messages`) decodes it by."""
    files = FileDescriptorSet()
    seen: set[str] = set()

    def add(file: FileDescriptor) -> None:
        for dependency in file.dependencies:
            if dependency.name not in seen:
                seen.add(dependency.name)
                add(dependency)
        file.CopyToProto(files.file.add())

    add(message_type.DESCRIPTOR.file)
    return files
