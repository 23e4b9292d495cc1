"""MCAP logs of worm runs, viewable in Foxglove.

JSON topics with wormopt's jsonschema schemas (:mod:`~wormopt.mcap.schemas`), the 3D scene as
Foxglove's protobuf ``foxglove.SceneUpdate`` (:mod:`~wormopt.mcap.trajectory`), written through
:class:`McapLog` as ``<path>.part`` and renamed when finished (:mod:`~wormopt.mcap.writer`), read
back as dicts (:mod:`~wormopt.mcap.reader`), and rescued from a crash (:mod:`~wormopt.mcap.recover`).

Units are SI throughout: seconds, metres, metres per second, newtons. Log times are integer
nanoseconds since the start of the run (``t = 0 s`` is log time 0).
"""

from wormopt.mcap.reader import message_to_dict, read_attachments, read_messages, read_metadata, read_rows
from wormopt.mcap.recover import RecoveryReport, recover
from wormopt.mcap.schemas import PROTOBUF_TOPICS, TOPICS
from wormopt.mcap.trajectory import scene_update, write_trajectory
from wormopt.mcap.writer import McapLog

__all__ = [
    "PROTOBUF_TOPICS",
    "TOPICS",
    "McapLog",
    "RecoveryReport",
    "message_to_dict",
    "read_attachments",
    "read_messages",
    "read_metadata",
    "read_rows",
    "recover",
    "scene_update",
    "write_trajectory",
]
