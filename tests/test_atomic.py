"""wormopt.atomic, the one atomic writer: read-back, the umask's mode, nothing left behind on an error, unique
temporary names, and each of its callers' files read back."""

import json
import os
import stat
import threading

import numpy as np
import pytest

from wormopt.atomic import atomic_path, file_mode, write_atomic, write_with


@pytest.fixture
def umask():
    """``os.umask`` for one test; the process's umask is restored after it."""
    old = os.umask(0o022)
    yield os.umask
    os.umask(old)


def test_text_bytes_and_streamed_writes_read_back_exactly(tmp_path):
    assert write_atomic(tmp_path / "a.txt", "v = 0.1214 m/s\n").read_bytes() == b"v = 0.1214 m/s\n"
    assert write_atomic(tmp_path / "b.bin", b"\x00\xff").read_bytes() == b"\x00\xff"

    def blocks(f):
        for i in range(3):
            f.write(f"{i}\n".encode())

    assert write_with(tmp_path / "c.csv", blocks).read_text() == "0\n1\n2\n"
    write_with(tmp_path / "d.npz", lambda f: np.savez(f, x=np.arange(4)))
    with np.load(tmp_path / "d.npz") as data:
        assert data["x"].tolist() == [0, 1, 2, 3]
    write_atomic(tmp_path / "a.txt", "replaced")  # over an existing file
    assert (tmp_path / "a.txt").read_text() == "replaced"
    assert write_atomic(tmp_path / "new" / "deep" / "e.txt", "x").read_text() == "x"  # parents made
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.bin", "c.csv", "d.npz", "new"]


@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o002, 0o664), (0o077, 0o600), (0o000, 0o666)])
def test_files_get_0666_less_the_umask(tmp_path, umask, mask, mode):
    umask(mask)
    assert file_mode() == mode
    assert stat.S_IMODE(write_atomic(tmp_path / "f.txt", "x").stat().st_mode) == mode
    with atomic_path(tmp_path / "g.mp4") as tmp:  # a path handed to an outside writer gets the same mode
        tmp.write_bytes(b"frames")
    assert stat.S_IMODE((tmp_path / "g.mp4").stat().st_mode) == mode


def test_an_error_or_interrupt_removes_the_temporary_file_and_keeps_the_old_target(tmp_path):
    target = write_atomic(tmp_path / "result.json", '{"old": 1}')

    def half_then_fail(f):
        f.write(b'{"new": ')
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        write_with(target, half_then_fail)

    def interrupted(f):
        f.write(b"partial")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_with(target, interrupted)
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_bytes(b"partial")
            raise RuntimeError("encoder died")
    assert json.loads(target.read_text()) == {"old": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["result.json"]


def test_two_writers_of_one_target_use_different_temporary_files(tmp_path):
    target = tmp_path / "oracle.csv"
    with atomic_path(target) as first, atomic_path(target) as second:
        assert first != second and first.parent == second.parent == tmp_path
        assert first.name.startswith(".oracle.csv.") and first.suffix == ".csv"  # hidden, the target's suffix
        first.write_text("first\n")
        second.write_text("second\n")
    assert target.read_text() == "first\n"  # the outer block ended last: its content won, whole
    assert [p.name for p in tmp_path.iterdir()] == ["oracle.csv"]


def test_concurrent_writers_leave_one_whole_version(tmp_path):
    target = tmp_path / "shared.txt"
    versions = [str(i) * 100_000 for i in range(8)]
    threads = [threading.Thread(target=write_atomic, args=(target, text)) for text in versions]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert target.read_text() in versions
    assert [p.name for p in tmp_path.iterdir()] == ["shared.txt"]


def test_the_callers_write_through_the_one_helper(tmp_path):
    """Each former variant's file, read back (store, oracle CSV, MCAP recovery) and the viz/record names."""
    from wormopt.mcap import McapLog, read_messages, recover
    from wormopt.model.constraint import Constraint
    from wormopt.model.params import WormModel
    from wormopt.record import files
    from wormopt.runs.oracle_task import write_csv
    from wormopt.simulator.oracle import OracleTable
    from wormopt.simulator.store import OracleStore
    from wormopt.viz import animation, kymo

    assert files.write_atomic is write_atomic and animation.write_atomic is write_atomic
    assert kymo.write_atomic is write_atomic and animation.atomic_path is atomic_path
    table = OracleTable(["X.", ".X"], np.array([1, 1]), *(np.array([0.5, 0.25]) for _ in range(5)))
    store = OracleStore(tmp_path / "store")
    model, constraint = WormModel().with_(dynamics={"n_segments": 2}), Constraint(2, 1)
    saved = store.save(table, model, constraint)
    assert store.load(model, constraint).velocity_mps.tolist() == [0.5, 0.25]
    assert [p.name for p in saved.parent.iterdir()] == [saved.name]  # no temporary file beside it
    csv = write_csv(table, tmp_path / "oracle.csv").read_text().splitlines()
    assert csv[1:] == ["X.,1,0.5,0.5,0.5,0.5,0.5", ".X,1,0.25,0.25,0.25,0.25,0.25"]
    with McapLog(tmp_path / "run.mcap") as log:
        log.register("/t", "t", {"type": "object"})
        for i in range(3):
            log.write("/t", i, {"i": i})
    report = recover(tmp_path / "run.mcap", tmp_path / "out.mcap")
    assert report.messages == 3 and [m["i"] for _, _, m in read_messages(report.path, "/t")] == [0, 1, 2]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["oracle.csv", "out.mcap", "run.mcap", "store"]
