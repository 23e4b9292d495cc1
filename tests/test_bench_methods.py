"""bench/bench_methods.py --quick end to end: the real sweep and report commands on one tiny problem."""

import importlib.util
import sys
from pathlib import Path

import pandas as pd
from settings import SHORT

from wormopt.config.compose import compose
from wormopt.config.resolve import Problem
from wormopt.report.local_optima import count_local_optima
from wormopt.simulator import oracle

BENCH = Path(__file__).resolve().parents[1] / "bench" / "bench_methods.py"


def _bench():
    spec = importlib.util.spec_from_file_location("bench_methods", BENCH)
    module = importlib.util.module_from_spec(spec)
    sys.modules["bench_methods"] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_quick_benchmark_runs_every_method_for_every_seed_and_reports_them(tmp_path):
    bench = _bench()
    result = bench.main(["--quick", "--out", str(tmp_path / "out")])
    assert result["report_code"] == 0 and all(code == 0 for _, code in result["times"].values())
    table = pd.read_csv(tmp_path / "out" / "report" / "methods.csv", dtype={"truth_config": str})
    methods = ["ppo", "ppo (best simulated)", "ga", "anneal", "greedy", "random", "tpe", "exhaustive"]
    assert sorted(table["method"]) == sorted(methods)  # PPO's runs read twice: its policy, what it simulated
    assert set(table["problem"]) == {"N=8 budget=3"}
    assert (table["n_runs"] == 2).all() and (table["n_seeds"] == 2).all()
    assert (table["max_evaluations"] == 56).all() and (table["truth"] == "oracle").all()  # C(8,3) = 56
    assert (table["median_evaluations"] <= 56).all()
    problem = Problem.from_cfg(compose([*SHORT, "dynamics.n_segments=8", "budget=3"]))
    truth = oracle.enumerate_velocities(problem.model, problem.constraint)
    assert table["truth_config"].iloc[0] == truth.optimum()[0]
    assert table["truth_velocity_mps"].iloc[0] == truth.optimum()[1]
    assert (table["local_optima"] == count_local_optima(truth.config, truth.velocity_mps)).all()
    exhaustive = table[table["method"] == "exhaustive"].iloc[0]
    assert exhaustive["median_evaluations"] == 56 and exhaustive["frac_at_truth_config"] == 1.0
    assert exhaustive["median_gap"] == 0.0 and exhaustive["reached_1pct"] == "2/2"
    md = (tmp_path / "out" / "report" / "methods.md").read_text()
    assert "## Benchmark wall time" in md and "| n8_b3 |" in md
    assert not (tmp_path / "bench").exists()  # --quick writes into --out only
