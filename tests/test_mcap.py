"""MCAP logs: round trip of a real trajectory, Foxglove's protobuf scene, schemas, NaN refusal, crash and
truncation recovery."""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneEntityDeletion_pb2 import SceneEntityDeletion
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf import unknown_fields
from google.protobuf.descriptor_pb2 import FileDescriptorSet
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.writer import Writer

import wormopt.mcap as ml
from wormopt.mcap.reader import protobuf_type
from wormopt.mcap.schemas import FORCES_SCHEMA, STATE_SCHEMA
from wormopt.mcap.trajectory import ACTIVE_COLOR, INACTIVE_COLOR
from wormopt.model.params import WormModel
from wormopt.simulator.engine import Simulator, Trajectory

TOPICS = ("/worm/state", "/worm/segments", "/worm/forces", "/worm/scene")
METADATA = {"seed": "0", "config": "all-active"}
ATTACHMENTS = {"config.yaml": "dynamics:\n  k: 205.0\n", "notes.txt": "short run\n"}


@pytest.fixture(scope="module")
def traj(short_model: WormModel) -> Trajectory:
    return Simulator(short_model).trajectory(np.ones(short_model.n, bool))[0]


@pytest.fixture(scope="module")
def logged(tmp_path_factory: pytest.TempPathFactory, traj: Trajectory, short_model: WormModel) -> tuple[Path, int]:
    """A finished log of ``traj`` with small chunks (flush every 64 messages) and its message count."""
    path = tmp_path_factory.mktemp("log") / "trajectory.mcap"
    with ml.McapLog(path, metadata=METADATA, attachments=ATTACHMENTS, flush_every=64) as log:
        count = ml.write_trajectory(log, traj, short_model.dynamics.L0)
    return path, count


def by_topic(messages: list[tuple[str, int, dict]]) -> dict[str, list[tuple[int, dict]]]:
    out: dict[str, list[tuple[int, dict]]] = {t: [] for t in TOPICS}
    for topic, t, msg in messages:
        out[topic].append((t, msg))
    return out


def test_round_trip_equals_trajectory(logged: tuple[Path, int], traj: Trajectory) -> None:
    path, count = logged
    rows = traj.time.shape[0]
    assert rows == 150  # 2 gait periods at 100 Hz
    assert count == 4 * rows
    assert path.exists() and not path.with_name(path.name + ".part").exists()

    messages = ml.read_messages(path)
    assert Counter(t for t, _, _ in messages) == {topic: rows for topic in TOPICS}
    times = [t for _, t, _ in messages]
    assert times == sorted(times)
    topics = by_topic(messages)
    expected_ns = [round(float(t) * 1e9) for t in traj.time]
    for topic in TOPICS:
        assert [t for t, _ in topics[topic]] == expected_ns
        assert all(type(t) is int for t, _ in topics[topic])
    assert expected_ns[:3] == [0, 10_000_000, 20_000_000]

    for r in (0, 1, 77, rows - 1):
        state, segments, forces = (topics[name][r][1] for name in TOPICS[:3])
        assert state["t"] == segments["t"] == forces["t"] == traj.time[r]
        np.testing.assert_array_equal(state["x"], traj.x[r])
        np.testing.assert_array_equal(state["v"], traj.v[r])
        assert state["centroid_x"] == pytest.approx(traj.x[r].mean(), rel=1e-12)
        assert state["centroid_v"] == pytest.approx(traj.v[r].mean(), rel=1e-12, abs=1e-15)
        np.testing.assert_array_equal(segments["length"], traj.length[r])
        np.testing.assert_array_equal(segments["target"], traj.target[r])
        np.testing.assert_array_equal(segments["S"], traj.S[r])
        assert segments["active"] == [True] * 11
        np.testing.assert_array_equal(forces["actuator"], traj.actuator[r])
        np.testing.assert_array_equal(forces["friction"], traj.friction[r])
        assert forces["stick"] == traj.stick[r].tolist()
    # the run moves: later rows differ from the first
    assert not np.array_equal(topics["/worm/state"][-1][1]["x"], topics["/worm/state"][0][1]["x"])

    assert ml.read_metadata(path) == METADATA
    assert ml.read_attachments(path) == ATTACHMENTS
    assert len(ml.read_messages(path, "/worm/forces")) == rows


