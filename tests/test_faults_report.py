"""Table 3's fault columns read back from table3.csv and table3.md, against a brute force over the oracle's table."""

import json

import pandas as pd
import pytest
from omegaconf import OmegaConf
from settings import SHORT

from wormopt.config.compose import compose
from wormopt.config.resolve import Problem
from wormopt.report import build
from wormopt.report.fault_table import FAULT_COLUMNS
from wormopt.simulator import oracle
from wormopt.simulator.store import OracleStore


def worst_and_mean(v: dict, config: str) -> tuple[float, float]:
    fails = [config[:j] + "." + config[j + 1 :] for j, c in enumerate(config) if c == "X"]
    return min(v[f] for f in fails), sum(v[f] for f in fails) / len(fails)


def test_table3_gains_the_most_fault_tolerant_configuration_and_the_fastests_loss(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the runs' oracle store is runs/oracle-store here
    problem = Problem.from_cfg(compose(SHORT))
    store = OracleStore(tmp_path / "runs" / "oracle-store")  # the report reads the table from it
    full = oracle.enumerate_velocities(problem.model, problem.constraint, store=store)
    v = full.velocities()
    best5 = max((c for c in v if c.count("X") == 5), key=lambda c: v[c])
    cfg = compose([*SHORT, "budget=5"])
    run_dir = tmp_path / "runs" / "b5"
    (run_dir / ".hydra").mkdir(parents=True)
    (run_dir / ".hydra" / "config.yaml").write_text(OmegaConf.to_yaml(cfg))
    record = {"command": "train", "status": "done", "constraint": "budget=5", "seed": 0, "budget": 5, "masked": []}
    record.update(config="XXXXX......", velocity_mps=0.01, oracle_config=best5, oracle_velocity_mps=v[best5], gap=0.8)
    record.update(reached_optimum=False, timesteps=32, run_dir=str(run_dir))
    (run_dir / "result.json").write_text(json.dumps(record))
    build.build_report([tmp_path / "runs"], tmp_path / "rep", draw=False)
    t3 = pd.read_csv(tmp_path / "rep" / "table3.csv", dtype={"oracle_config": str, "tolerant_config": str})
    assert list(t3.columns[-len(FAULT_COLUMNS) :]) == FAULT_COLUMNS
    assert list(t3["actuators"]) == [1, 3, 5, 7, 10, 11]
    for _, row in t3.iterrows():
        k, fastest = int(row["actuators"]), row["oracle_config"]
        assert fastest == max((c for c in v if c.count("X") == k), key=lambda c: v[c])
        worst, _ = worst_and_mean(v, fastest)
        assert row["oracle_worst_failure_mps"] == pytest.approx(worst, rel=1e-8)
        j = int(row["oracle_worst_segment"])  # 1-based: that actuator's failure is the worst
        assert fastest[j - 1] == "X" and v[fastest[: j - 1] + "." + fastest[j:]] == pytest.approx(worst, rel=1e-8)
        if v[fastest] > 0:
            assert row["oracle_failure_loss"] == pytest.approx(1 - worst / v[fastest], rel=1e-8)
        else:  # a loss of a speed it does not have is undefined
            assert pd.isna(row["oracle_failure_loss"])
        if k == 1:  # no design survives its one actuator's failure
            assert pd.isna(row["tolerant_config"]) and pd.isna(row["tolerant_worst_failure_mps"])
            continue
        designs = [c for c in v if c.count("X") == k]
        tolerant = max(designs, key=lambda c: (worst_and_mean(v, c)[0], -full.row(c)))
        assert row["tolerant_config"] == tolerant and row["tolerant_velocity_mps"] == pytest.approx(v[tolerant])
        assert (row["tolerant_worst_failure_mps"], row["tolerant_mean_failure_mps"]) == pytest.approx(
            worst_and_mean(v, tolerant), rel=1e-8
        )
        assert row["tolerant_worst_failure_mps"] >= row["oracle_worst_failure_mps"]  # the best worst case
    md = (tmp_path / "rep" / "table3.md").read_text()
    five = t3[t3["actuators"] == 5].iloc[0]
    assert "most fault-tolerant" in md and f"`{five['tolerant_config']}`" in md and "Faults (docs/model.md §10)" in md
