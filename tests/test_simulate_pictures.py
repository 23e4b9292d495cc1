"""`wormopt simulate` draws the gait: kymograph.png, trajectory.mp4 and trajectory.gif, or a warning."""

import json

import imageio.v3 as iio
import numpy as np
import pytest
from settings import SHORT
from typer.testing import CliRunner

from wormopt.cli.main import app
from wormopt.viz import AnimationError


def invoke(*args):
    return CliRunner().invoke(app, list(args), prog_name="wormopt")


def test_simulate_writes_a_kymograph_and_an_animation_that_read_back(tmp_path):
    run_dir = tmp_path / "s"
    out = invoke("simulate", "config=....XXXXX..", *SHORT, f"hydra.run.dir={run_dir}")
    assert out.exit_code == 0, out.output
    record = json.loads((run_dir / "result.json").read_text())
    assert record["pictures"] == ["kymograph.png", "trajectory.mp4", "trajectory.gif"] and record["warnings"] == []
    assert (run_dir / "kymograph.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    video = iio.imread(run_dir / "trajectory.mp4")
    # 2 gait cycles at 100 Hz = 150 samples; played at half speed and 50 fps: one frame per sample
    assert video.shape[0] == 150 and video.shape[-1] == 3
    gif = iio.imread(run_dir / "trajectory.gif")
    assert gif.ndim == 4 and (run_dir / "trajectory.gif").stat().st_size <= 2_000_000
    assert (run_dir / "result.json").stat().st_mode & 0o777 == (run_dir / "kymograph.png").stat().st_mode & 0o777


def test_no_animation_skips_the_videos_and_keeps_the_kymograph(tmp_path):
    run_dir = tmp_path / "s"
    out = invoke("simulate", "--no-animation", "config=XXXXXXXXXXX", *SHORT, f"hydra.run.dir={run_dir}")
    assert out.exit_code == 0, out.output
    written = {p.name for p in run_dir.iterdir() if not p.name.startswith(".") and p.suffix != ".log"}
    assert written == {"kymograph.png", "result.json", "trajectory.mcap"}


def test_an_animation_that_cannot_be_written_is_a_warning_and_the_run_stands(tmp_path, monkeypatch):
    def no_codec(traj, L0, mp4, gif, **kwargs):
        gif.write_bytes(b"GIF89a")
        raise AnimationError("trajectory.mp4: ffmpeg is not available", written=[gif])

    monkeypatch.setattr("wormopt.runs.simulate_task.animate", no_codec)
    run_dir = tmp_path / "s"
    out = invoke("simulate", "config=XXXXXXXXXXX", *SHORT, f"hydra.run.dir={run_dir}")
    assert out.exit_code == 0, out.output
    record = json.loads((run_dir / "result.json").read_text())
    assert record["status"] == "done" and record["pictures"] == ["kymograph.png", "trajectory.gif"]
    assert record["warnings"] == ["animation not written: trajectory.mp4: ffmpeg is not available"]
    assert "wormopt: warning: animation not written" in out.stderr
    assert np.isfinite(record["velocity_mps"]) and (run_dir / "trajectory.mcap").is_file()


def test_simulate_reports_the_energy_the_oracle_table_has_and_no_cost_without_motion(tmp_path):
    from wormopt.config.compose import compose
    from wormopt.config.resolve import Problem
    from wormopt.simulator import oracle

    out = invoke("simulate", "--no-animation", "config=....XXXXX..", *SHORT, f"hydra.run.dir={tmp_path / 's'}")
    assert out.exit_code == 0, out.output
    record = json.loads((tmp_path / "s" / "result.json").read_text())
    problem = Problem.from_cfg(compose(SHORT))
    table = oracle.enumerate_velocities(problem.model, problem.constraint)
    row = table.config.index("....XXXXX..")
    # the reference kernel (simulate) and the batched one (oracle) sum in another order: equal to rounding
    for key in ("power_w", "abs_power_w", "cost_of_transport"):
        assert record[key] == pytest.approx(float(getattr(table, key)[row]), rel=1e-12) and record[key] > 0
    assert record["dissipation_w"] > 0 and f"power P+ {record['power_w']:.3f} W" in out.output
    still = invoke("simulate", "--no-animation", "config=...........", *SHORT, f"hydra.run.dir={tmp_path / 'z'}")
    assert json.loads((tmp_path / "z" / "result.json").read_text())["cost_of_transport"] is None, still.output
