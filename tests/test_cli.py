"""The CLI in-process: commands write what they promise; bad input is one line, exit 2, no directory."""

import json
from math import comb

import pandas as pd
import pytest
from settings import SHORT
from typer.testing import CliRunner

from wormopt.cli.main import app
from wormopt.simulator import oracle

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, list(args), prog_name="wormopt")


def test_help_lists_commands_and_overrides():
    out = invoke("--help").output
    for command in ("oracle", "simulate", "config", "mcap"):
        assert command in out
    sub = invoke("oracle", "--help").output
    assert "dynamics.{n_segments=11" in sub and "center5" in sub and "wormopt oracle budget=3" in sub
    train = " ".join(invoke("train", "--help").output.split())  # Typer folds long lines
    for key in (
        "env.{kind=auto",
        "exploring_starts=0.8",
        "reward.{alpha=10.0",
        "regularizer=log_barrier",
        "ent_coef_final=0.0",
        "total_timesteps=40000",
    ):
        assert key in train, key
    from wormopt.runs.train_task import RESUME_MAY_CHANGE

    assert all(key in train for key in RESUME_MAY_CHANGE) and "resume=RUN_DIR continues a run" in train


def test_oracle_writes_csv_and_prints_best(tmp_path):
    run_dir = tmp_path / "o"
    result = invoke("oracle", "budget=2", *SHORT, f"hydra.run.dir={run_dir}")
    assert result.exit_code == 0, result.output
    table = pd.read_csv(run_dir / "oracle.csv", dtype={"config": str})
    assert len(table) == comb(11, 2) and list(table.columns) == oracle.COLUMNS  # test_oracle pins the order
    assert (table["power_w"] > 0).all() and (table["abs_power_w"] >= table["power_w"]).all()
    saved = json.loads((run_dir / "result.json").read_text())
    best = table.loc[table["velocity_mps"].idxmax()]
    assert saved["oracle_config"] == best["config"] and saved["constraint"] == "budget=2"
    assert best["config"] in result.output
    composed = (run_dir / ".hydra" / "config.yaml").read_text()
    assert "budget: 2" in composed and "measure_cycles: 1" in composed


def test_config_show_prints_composed_yaml():
    result = invoke("config", "show", "mask=center3", "dynamics.k=300")
    assert result.exit_code == 0
    assert "segments:\n  - 5\n  - 6\n  - 7" in result.output and "k: 300.0" in result.output


