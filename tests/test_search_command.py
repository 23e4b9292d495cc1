"""``wormopt search`` and search jobs in sweeps: what a search run writes, read back, and bad input."""

import csv
import io
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from settings import BASIC, SHORT, TINY
from typer.testing import CliRunner

from wormopt.cli.main import app
from wormopt.config.compose import compose
from wormopt.config.method import SEARCH_METHODS
from wormopt.config.resolve import Problem
from wormopt.mcap import read_messages, read_metadata
from wormopt.record.curves import SEARCH_ANYTIME_COLUMNS
from wormopt.record.index import RunIndex
from wormopt.runs import search_task, sweep
from wormopt.search.result import METHODS
from wormopt.simulator import oracle

CAP = {"tpe": 15, "ga": 30}  # keep Optuna and pymoo short; the others end by the preset cap or by themselves
QUICK = {"tpe": ["method.tpe.patience=5"], "ga": ["method.ga.pop_size=10"]}


def invoke(*args):
    return CliRunner().invoke(app, list(args), prog_name="wormopt")


def only_run(root: Path) -> Path:
    (run_dir,) = [p for p in (root / "runs" / "search").iterdir() if p.is_dir()]
    return run_dir


@pytest.fixture(scope="module")
def optimum_3():
    """The oracle's answer for budget 3 of the study's worm under SHORT, enumerated independently."""
    problem = Problem.from_cfg(compose([*SHORT, "budget=3"]))
    return oracle.enumerate_velocities(problem.model, problem.constraint)


@pytest.mark.parametrize("name", SEARCH_METHODS)
def test_search_command_writes_curve_record_and_mcap_that_agree(name, tmp_path, monkeypatch, optimum_3):
    monkeypatch.chdir(tmp_path)
    cap = [f"method.max_evaluations={CAP[name]}"] if name in CAP else []
    out = invoke("search", f"method={name}", "budget=3", *SHORT, *cap, *QUICK.get(name, []))
    assert out.exit_code == 0, out.output
    run_dir = only_run(tmp_path)
    result = json.loads((run_dir / "result.json").read_text())
    assert (result["command"], result["status"], result["method"], result["constraint"]) == (
        "search",
        "done",
        name,
        "budget=3",
    )
    # the curve: one row per distinct configuration, monotone, its last row the record's answer
    rows = list(csv.DictReader(io.StringIO((run_dir / "anytime.csv").read_text())))
    assert list(rows[0]) == SEARCH_ANYTIME_COLUMNS
    assert [int(r["evaluations"]) for r in rows] == list(range(1, result["evaluations"] + 1))
    assert [int(r["cycles"]) for r in rows] == [2 * int(r["evaluations"]) for r in rows]  # warmup 1 + measure 1
    best = [float(r["best_velocity_mps"]) for r in rows if r["best_velocity_mps"]]
    assert best == sorted(best) and [float(r["wall_s"]) for r in rows] == sorted(float(r["wall_s"]) for r in rows)
    assert rows[-1]["best_config"] == result["config"]
    assert float(rows[-1]["best_velocity_mps"]) == pytest.approx(result["velocity_mps"], rel=1e-8)
    # cost and the cap
    assert result["evaluations"] <= result["max_evaluations"] and result["cycles"] == 2 * result["evaluations"]
    if name == "exhaustive":
        assert (result["evaluations"], result["stop"]) == (math.comb(11, 3), "complete")
    # the oracle's optimum and the gap, against an independent enumeration
    best_config, v_opt = optimum_3.optimum()
    assert (result["oracle_config"], result["oracle_velocity_mps"]) == (best_config, v_opt)
    assert result["velocity_mps"] == optimum_3.velocities()[result["config"]]
    assert result["gap"] == pytest.approx(1 - result["velocity_mps"] / v_opt)
    # the MCAP log: the same rows at evaluations x 1 ms, then the best configuration's trajectory
    mcap = run_dir / "search.mcap"
    anytime = read_messages(mcap, "/search/anytime")
    assert [t for _, t, _ in anytime] == [int(r["evaluations"]) * 1_000_000 for r in rows]
    assert [m["best_config"] for _, _, m in anytime] == [r["best_config"] for r in rows]
    assert anytime[-1][2]["best_velocity_mps"] == result["velocity_mps"]
    scores = [None if r["best_score"] == "" else float(r["best_score"]) for r in rows]  # the CSV keeps 9 digits
    logged = [m["best_score"] for _, _, m in anytime]
    assert [x is None for x in logged] == [x is None for x in scores]
    assert [x for x in logged if x is not None] == pytest.approx([x for x in scores if x is not None], rel=1e-8)
    states = read_messages(mcap, "/worm/state")
    assert states and states[0][1] == result["evaluations"] * 1_000_000
    segments = read_messages(mcap, "/worm/segments")
    assert [s == "X" for s in result["config"]] == segments[0][2]["active"]
    assert read_metadata(mcap)["param.method.name"] == name
    assert result["mcap_messages"] == len(read_messages(mcap))


