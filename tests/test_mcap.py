"""MCAP logs: round trip of a real trajectory, schemas, NaN refusal, crash and truncation recovery."""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.writer import Writer

from wormopt.model.params import WormModel
from wormopt.runs import mcap_log as ml
from wormopt.simulator.engine import Simulator, Trajectory

TOPICS = ("/worm/state", "/worm/segments", "/worm/forces", "/worm/scene")
METADATA = {"seed": "0", "config": "all-active"}
ATTACHMENTS = {"config.yaml": "dynamics:\n  k: 205.0\n", "notes.txt": "short run\n"}
WRITER_FLUSHES = hasattr(Writer, "flush")  # can this mcap write the open chunk on demand?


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


def test_scene_cubes_follow_segments(logged: tuple[Path, int], traj: Trajectory, short_model: WormModel) -> None:
    path, _ = logged
    L0 = short_model.dynamics.L0
    r = 100
    t, scene = ml.read_messages(path, "/worm/scene")[r][1:]
    assert t == 1_000_000_000
    (entity,) = scene["entities"]
    assert (entity["id"], entity["frame_id"], entity["timestamp"]) == ("worm", "world", {"sec": 1, "nsec": 0})
    cubes = entity["cubes"]
    assert len(cubes) == short_model.n
    x, length = traj.x[r], traj.length[r]
    np.testing.assert_allclose([c["pose"]["position"]["x"] for c in cubes], (x[:-1] + x[1:]) / 2, rtol=1e-12)
    assert all(c["pose"]["position"]["y"] == c["pose"]["position"]["z"] == 0.0 for c in cubes)
    np.testing.assert_array_equal([c["size"]["x"] for c in cubes], length)
    np.testing.assert_allclose([c["size"]["y"] for c in cubes], 0.02 * L0 / length, rtol=1e-12)
    assert [c["size"]["z"] for c in cubes] == [c["size"]["y"] for c in cubes]
    # a contracted segment is thicker than an extended one
    short, long_ = int(np.argmin(length)), int(np.argmax(length))
    assert cubes[short]["size"]["y"] > 0.02 > cubes[long_]["size"]["y"]
    assert all(c["color"] == ml.ACTIVE_COLOR for c in cubes)

    mixed = ml.scene_update(1_500_000_001, [0.0, -0.04, -0.07], [0.04, 0.03], [True, False], L0)
    a, b = mixed["entities"][0]["cubes"]
    assert mixed["entities"][0]["timestamp"] == {"sec": 1, "nsec": 500_000_001}
    assert (a["color"], b["color"]) == ({"r": 1.0, "g": 0.5, "b": 0.1, "a": 1.0}, ml.INACTIVE_COLOR)
    assert b["color"]["r"] == b["color"]["g"] == b["color"]["b"] < 1
    assert (a["pose"]["position"]["x"], b["pose"]["position"]["x"]) == pytest.approx((-0.02, -0.055))
    assert b["size"]["y"] == pytest.approx(0.02 * L0 / 0.03)
    jsonschema.Draft7Validator(ml.SCENE_SCHEMA).validate(mixed)


def test_schemas_are_valid_and_every_message_validates(logged: tuple[Path, int]) -> None:
    path, _ = logged
    schemas: dict[str, tuple[str, dict]] = {}
    counts: Counter[str] = Counter()
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == 600
        for schema, channel, message in reader.iter_messages():
            assert schema is not None and schema.encoding == "jsonschema"
            assert channel.message_encoding == "json"
            if channel.topic not in schemas:
                schemas[channel.topic] = (schema.name, json.loads(schema.data))
            name, body = schemas[channel.topic]
            jsonschema.Draft7Validator(body).validate(json.loads(message.data))
            counts[channel.topic] += 1
    assert {t: name for t, (name, _) in schemas.items()} == {
        "/worm/state": "wormopt.State",
        "/worm/segments": "wormopt.Segments",
        "/worm/forces": "wormopt.Forces",
        "/worm/scene": "foxglove.SceneUpdate",
    }
    assert counts == {topic: 150 for topic in TOPICS}
    for _, body in schemas.values():
        jsonschema.Draft7Validator.check_schema(body)
        jsonschema.Draft202012Validator.check_schema(body)
    scene = schemas["/worm/scene"][1]
    cube = scene["properties"]["entities"]["items"]["properties"]["cubes"]["items"]
    assert cube["title"] == "foxglove.CubePrimitive"
    assert set(cube["required"]) == {"pose", "size", "color"}
    assert set(cube["properties"]["pose"]["properties"]) == {"position", "orientation"}
    assert set(scene["required"]) == {"deletions", "entities"}
    # the schemas reject what they should
    bad_cube = {
        "pose": {"position": {"x": 0, "y": 0, "z": 0}},
        "size": {"x": 1, "y": 1, "z": 1},
        "color": {"r": 1, "g": 1, "b": 1, "a": 1},
    }
    assert not jsonschema.Draft7Validator(cube).is_valid(bad_cube)
    assert not jsonschema.Draft7Validator(ml.STATE_SCHEMA).is_valid(
        {"t": 0.0, "x": ["a"], "v": [], "centroid_x": 0.0, "centroid_v": 0.0}
    )
    assert not jsonschema.Draft7Validator(ml.FORCES_SCHEMA).is_valid({"t": 0.0, "actuator": [], "friction": []})


def test_bad_messages_and_topics_are_refused(tmp_path: Path) -> None:
    with ml.McapLog(tmp_path / "bad.mcap") as log:
        log.register("/worm/state", "wormopt.State", ml.STATE_SCHEMA)
        for value in (math.nan, math.inf, -math.inf):
            with pytest.raises(ValueError, match="/worm/state.*NaN"):
                log.write("/worm/state", 0, {"t": 0.0, "x": [value], "v": [], "centroid_x": 0.0, "centroid_v": 0.0})
        with pytest.raises(ValueError, match="/worm/nope.*not registered"):
            log.write("/worm/nope", 0, {})
        with pytest.raises(ValueError, match="already registered"):
            log.register("/worm/state", "wormopt.State", ml.STATE_SCHEMA)
        with pytest.raises(ValueError, match=">= 0 ns"):
            log.write("/worm/state", -1, {})
        log.write("/worm/state", np.int64(5), {"t": 5e-9, "x": [1.0], "v": [0.0], "centroid_x": 1.0, "centroid_v": 0.0})
    assert ml.read_messages(tmp_path / "bad.mcap") == [
        ("/worm/state", 5, {"t": 5e-9, "x": [1.0], "v": [0.0], "centroid_x": 1.0, "centroid_v": 0.0})
    ]
    with pytest.raises(ValueError, match="closed"):
        log.write("/worm/state", 6, {})


def _write_rows(log: ml.McapLog, n: int) -> list[tuple[str, int, dict]]:
    log.register("/worm/state", "wormopt.State", ml.STATE_SCHEMA)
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
    assert report.messages == (120 if WRITER_FLUSHES else 100)
    assert ml.read_messages(path) == written[: report.messages]
    assert ml.read_metadata(path) == METADATA and ml.read_attachments(path) == ATTACHMENTS
    with open(path, "rb") as f:
        assert make_reader(f).get_summary().statistics.message_count == report.messages

    # the final name is taken now: a second recovery goes next to it; a finished file is not truncated
    again = ml.recover(log.part_path)
    assert again.path == tmp_path / "run.recovered.mcap" and again.messages == report.messages
    whole = ml.recover(path)
    assert (whole.path, whole.messages, whole.truncated) == (again.path, report.messages, False)
    assert not list(tmp_path.glob("*.tmp"))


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