def _summary(path: Path) -> tuple[dict, dict]:
    """Channels by topic and schemas by id of a finished file."""
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return {c.topic: c for c in summary.channels.values()}, summary.schemas


def test_scene_is_foxglove_protobuf_and_its_cubes_follow_segments(
    logged: tuple[Path, int], traj: Trajectory, short_model: WormModel
) -> None:
    path, _ = logged
    channels, schemas = _summary(path)
    channel = channels["/worm/scene"]
    schema = schemas[channel.schema_id]
    assert (schema.name, schema.encoding, channel.message_encoding) == ("foxglove.SceneUpdate", "protobuf", "protobuf")
    files = FileDescriptorSet.FromString(schema.data)
    names = [file.name for file in files.file]
    assert len(set(names)) == len(names) and names[-1] == "foxglove/SceneUpdate.proto"
    assert (files.file[-1].package, [m.name for m in files.file[-1].message_type]) == ("foxglove", ["SceneUpdate"])
    assert {"foxglove/CubePrimitive.proto", "google/protobuf/timestamp.proto"} <= set(names)
    assert all(set(file.dependency) <= set(names[:i]) for i, file in enumerate(files.file))  # imports come first

    L0 = short_model.dynamics.L0
    r = 100
    t, scene = ml.read_messages(path, "/worm/scene")[r][1:]
    assert t == 1_000_000_000
    (entity,) = scene["entities"]
    assert (entity["id"], entity["frame_id"], entity["timestamp"]) == ("worm", "world", {"sec": 1, "nsec": 0})
    assert (entity["lifetime"], entity["frame_locked"], scene["deletions"]) == ({"sec": 0, "nsec": 0}, False, [])
    assert entity["spheres"] == entity["lines"] == entity["metadata"] == []
    cubes = entity["cubes"]
    assert len(cubes) == short_model.n
    x, length = traj.x[r], traj.length[r]
    np.testing.assert_allclose([c["pose"]["position"]["x"] for c in cubes], (x[:-1] + x[1:]) / 2, rtol=1e-12)
    assert all(c["pose"]["position"]["y"] == c["pose"]["position"]["z"] == 0.0 for c in cubes)
    assert all(c["pose"]["orientation"] == {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0} for c in cubes)
    np.testing.assert_array_equal([c["size"]["x"] for c in cubes], length)
    np.testing.assert_allclose([c["size"]["y"] for c in cubes], 0.02 * L0 / length, rtol=1e-12)
    assert [c["size"]["z"] for c in cubes] == [c["size"]["y"] for c in cubes]
    # a contracted segment is thicker than an extended one
    short, long_ = int(np.argmin(length)), int(np.argmax(length))
    assert cubes[short]["size"]["y"] > 0.02 > cubes[long_]["size"]["y"]
    assert all(c["color"] == ACTIVE_COLOR for c in cubes)
    # what the file holds is exactly the message scene_update builds for that row
    built = ml.scene_update(t, x.tolist(), length.tolist(), [True] * 11, L0)
    assert ml.message_to_dict(built) == scene

    mixed = ml.scene_update(1_500_000_001, [0.0, -0.04, -0.07], [0.04, 0.03], [True, False], L0)
    assert isinstance(mixed, SceneUpdate) and SceneUpdate.FromString(mixed.SerializeToString()) == mixed
    as_dict = ml.message_to_dict(mixed)
    a, b = as_dict["entities"][0]["cubes"]
    assert as_dict["entities"][0]["timestamp"] == {"sec": 1, "nsec": 500_000_001}
    assert (a["color"], b["color"]) == ({"r": 1.0, "g": 0.5, "b": 0.1, "a": 1.0}, INACTIVE_COLOR)
    assert b["color"]["r"] == b["color"]["g"] == b["color"]["b"] < 1
    assert (a["pose"]["position"]["x"], b["pose"]["position"]["x"]) == pytest.approx((-0.02, -0.055))
    assert b["size"]["y"] == pytest.approx(0.02 * L0 / 0.03)