@pytest.mark.parametrize(
    "args, words",
    [
        (["oracle", "dynamics.k=abc"], "dynamics.k=abc"),
        (["oracle", "dynamics.nope=3"], "nope"),
        (["oracle", "mask=center9"], "unknown mask 'center9'"),
        (["oracle", "mask.segments=[13]"], "numbered 1..11"),
        (["oracle", "budget=12"], "out of range"),
        (["oracle", "budget=7", "mask=center5"], "infeasible"),
        (["oracle", "gait.a=1.2"], "gait.a"),
        (["oracle", "notakey"], "notakey"),
        (["simulate"], "simulate needs config="),
        (["simulate", "config=XXX"], "is not a configuration"),
        (["simulate", "config=....X......", "mask=center2"], None),
        (["simulate", "config=.....XX....", "mask=center2"], "violates the constraint mask=6,7"),
        (["config", "show", "sim.dt=1"], "sim.dt"),
        (["oracle", "mask.segments=[1,2,3,4,5,6,7,8,9,10,11]"], "mask.segments masks all 11 segments"),
        (["train", "ppo.batch_size=24"], "ppo.batch_size=24 does not divide the rollout of"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_no_run_dir(tmp_path, monkeypatch, args, words):
    monkeypatch.chdir(tmp_path)
    result = invoke(*args, *SHORT) if args[0] != "config" else invoke(*args)
    if words is None:  # a valid neighbour of the bad cases: it runs
        assert result.exit_code == 0, result.output
        return
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("wormopt: error:") and words in lines[0]
    assert "Traceback" not in result.output
    assert not (tmp_path / "runs").exists()


@pytest.mark.parametrize("command", [["oracle", "budget=1"], ["train", "budget=2"]])
def test_a_run_directory_that_cannot_be_made_is_one_line_exit_2(tmp_path, monkeypatch, command):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a-file").write_text("not a folder")
    for run_dir, words in (
        (tmp_path / "a-file" / "run", "cannot be made: Not a directory"),
        (tmp_path / "a-file", "is a file, not a directory"),
    ):
        result = invoke(*command, *SHORT, f"hydra.run.dir={run_dir}")
        lines = result.stderr.strip().splitlines()
        assert result.exit_code == 2 and len(lines) == 1 and f"hydra.run.dir={run_dir}" in lines[0], result.output
        assert words in lines[0] and "Traceback" not in result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]


def test_physics_failure_during_a_run_leaves_no_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    # a deep, fast gait on soft segments passes validation but collapses a segment
    result = invoke(
        "simulate", "config=XXXXXXXXXXX", "gait.a=0.97", "dynamics.Kp=20", "dynamics.Kd=1", "dynamics.k=5", *SHORT
    )
    assert result.exit_code == 2, result.output
    assert "collapsed" in result.stderr and "segment" in result.stderr
    assert not any((tmp_path / "runs").rglob("*.json"))
    assert not (tmp_path / "runs" / "simulate").exists() or not any((tmp_path / "runs" / "simulate").iterdir())


def test_simulate_writes_an_mcap_that_reads_back_to_the_simulated_numbers(tmp_path, short_model):
    import numpy as np

    from wormopt.mcap import read_attachments, read_messages, read_metadata
    from wormopt.simulator.engine import Simulator

    run_dir = tmp_path / "s"
    result = invoke("simulate", "config=....XXXXX..", *SHORT, f"hydra.run.dir={run_dir}")
    assert result.exit_code == 0, result.output
    saved = json.loads((run_dir / "result.json").read_text())
    active = np.array([c == "X" for c in "....XXXXX.."])
    traj, steady = Simulator(short_model).trajectory(active)
    assert saved["velocity_mps"] == steady.velocity[0] and f"{steady.velocity[0]:.4f}" in result.output
    states = read_messages(run_dir / "trajectory.mcap", "/worm/state")
    assert len(states) == len(traj.time) == saved["trajectory_messages"] // 4
    t_ns, msg = states[42][1:]
    assert t_ns == round(traj.time[42] * 1e9)
    np.testing.assert_array_equal(msg["x"], traj.x[42])
    assert {topic for topic, _, _ in read_messages(run_dir / "trajectory.mcap")} == {
        "/worm/state",
        "/worm/segments",
        "/worm/forces",
        "/worm/scene",
    }
    assert "measure_cycles: 1" in read_attachments(run_dir / "trajectory.mcap")["config.yaml"]
    meta = read_metadata(run_dir / "trajectory.mcap")
    assert meta["param.config"] == "....XXXXX.." and "version.numba" in meta and "git_commit" in meta


def test_mcap_recover_command_rescues_a_truncated_file(tmp_path):
    from wormopt.mcap import read_messages

    run_dir = tmp_path / "s"
    assert invoke("simulate", "config=XXXXXXXXXXX", *SHORT, f"hydra.run.dir={run_dir}").exit_code == 0
    whole = (run_dir / "trajectory.mcap").read_bytes()
    cut = tmp_path / "killed.mcap.part"
    cut.write_bytes(whole[: int(len(whole) * 0.7)])
    result = invoke("mcap", "recover", str(cut))
    assert result.exit_code == 0, result.output
    recovered = read_messages(tmp_path / "killed.mcap")
    original = {(t, ns): m for t, ns, m in read_messages(run_dir / "trajectory.mcap")}
    assert 0 < len(recovered) < len(original) and "truncated" in result.output
    assert all(original[(t, ns)] == m for t, ns, m in recovered)
    bad = invoke("mcap", "recover", str(tmp_path / "nope.mcap"))
    assert bad.exit_code == 2 and "no such file" in bad.stderr
    (tmp_path / "text.mcap").write_text("hello")
    assert invoke("mcap", "recover", str(tmp_path / "text.mcap")).exit_code == 2


def test_runs_in_the_same_second_get_their_own_directories(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for _ in range(2):
        assert invoke("oracle", "budget=1", *SHORT).exit_code == 0
    dirs = sorted((tmp_path / "runs" / "oracle").iterdir())
    assert len(dirs) == 2 and all((d / "oracle.csv").is_file() for d in dirs)


def test_the_installed_command_keeps_exit_codes_and_output(tmp_path):
    """``main()`` (freezing numba's objects before the interpreter exits): codes, output and files survive."""
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "wormopt.cli.main", "oracle", "budget=1", *SHORT, f"hydra.run.dir={tmp_path / 'r'}"]
    ok = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0 and "optimum" in ok.stdout
    assert len((tmp_path / "r" / "oracle.csv").read_text().splitlines()) == 1 + 11
    bad = subprocess.run([*cmd[:4], "budget=99"], capture_output=True, text=True, timeout=120)
    assert (
        bad.returncode == 2 and bad.stderr.strip() == "wormopt: error: budget=99 is out of range: allowed 1..11 or null"
    )


def test_an_oracle_the_store_answers_never_imports_numba(tmp_path):
    """The second ``wormopt oracle`` of one physics reads the stored table: it must not pay numba's import and
    cache load (about half a second), and prints the same optimum."""
    import subprocess
    import sys

    args = ["oracle", "budget=2", *SHORT, f"oracle.store={tmp_path / 'store'}"]
    script = (
        "import sys\n"
        "from wormopt.cli.main import main\n"
        "sys.argv = ['wormopt', *sys.argv[1:]]\n"
        "try:\n    main()\nexcept SystemExit as exit:\n    assert not exit.code, exit.code\n"
        "print('numba imported:', 'numba' in sys.modules)\n"
    )
    runs = [
        subprocess.run(
            [sys.executable, "-c", script, *args, f"hydra.run.dir={tmp_path / name}"],
            capture_output=True,
            text=True,
            timeout=120,
            cwd=tmp_path,
        )
        for name in ("first", "second")
    ]
    assert [r.returncode for r in runs] == [0, 0], runs[0].stderr + runs[1].stderr
    assert runs[0].stdout.rstrip().endswith("numba imported: True")  # it simulated
    assert runs[1].stdout.rstrip().endswith("numba imported: False")  # the store answered
    optimum = [line for r in runs for line in r.stdout.splitlines() if line.startswith("optimum")]
    assert len(optimum) == 2 and optimum[0].split(";")[0] == optimum[1].split(";")[0]  # "optimum C at v m/s"
    first, second = ((tmp_path / name / "oracle.csv").read_text() for name in ("first", "second"))
    assert first == second and len(first.splitlines()) == 1 + 55  # C(11, 2) rows
