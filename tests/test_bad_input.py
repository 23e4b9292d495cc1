"""Bad values of the newer keys: one line on stderr, exit 2, no traceback, and no directory left anywhere
(issue 17 §7). Every case fails in validation, before anything is simulated: the simulator is disabled."""

from pathlib import Path

import pytest
from settings import SHORT
from typer.testing import CliRunner

from wormopt.cli.main import app

FILE = "a-file"  # an existing file in the working directory: directories under it cannot be made

CASES = [
    # where a run writes: its directory, the runs index, the oracle's store, a sweep's directory
    (["oracle", f"hydra.run.dir={FILE}/run"], "hydra.run.dir="),
    (["oracle", f"oracle.store={FILE}/store"], "oracle.store="),
    (["oracle", f"oracle.store={FILE}"], "is a file, not a directory"),
    (["oracle", f"runs_root={FILE}/x"], "runs_root="),
    (["search", "method=greedy", "budget=2", f"runs_root={FILE}"], "is a file, not a directory"),
    (["sweep", "budget=1,2", "method=exhaustive", f"hydra.sweep.dir={FILE}/s"], "hydra.sweep.dir="),
    (["sweep", "budget=1,2", "method=greedy", f"runs_root={FILE}/x"], "job budget=1"),
    # an empty name would be the working directory
    (["oracle", "hydra.run.dir="], "hydra.run.dir is empty"),
    (["oracle", "runs_root="], "runs_root is empty"),
    (["oracle", "oracle.store="], "oracle.store is empty"),
    # oracle.*
    (["oracle", "oracle.limit=0"], "oracle.limit=0"),
    (["oracle", "oracle.shards=0"], "oracle.shards=0"),
    (["oracle", "oracle.shards=2", "oracle.shard=2"], "oracle.shard=2"),
    # sim.*, dynamics.*, gait.*
    (["oracle", "sim.steady=maybe"], "sim.steady="),
    (["oracle", "sim.steady_rtol=-1"], "sim.steady_rtol="),
    (["simulate", "config=XXXXXXXXXXX", "sim.steady_atol=nan"], "sim.steady_atol="),
    (["oracle", "dynamics.idle_gain=2"], "dynamics.idle_gain="),
    (["oracle", "dynamics.friction_segment=left"], "dynamics.friction_segment="),
    (["oracle", "gait.phase=random"], "gait.phase="),
    # reward.*
    (["oracle", "objective=fastest"], "reward.objective='fastest'"),
    (["search", "method=greedy", "budget=2", "reward.objective=speed_minus_power", "reward.weight=-1"], "weight"),
    # env.*, ppo.*
    (["train", "env.budgets=[0,3]"], "env.budgets="),
    (["train", "env.budgets=[2,3]", "budget=3"], "set one of them"),
    (["train", "budget=2", "env.exploring_starts=1.5"], "env.exploring_starts="),
    (["train", "budget=2", "ppo.policy=cnn"], "ppo.policy="),
    (["train", "ppo.policy=segments"], "needs the placement env"),
    (["train", "budget=2", "ppo.init_from=nowhere"], "ppo.init_from="),
    (["train", "budget=2", "ppo.regularizer=none"], "ppo.regularizer='none' is unknown: choose one of entropy"),
    # calibrate.*, target
    (["calibrate", "calibrate.method=nope"], "calibrate.method="),
    (["calibrate", "calibrate.max_evals=0"], "calibrate.max_evals="),
    (["calibrate", "calibrate.params=[gait.zz]"], "gait.zz"),
    (["calibrate", "calibrate.options=[dynamics.nope]"], "dynamics.nope"),
    (["calibrate", "calibrate.bounds.gait.f=[3,1]"], "calibrate.bounds.gait.f="),
    (["calibrate", "calibrate.xtol=-1"], "calibrate.xtol="),
    (["calibrate", "target=nope"], "unknown target 'nope'"),
    (["calibrate", "target.rows=[]"], "has no rows"),
    # method.* of the search methods
    (["search", "method=nope", "budget=2"], "unknown method 'nope'"),
    (["search", "method=greedy", "budget=2", "method.max_evaluations=0"], "method.max_evaluations="),
    (["search", "method=random", "budget=2", "method.random.batch_size=0"], "method.random.batch_size="),
    (["search", "method=anneal", "budget=2", "method.anneal.t_end=0"], "method.anneal.t_end="),
    (["search", "method=ga", "budget=2", "method.ga.crossover_prob=2"], "method.ga.crossover_prob="),
    (["search", "method=tpe", "budget=2", "method.tpe.patience=0"], "method.tpe.patience="),
]


def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


@pytest.fixture
def no_simulation(monkeypatch):
    """A case that got past validation would simulate: make that a failure of its own (exit 1)."""
    from wormopt.simulator.engine import Simulator

    def refuse(*args, **kwargs):
        raise AssertionError("simulated before the bad input was refused")

    monkeypatch.setattr(Simulator, "__init__", refuse)


@pytest.mark.parametrize("args, words", CASES, ids=[" ".join(a) for a, _ in CASES])
def test_bad_input_is_one_line_exit_2_and_leaves_no_directory(tmp_path, monkeypatch, no_simulation, args, words):
    monkeypatch.chdir(tmp_path)
    (tmp_path / FILE).write_text("not a folder")
    before = _tree(tmp_path)
    result = CliRunner().invoke(app, [*args, *SHORT], prog_name="wormopt")
    lines = result.stderr.strip().splitlines()
    assert result.exit_code == 2, (result.exit_code, result.output, result.exception)
    assert len(lines) == 1 and lines[0].startswith("wormopt: error: ") and words in lines[0], result.stderr
    assert "Traceback" not in result.output
    assert _tree(tmp_path) == before


def test_a_run_refused_by_its_physics_takes_away_its_directory_the_runs_folder_and_the_index_it_started(
    tmp_path, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    # passes validation, then collapses a segment while simulating (tests/test_cli.py); short and cheap
    collapse = ["config=XXXXXXXXXXX", "gait.a=0.97", "dynamics.Kp=20", "dynamics.Kd=1", "dynamics.k=5", *SHORT]
    result = CliRunner().invoke(app, ["simulate", *collapse], prog_name="wormopt")
    assert result.exit_code == 2 and "collapsed" in result.stderr
    assert _tree(tmp_path) == set()
    (tmp_path / "runs" / "simulate").mkdir(parents=True)  # another run's: kept, with its index line
    (tmp_path / "runs" / "index.jsonl").write_text('{"run_dir": "/elsewhere", "command": "train"}\n')
    result = CliRunner().invoke(app, ["simulate", *collapse], prog_name="wormopt")
    assert result.exit_code == 2 and _tree(tmp_path) == {"runs", "runs/simulate", "runs/index.jsonl"}