def test_message_to_dict_gives_every_field_enums_lists_and_times() -> None:
    update = SceneUpdate()
    deletion = update.deletions.add(type=SceneEntityDeletion.ALL, id="worm")
    deletion.timestamp.FromNanoseconds(2_000_000_003)
    entity = update.entities.add(id="e", frame_id="world")
    entity.lifetime.FromNanoseconds(1_500_000_000)
    entity.lines.add(indices=[0, 2, 1], thickness=0.5)
    out = ml.message_to_dict(update)
    assert out["deletions"] == [{"timestamp": {"sec": 2, "nsec": 3}, "type": 1, "id": "worm"}]
    (e,) = out["entities"]
    assert (e["id"], e["frame_id"], e["lifetime"], e["timestamp"]) == (
        "e",
        "world",
        {"sec": 1, "nsec": 500_000_000},
        {"sec": 0, "nsec": 0},
    )
    (line,) = e["lines"]
    assert (line["indices"], line["thickness"], line["type"], line["points"]) == ([0, 2, 1], 0.5, 0, [])
    assert line["color"] == {"r": 0.0, "g": 0.0, "b": 0.0, "a": 0.0} and e["cubes"] == [] and e["frame_locked"] is False
    assert set(e) == {f.name for f in SceneEntity.DESCRIPTOR.fields}


def test_schemas_are_valid_and_every_message_validates(logged: tuple[Path, int]) -> None:
    path, _ = logged
    schemas: dict[str, tuple[str, object]] = {}
    counts: Counter[str] = Counter()
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == 600
        for schema, channel, message in reader.iter_messages():
            assert schema is not None
            if channel.topic not in schemas:
                if schema.encoding == "protobuf":  # decoded by the file's own FileDescriptorSet
                    schemas[channel.topic] = (schema.name, protobuf_type(schema))
                else:
                    assert (schema.encoding, channel.message_encoding) == ("jsonschema", "json")
                    schemas[channel.topic] = (schema.name, json.loads(schema.data))
            name, body = schemas[channel.topic]
            if isinstance(body, dict):
                jsonschema.Draft7Validator(body).validate(json.loads(message.data))
            else:
                decoded = body.FromString(message.data)
                assert len(unknown_fields.UnknownFieldSet(decoded)) == 0  # every byte is a field of the schema
                assert decoded.SerializeToString() == message.data
                assert ml.message_to_dict(decoded) == ml.message_to_dict(SceneUpdate.FromString(message.data))
            counts[channel.topic] += 1
    assert {t: name for t, (name, _) in schemas.items()} == {
        "/worm/state": "wormopt.State",
        "/worm/segments": "wormopt.Segments",
        "/worm/forces": "wormopt.Forces",
        "/worm/scene": "foxglove.SceneUpdate",
    }
    assert counts == {topic: 150 for topic in TOPICS}
    for topic, (_, body) in schemas.items():
        if isinstance(body, dict):
            assert body == ml.TOPICS[topic][1]
            jsonschema.Draft7Validator.check_schema(body)
            jsonschema.Draft202012Validator.check_schema(body)

    # the file's scene type has Foxglove's fields, types and nested types
    def shape(descriptor) -> list:
        return [(f.name, f.type, f.message_type and f.message_type.full_name) for f in descriptor.fields]

    scene_type = schemas["/worm/scene"][1]
    assert shape(scene_type.DESCRIPTOR) == shape(SceneUpdate.DESCRIPTOR)
    file_entity = scene_type.DESCRIPTOR.fields_by_name["entities"].message_type
    assert shape(file_entity) == shape(SceneEntity.DESCRIPTOR)
    assert shape(file_entity.fields_by_name["cubes"].message_type) == [
        ("pose", 11, "foxglove.Pose"),
        ("size", 11, "foxglove.Vector3"),
        ("color", 11, "foxglove.Color"),
    ]
    # the JSON schemas reject what they should, the training topics' too
    assert not jsonschema.Draft7Validator(STATE_SCHEMA).is_valid(
        {"t": 0.0, "x": ["a"], "v": [], "centroid_x": 0.0, "centroid_v": 0.0}
    )
    assert not jsonschema.Draft7Validator(FORCES_SCHEMA).is_valid({"t": 0.0, "actuator": [], "friction": []})
    update, episode, evaluation = (ml.TOPICS[t][1] for t in ("/train/update", "/train/episode", "/train/eval"))
    assert jsonschema.Draft7Validator(update).is_valid({"timesteps": 64, "update": 2, "metrics": {"train/loss": 0.1}})
    assert not jsonschema.Draft7Validator(update).is_valid({"timesteps": 64, "metrics": {"train/loss": "x"}})
    assert not jsonschema.Draft7Validator(episode).is_valid({"timesteps": 64, "return": 1.0, "length": 8})
    assert jsonschema.Draft7Validator(evaluation).is_valid(
        {"timesteps": 64, "configuration": "X" * 11, "velocity_mps": 0.01, "gap": None, "reached_optimum": True}
    )
    assert not jsonschema.Draft7Validator(evaluation).is_valid(
        {"timesteps": 64, "configuration": "X" * 11, "velocity_mps": 0.01, "reached_optimum": "yes"}
    )