def test_same_seed_same_search_other_seed_other_search(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    curves = []
    for name, seed in (("a", 1), ("b", 1), ("c", 2)):
        args = ["method=anneal", "method.max_evaluations=30", "budget=3", f"seed={seed}", *SHORT]
        out = invoke("search", *args, f"hydra.run.dir=runs/{name}")
        assert out.exit_code == 0, out.output
        rows = csv.DictReader(io.StringIO((tmp_path / "runs" / name / "anytime.csv").read_text()))
        curves.append([(r["evaluations"], r["best_velocity_mps"], r["best_config"]) for r in rows])
    assert curves[0] == curves[1] and curves[0] != curves[2] and len(curves[0]) == 30


def test_a_space_over_the_oracle_limit_leaves_its_fields_empty(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    # C(20, 10) = 184,756 configurations: above an oracle limit of 2^16
    args = ["method=random", "dynamics.n_segments=20", "budget=10", "method.max_evaluations=4", "oracle.limit=65536"]
    out = invoke("search", *args, *SHORT)
    assert out.exit_code == 0, out.output
    result = json.loads((only_run(tmp_path) / "result.json").read_text())
    assert (result["evaluations"], result["cycles"], result["stop"]) == (4, 8, "max_evaluations")
    assert result["config"].count("X") == 10 and len(result["config"]) == 20
    assert result["oracle_config"] is None and result["gap"] is None and result["reached_optimum"] is None


@pytest.mark.parametrize(
    "args, message",
    [
        (["method=nope"], "method"),
        (["method=random", "method.max_evaluations=0"], "method.max_evaluations=0 is invalid: must be >= 1"),
        (["method=greedy", "budget=9", "mask=center5"], "budget=9"),
    ],
)
def test_bad_search_input_is_one_line_exit_2_and_no_run_directory(args, message, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = invoke("search", *args, *SHORT)
    assert out.exit_code == 2, out.output
    assert len(out.stderr.strip().splitlines()) == 1 and message in out.stderr
    assert not (tmp_path / "runs").exists()


def test_a_sweep_of_two_methods_writes_two_search_records_and_skips_them_next_time(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = ["method=ga,greedy", "budget=2", *SHORT, "method.ga.pop_size=6", BASIC]
    out = invoke("sweep", *args, "hydra.sweep.dir=runs/s1")
    assert out.exit_code == 0, out.output
    records = [json.loads((tmp_path / "runs/s1" / str(i) / "result.json").read_text()) for i in (0, 1)]
    assert [(r["command"], r["status"], r["method"]) for r in records] == [
        ("search", "done", "ga"),
        ("search", "done", "greedy"),
    ]
    assert all((tmp_path / "runs/s1" / str(i) / "anytime.csv").is_file() for i in (0, 1))
    again = invoke("sweep", *args, "hydra.sweep.dir=runs/s2")
    assert again.exit_code == 0 and "0 done, 2 skipped" in again.output


def test_a_sweep_of_ppo_and_greedy_trains_one_job_and_searches_the_other(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = invoke("sweep", "method=ppo,greedy", "budget=2", *TINY, BASIC, "hydra.sweep.dir=runs/mix")
    assert out.exit_code == 0, out.output
    ppo, greedy = [json.loads((tmp_path / "runs/mix" / str(i) / "result.json").read_text()) for i in (0, 1)]
    assert (ppo["command"], ppo["method"], ppo["timesteps"], ppo["stop"]) == ("train", "ppo", 96, "total_timesteps")
    assert (greedy["command"], greedy["method"], greedy["stop"]) == ("search", "greedy", "converged")
    assert greedy["cycles"] == 2 * greedy["evaluations"] and ppo["cycles"] == 2 * ppo["evaluations"]


def test_search_help_lists_the_method_keys():
    out = invoke("search", "--help")
    assert out.exit_code == 0 and "method.max_evaluations=N" in out.output and "wormopt search method=ga" in out.output


def test_an_interrupted_search_is_recorded_and_a_sweep_job_restarts_it_from_zero(tmp_path, monkeypatch):
    def ctrl_c(problem, conf, seed):
        problem.evaluate(problem.constraint.configurations()[:3])
        raise KeyboardInterrupt

    cfg = compose([*sweep.ONE_CORE, *SHORT, "method=random", "budget=2", "method.max_evaluations=10"])
    run_dir = tmp_path / "job"
    monkeypatch.setitem(METHODS, "random", ctrl_c)
    interrupted = search_task.run(cfg, run_dir, progress=False).to_json()
    assert interrupted["status"] == "interrupted" and interrupted["method"] == "random"
    assert not (run_dir / "anytime.csv").exists()
    monkeypatch.undo()
    redone = sweep.job(cfg, run_dir, RunIndex(tmp_path / "runs")).to_json()
    assert (redone["status"], redone["evaluations"], redone["stop"]) == ("done", 10, "max_evaluations")
    rows = (run_dir / "anytime.csv").read_text().splitlines()
    assert len(rows) == 1 + 10  # header and ten evaluations: nothing kept from the interrupted life


def test_sigterm_ends_a_search_as_interrupted_with_exit_130(tmp_path):
    run_dir = tmp_path / "term"
    # about 20 s of simulation on one core: long enough to be stopped in the middle
    args = ["method=random", "method.max_evaluations=2048", "method.random.batch_size=4", "sim.threads=1"]
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}  # this checkout's wormopt
    proc = subprocess.Popen(
        [sys.executable, "-m", "wormopt.cli.main", "search", *args, f"hydra.run.dir={run_dir}"],
        cwd=tmp_path,
        env=env,
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    deadline = time.time() + 120
    while not (run_dir / "result.json").is_file() and time.time() < deadline:
        time.sleep(0.1)
    time.sleep(1.5)
    os.killpg(proc.pid, signal.SIGTERM)
    assert proc.wait(timeout=60) == 130
    record = json.loads((run_dir / "result.json").read_text())
    assert (record["command"], record["status"], record["method"]) == ("search", "interrupted", "random")
    assert "not resumed" in proc.stdout.read()  # and how to go on: run it again
    assert not (run_dir / "anytime.csv").exists()
