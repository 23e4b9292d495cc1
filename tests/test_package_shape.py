"""The package's shape: every package a regular one, a version, one progress-bar library, rows for pandas."""

from __future__ import annotations

import io
import re
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pandas as pd

import wormopt

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = (ROOT / "pyproject.toml").read_text()  # read as text: tomllib is not in Python 3.10


def test_every_python_package_has_an_init_with_a_docstring():
    folders = {p.parent for p in (ROOT / "wormopt").rglob("*.py") if "__pycache__" not in p.parts}
    missing = sorted(str(f.relative_to(ROOT)) for f in folders if not (f / "__init__.py").is_file())
    assert missing == []
    for package in ("report", "training"):
        text = (ROOT / "wormopt" / package / "__init__.py").read_text()
        assert text.startswith('"""') and text.count("\n") == 1  # one line, imports nothing


def test_version_is_the_installed_distributions_and_a_source_tree_gets_a_placeholder(tmp_path):
    assert wormopt.__version__ == metadata.version("wormopt")
    assert wormopt.__version__ == re.search(r'^version = "([^"]+)"$', PYPROJECT, flags=re.M).group(1)
    # a copy of the package that no installed distribution describes: the metadata lookup fails
    probe = (
        "import importlib.metadata as m\n"
        "def missing(name):\n"
        "    raise m.PackageNotFoundError(name)\n"
        "m.version = missing\n"
        "import wormopt\n"
        "print(wormopt.__version__)\n"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "0+unknown", out.stderr


def test_rich_is_the_one_progress_bar_library():
    dependencies = re.search(r"^dependencies = \[\n(.*?)^\]", PYPROJECT, flags=re.M | re.S).group(1)
    assert re.findall(r'^\s+"(rich|tqdm)\W', dependencies, flags=re.M) == ["rich"]
    sources = [p for p in (ROOT / "wormopt").rglob("*.py") if "tqdm" in p.read_text()]
    assert sources == []


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_calibration_bar_counts_loss_evaluations_and_shows_the_last_loss(monkeypatch):
    from wormopt.calibrate.fit import progress_bar

    terminal = _Terminal()
    monkeypatch.setattr("sys.stderr", terminal)
    with progress_bar("calibrate study", 3, enabled=True) as tick:
        for loss in (0.5, 0.25, 0.125):
            tick(f"loss {loss:.4g}")
    shown = terminal.getvalue()
    assert "calibrate study" in shown and "3/3" in shown and "loss 0.125" in shown
    quiet = _Terminal()
    monkeypatch.setattr("sys.stderr", quiet)
    with progress_bar("calibrate study", 3, enabled=False) as tick:
        tick("loss 1")
    assert quiet.getvalue() == ""


def test_read_rows_builds_a_dataframe_of_topic_log_time_and_the_fields(tmp_path):
    from wormopt.mcap import McapLog, read_messages, read_rows

    path = tmp_path / "log.mcap"
    with McapLog(path) as log:
        log.register("/t", "t", {"type": "object"})
        for i in range(3):
            log.write("/t", 1000 * i, {"i": i, "x": [i, 2 * i]})
    frame = pd.DataFrame(read_rows(path, "/t"))
    assert list(frame.columns) == ["topic", "log_time_ns", "i", "x"]
    assert frame["log_time_ns"].tolist() == [0, 1000, 2000] and frame["i"].tolist() == [0, 1, 2]
    assert frame["x"].tolist() == [[0, 0], [1, 2], [2, 4]] and set(frame["topic"]) == {"/t"}
    assert [(r["topic"], r["log_time_ns"]) for r in read_rows(path)] == [(t, ns) for t, ns, _ in read_messages(path)]