def test_bad_messages_and_topics_are_refused(tmp_path: Path) -> None:
    with ml.McapLog(tmp_path / "bad.mcap") as log:
        log.register("/worm/state", "wormopt.State", STATE_SCHEMA)
        for value in (math.nan, math.inf, -math.inf):
            with pytest.raises(ValueError, match="/worm/state.*NaN"):
                log.write("/worm/state", 0, {"t": 0.0, "x": [value], "v": [], "centroid_x": 0.0, "centroid_v": 0.0})
        with pytest.raises(ValueError, match="/worm/nope.*not registered"):
            log.write("/worm/nope", 0, {})
        with pytest.raises(ValueError, match="already registered"):
            log.register("/worm/state", "wormopt.State", STATE_SCHEMA)
        with pytest.raises(ValueError, match=">= 0 ns"):
            log.write("/worm/state", -1, {})
        log.write("/worm/state", np.int64(5), {"t": 5e-9, "x": [1.0], "v": [0.0], "centroid_x": 1.0, "centroid_v": 0.0})
    assert ml.read_messages(tmp_path / "bad.mcap") == [
        ("/worm/state", 5, {"t": 5e-9, "x": [1.0], "v": [0.0], "centroid_x": 1.0, "centroid_v": 0.0})
    ]
    with pytest.raises(ValueError, match="closed"):
        log.write("/worm/state", 6, {})


def _disk_full(*_: object) -> None:
    raise OSError("disk full")


