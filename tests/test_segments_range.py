"""Every command for worms of 4 and of 40 segments: oracle, simulate, search and train (short models)."""

import json

import pandas as pd
import pytest
from settings import SHORT, TINY
from typer.testing import CliRunner

from wormopt.cli.main import app
from wormopt.config.compose import compose
from wormopt.config.resolve import Problem
from wormopt.model.constraint import Constraint
from wormopt.simulator.store import OracleStore


def invoke(*args):
    out = CliRunner().invoke(app, list(args), prog_name="wormopt")
    assert out.exit_code == 0, out.output
    return out


def result(path):
    return json.loads((path / "result.json").read_text())


@pytest.mark.parametrize("n", [4, 40])
def test_oracle_simulate_search_and_train_work_for_4_and_40_segments(n, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    worm = [f"dynamics.n_segments={n}", *SHORT]
    # the oracle of one actuator: n configurations, one per segment
    invoke("oracle", *worm, "budget=1", "hydra.run.dir=o")
    table = pd.read_csv(tmp_path / "o" / "oracle.csv", dtype={"config": str})
    assert len(table) == n == result(tmp_path / "o")["n_configs"] and set(table["n_active"]) == {1}
    # one configuration simulated alone has the oracle's velocity (the same simulator)
    head = "X" + "." * (n - 1)
    invoke("simulate", *worm, f"config={head}", "--no-animation", "hydra.run.dir=s")
    simulated = result(tmp_path / "s")
    oracle_row = table.loc[table["config"] == head].iloc[0]
    assert simulated["velocity_mps"] == pytest.approx(oracle_row["velocity_mps"], rel=1e-8, abs=1e-12)
    # greedy under a cap of 10 evaluations, compared with the stored answer key of budget 2
    invoke("search", *worm, "method=greedy", "method.max_evaluations=10", "budget=2", "hydra.run.dir=g")
    searched = result(tmp_path / "g")
    model = Problem.from_cfg(compose(worm)).model
    key = OracleStore(tmp_path / "runs" / "oracle-store").load(model, Constraint(n, budget=2))
    assert key is not None and len(key) == n * (n - 1) // 2
    assert searched["evaluations"] <= 10 and (searched["evaluations"] == 10) == (searched["stop"] == "max_evaluations")
    assert (searched["oracle_config"], searched["oracle_velocity_mps"]) == key.optimum()
    # a tiny training run of budget 2, against the same stored key
    invoke("train", *TINY, f"dynamics.n_segments={n}", "budget=2", "hydra.run.dir=t")
    trained = result(tmp_path / "t")
    assert trained["status"] == "done" and len(trained["config"]) == n and trained["config"].count("X") == 2
    assert (trained["oracle_config"], trained["oracle_velocity_mps"]) == key.optimum()
    assert trained["velocity_mps"] == key.velocity_mps[key.config.index(trained["config"])]
