"""A large oracle as shards: a sweep of ``method=exhaustive oracle.shards=n oracle.shard=0..n-1`` jobs fills the
store, ``wormopt oracle oracle.shards=n`` merges them into the whole table, and the limit applies per shard."""

import json

import numpy as np
import pytest
from settings import BASIC, SHORT
from typer.testing import CliRunner

from wormopt.cli.main import app
from wormopt.config.compose import compose
from wormopt.config.resolve import Problem
from wormopt.errors import ConfigError
from wormopt.model.constraint import Constraint
from wormopt.runs import oracle_task
from wormopt.runs.search_task import search_from_cfg
from wormopt.simulator import oracle
from wormopt.simulator.store import OracleStore

N8 = ["dynamics.n_segments=8", *SHORT]  # 2^8 = 256 configurations: shards of 85, 85 and 86


def invoke(*args):
    return CliRunner().invoke(app, list(args), prog_name="wormopt")


def _whole():
    problem = Problem.from_cfg(compose(N8))
    return problem, oracle.enumerate_velocities(problem.model, problem.constraint)


def test_a_sweep_of_shards_then_a_merge_equals_the_unsharded_oracle_row_by_row(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = invoke("sweep", "method=exhaustive", *N8, "oracle.shards=3", "oracle.shard=0..2", BASIC, "hydra.sweep.dir=sw")
    assert out.exit_code == 0, out.output
    jobs = [json.loads((tmp_path / "sw" / str(i) / "result.json").read_text()) for i in range(3)]
    assert [(j["command"], j["status"], j["shard"], j["shards"]) for j in jobs] == [
        ("oracle", "done", i, 3) for i in range(3)
    ]
    assert [j["n_configs"] for j in jobs] == [85, 85, 86] and not any(j["from_store"] for j in jobs)
    assert not (tmp_path / "sw" / "0" / "oracle.csv").exists()  # a shard lives in the store only
    problem, whole = _whole()
    store = OracleStore(tmp_path / "runs" / "oracle-store")
    assert all(store.path(problem.model, problem.constraint, (i, 3)).is_file() for i in range(3))
    assert not store.path(problem.model, problem.constraint).exists()

    out = invoke("oracle", *N8, "oracle.shards=3", "hydra.run.dir=merged")
    assert out.exit_code == 0, out.output
    assert (tmp_path / "merged" / "oracle.csv").read_text() == whole.to_csv()  # every row, in order
    result = json.loads((tmp_path / "merged" / "result.json").read_text())
    assert result["from_store"] and result["n_configs"] == 256
    assert (result["oracle_config"], result["oracle_velocity_mps"]) == whole.optimum()
    merged = store.load(problem.model, problem.constraint)  # stored as the unsharded entry, bitwise
    assert merged is not None and merged.config == whole.config
    for name in oracle.COLUMNS[1:]:
        np.testing.assert_array_equal(getattr(merged, name), getattr(whole, name))
    # the search reads the merged table: its oracle fields without enumerating anything
    counted = []
    monkeypatch.setattr(oracle, "enumerate_velocities", lambda *a, **k: counted.append(a))
    _, fields = search_from_cfg(compose([*N8, "method=greedy", f"runs_root={tmp_path / 'runs'}"]))
    assert counted == [] and (fields["oracle_config"], fields["oracle_velocity_mps"]) == whole.optimum()


def test_the_same_shard_sweep_again_skips_its_done_jobs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = ["sweep", "method=exhaustive", *N8, "budget=2", "oracle.shards=2", "oracle.shard=0..1", BASIC]
    assert invoke(*args, "hydra.sweep.dir=a").exit_code == 0
    out = invoke(*args, "hydra.sweep.dir=b")
    assert out.exit_code == 0, out.output
    for i in range(2):
        marker = json.loads((tmp_path / "b" / str(i) / "result.json").read_text())
        assert marker["status"] == "skipped" and marker["existing_run"] == str((tmp_path / "a" / str(i)).absolute())


def test_a_merge_with_a_shard_missing_names_it_in_one_line_and_leaves_no_run_dir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    problem = Problem.from_cfg(compose(N8))
    store = OracleStore(tmp_path / "runs" / "oracle-store")
    for i in (0, 2):
        oracle.enumerate_velocities(problem.model, problem.constraint, shard=(i, 3), store=store)
    out = invoke("oracle", *N8, "oracle.shards=3", "hydra.run.dir=merged")
    assert out.exit_code == 2 and len(out.stderr.strip().splitlines()) == 1
    assert "lacks shard(s) 1 of full with n_segments=8" in out.stderr
    assert not (tmp_path / "merged").exists()


def test_the_limit_applies_per_shard(tmp_path):
    def check(*args):
        oracle_task.check(compose([*N8, f"runs_root={tmp_path}", "oracle.limit=100", *args]))

    check("oracle.shards=3", "oracle.shard=2")  # 86 <= 100: allowed
    with pytest.raises(ConfigError, match="allows 256 configurations, over the oracle's limit of 100"):
        check()
    with pytest.raises(ConfigError, match="shard 0 of 2 of constraint full with n_segments=8 holds 128 of 256"):
        check("oracle.shards=2", "oracle.shard=0")
    with pytest.raises(ConfigError, match="limit of 100 per shard"):
        oracle.enumerate_velocities(None, Constraint(8), limit=100, shard=(0, 2))  # refused before any model