def test_failures_clean_up_and_keep_the_first_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ValueError, match="flush_every must be >= 1, got 0"):
        ml.McapLog(tmp_path / "zero.mcap", flush_every=0)
    # a header that cannot be written leaves no .part behind
    with monkeypatch.context() as patch:
        patch.setattr("wormopt.mcap.writer.start_writer", _disk_full)
        with pytest.raises(OSError, match="disk full"):
            ml.McapLog(tmp_path / "header.mcap")
    assert list(tmp_path.iterdir()) == []

    # the run's own error wins over a failed flush, which is noted on it
    with pytest.raises(RuntimeError, match="boom") as raised:
        with ml.McapLog(tmp_path / "run.mcap") as log:
            assert log.path == tmp_path / "run.mcap"
            monkeypatch.setattr(log._writer, "flush", _disk_full)
            raise RuntimeError("boom")
    assert raised.value.__notes__ == [f"flushing {log.part_path} also failed: OSError('disk full')"]
    log.close()  # already closed: nothing happens
    assert [p.name for p in tmp_path.iterdir()] == ["run.mcap.part"]

    # closing twice or aborting a closed log does nothing
    with ml.McapLog(tmp_path / "done.mcap") as done:
        _write_rows(done, 3)
    done.close()
    done.abort()
    assert len(ml.read_messages(done.path)) == 3

    # recovery that cannot rename its output leaves no .tmp (a directory is in the way)
    (tmp_path / "blocked.mcap").mkdir()
    with pytest.raises(OSError):
        ml.recover(done.path, tmp_path / "blocked.mcap")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["blocked.mcap", "done.mcap", "run.mcap.part"]


def test_protobuf_topic_takes_only_its_message_type(tmp_path: Path) -> None:
    scene = ml.scene_update(7, [0.0, -0.04], [0.04], [True], 0.04)
    with ml.McapLog(tmp_path / "scene.mcap") as log:
        log.register_protobuf("/worm/scene", SceneUpdate)
        for wrong in ({"entities": []}, SceneEntity()):
            with pytest.raises(TypeError, match="'/worm/scene' at 3 ns must be a foxglove.SceneUpdate"):
                log.write("/worm/scene", 3, wrong)
        with pytest.raises(ValueError, match="already registered"):
            log.register("/worm/scene", *ml.TOPICS["/worm/state"])
        log.write("/worm/scene", 7, scene)
    assert ml.read_messages(tmp_path / "scene.mcap") == [("/worm/scene", 7, ml.message_to_dict(scene))]


def test_reader_refuses_encodings_it_cannot_decode(tmp_path: Path) -> None:
    path = tmp_path / "cdr.mcap"
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start()
        schema_id = writer.register_schema(name="std_msgs/String", encoding="ros2msg", data=b"string data")
        channel_id = writer.register_channel(topic="/chatter", message_encoding="cdr", schema_id=schema_id)
        writer.add_message(channel_id=channel_id, log_time=0, data=b"\x00\x01\x00\x00", publish_time=0)
        writer.finish()
    with pytest.raises(ValueError, match="'/chatter' is 'cdr'; only json and protobuf are read"):
        ml.read_messages(path)


def _write_rows(log: ml.McapLog, n: int) -> list[tuple[str, int, dict]]:
    log.register("/worm/state", "wormopt.State", STATE_SCHEMA)
    written = []
    for i in range(n):
        msg = {
            "t": i * 0.01,
            "x": [i * 1e-3, -0.0385 + i * 1e-3],
            "v": [0.1, 0.2],
            "centroid_x": 0.0,
            "centroid_v": 0.15,
        }
        log.write("/worm/state", i * 10_000_000, msg)
        written.append(("/worm/state", i * 10_000_000, msg))
    return written


def test_exception_leaves_part_that_recovers(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    with pytest.raises(RuntimeError, match="boom"):
        with ml.McapLog(path, metadata=METADATA, attachments=ATTACHMENTS, flush_every=50) as log:
            written = _write_rows(log, 120)
            raise RuntimeError("boom")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap.part"]
    with pytest.raises(McapError):  # unfinished: no footer for the normal reader
        ml.read_messages(log.part_path)

    report = ml.recover(log.part_path)
    assert report.path == path and report.truncated
    assert report.messages == 120  # flushed at 50 and 100 by the count, and by abort() on the way out
    assert ml.read_messages(path) == written[: report.messages]
    assert ml.read_metadata(path) == METADATA and ml.read_attachments(path) == ATTACHMENTS
    with open(path, "rb") as f:
        assert make_reader(f).get_summary().statistics.message_count == report.messages

    # the final name is taken now: a second recovery goes next to it; a finished file is not truncated
    again = ml.recover(log.part_path)
    assert again.path == tmp_path / "run.recovered.mcap" and again.messages == report.messages
    whole = ml.recover(path)
    assert (whole.path, whole.messages, whole.truncated) == (again.path, report.messages, False)
    assert not list(tmp_path.glob(".*"))  # no temporary file left


def test_killed_process_keeps_flushed_chunks(tmp_path: Path) -> None:
    log = ml.McapLog(tmp_path / "killed.mcap", flush_every=50)
    written = _write_rows(log, 130)
    on_disk = log.part_path.read_bytes()  # what a SIGKILL now would leave: flushed at 50 and 100
    log.abort()
    killed = tmp_path / "killed-copy.mcap.part"
    killed.write_bytes(on_disk)
    report = ml.recover(killed, tmp_path / "out.mcap")
    assert (report.path, report.messages, report.truncated) == (tmp_path / "out.mcap", 100, True)
    assert ml.read_messages(report.path) == written[:100]


@pytest.mark.parametrize("fraction", [0.3, 0.6, 0.9, "last byte"])
def test_truncated_file_recovers_a_prefix(logged: tuple[Path, int], tmp_path: Path, fraction: float | str) -> None:
    path, count = logged
    data = path.read_bytes()
    cut = len(data) - 1 if fraction == "last byte" else int(len(data) * fraction)
    broken = tmp_path / "cut.mcap"
    broken.write_bytes(data[:cut])
    report = ml.recover(broken)
    assert report.path == tmp_path / "cut.recovered.mcap" and report.truncated
    assert 0 < report.messages <= count
    # exactly the chunks that end before the cut survive; each holds flush_every = 64 messages
    with open(path, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    complete = sum(c.chunk_start_offset + c.chunk_length <= cut for c in chunks)
    assert len(chunks) == 10 and 0 < complete <= 10
    assert report.messages == min(count, 64 * complete)
    if fraction == "last byte":
        assert report.messages == count
    original = {(t, ns): msg for t, ns, msg in ml.read_messages(path)}
    recovered = ml.read_messages(report.path)
    assert len(recovered) == report.messages
    assert all(original[(t, ns)] == msg for t, ns, msg in recovered)
    assert len({(t, ns) for t, ns, _ in recovered}) == report.messages
    assert ml.read_metadata(report.path) == METADATA and ml.read_attachments(report.path) == ATTACHMENTS


def test_not_an_mcap_file(tmp_path: Path) -> None:
    for name, content in (("text.mcap", b"hello, this is not a log\n" * 10), ("empty.mcap", b"")):
        bad = tmp_path / name
        bad.write_bytes(content)
        with pytest.raises(ValueError, match="is not an MCAP file"):
            ml.recover(bad)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty.mcap", "text.mcap"]


def test_every_cut_offset_recovers_whole_chunks(tmp_path: Path) -> None:
    path = tmp_path / "small.mcap"
    with ml.McapLog(path, metadata=METADATA, flush_every=5) as log:
        written = _write_rows(log, 23)
    data = path.read_bytes()
    counts = []
    for cut in list(range(8, len(data), 37)) + [len(data) - 1, len(data)]:
        cut_path = tmp_path / "cut.mcap"
        cut_path.write_bytes(data[:cut])
        report = ml.recover(cut_path, tmp_path / "out.mcap")
        assert report.truncated == (cut < len(data))
        assert report.messages % 5 == 0 or report.messages == 23
        assert ml.read_messages(report.path) == written[: report.messages]
        counts.append(report.messages)
    assert counts == sorted(counts) and counts[0] == 0 and counts[-2:] == [23, 23]
    assert set(counts) == {0, 5, 10, 15, 20, 23}
