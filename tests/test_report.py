"""The report: aggregation numbers, Tables 3 and 4 read back, figures, and bad or partial run trees."""

import json
import os
import shutil

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf
from scipy import stats
from typer.testing import CliRunner

from wormopt.cli.main import app
from wormopt.config.compose import compose
from wormopt.report import aggregate
from wormopt.report.build import build_report
from wormopt.report.markdown import percent
from wormopt.training.train import train

TINY = [
    "sim.warmup_cycles=1",
    "sim.measure_cycles=1",
    "env.n_envs=4",
    "env.horizon=4",
    "ppo.n_steps=8",
    "ppo.batch_size=16",
    "ppo.n_epochs=2",
    "ppo.total_timesteps=32",
]
CONSTRAINTS = [["budget=1"], ["budget=3"], ["mask=none"], ["mask=center2"]]


@pytest.fixture(scope="module")
def runs_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    for i, constraint in enumerate(CONSTRAINTS):
        for seed in (0, 1):
            train(compose([*TINY, *constraint, f"seed={seed}"]), root / f"{i}-{seed}", progress=False)
            # the report reads the composed config of a run, as Hydra leaves it
            (root / f"{i}-{seed}" / ".hydra").mkdir()
            (root / f"{i}-{seed}" / ".hydra" / "config.yaml").write_text(
                OmegaConf.to_yaml(compose([*TINY, *constraint, f"seed={seed}"]))
            )
    return root


def test_mode_and_confidence_interval():
    runs = pd.DataFrame(
        {
            "constraint": ["budget=2"] * 3,
            "seed": [0, 1, 2],
            "budget": [2] * 3,
            "masked": [()] * 3,
            "config": ["XX.........", ".X.X.......", "XX........."],
            "velocity_mps": [0.1, 0.2, 0.3],
            "oracle_velocity_mps": [0.4] * 3,
            "oracle_config": [".X.X......."] * 3,
            "reached_optimum": [False, True, False],
        }
    )
    row = aggregate.per_constraint(runs).iloc[0]
    assert row["learned_config"] == "XX........." and row["runs_at_optimum"] == 1 and row["n_seeds"] == 3
    assert row["rl_velocity_mps"] == pytest.approx(0.2)
    assert row["rl_velocity_ci95_mps"] == pytest.approx(stats.t.ppf(0.975, 2) * 0.1 / np.sqrt(3))
    assert row["gap"] == pytest.approx(0.5)


def test_gaps_print_as_percent_without_a_negative_zero():
    assert [percent(g) for g in (0.0163, 0.00068, -1.1e-16, float("nan"))] == ["1.6%", "0.1%", "0.0%", ""]


def test_tables_read_back_to_the_runs(runs_root, tmp_path):
    result = build_report([runs_root], tmp_path / "rep")
    assert result["runs"] == 8 and result["constraints"] == 4
    t3 = pd.read_csv(tmp_path / "rep" / "table3.csv", dtype={"learned_config": str, "oracle_config": str})
    assert list(t3["actuators"]) == [1, 3, 5, 7, 10, 11]  # the study's rows and the budgets run
    runs = [json.loads((runs_root / f"1-{s}" / "result.json").read_text()) for s in (0, 1)]
    row = t3[t3["actuators"] == 3].iloc[0]
    assert row["rl_velocity_mps"] == pytest.approx(np.mean([r["velocity_mps"] for r in runs]))
    assert row["oracle_velocity_mps"] == pytest.approx(runs[0]["oracle_velocity_mps"])
    assert row["study_velocity_mps"] == 0.035 and row["study_pattern"] == "clustered in posterior-central region"
    assert row["rl_minus_study_mps"] == pytest.approx(row["rl_velocity_mps"] - 0.035)
    not_run = t3[t3["actuators"] == 5].iloc[0]
    assert pd.isna(not_run["rl_velocity_mps"]) and not_run["oracle_config"].count("X") == 5  # oracle filled in
    full = t3[t3["actuators"] == 11].iloc[0]
    assert full["constraint"] == "full" and full["n_seeds"] == 2
    t4 = pd.read_csv(tmp_path / "rep" / "table4.csv", dtype={"learned_config": str})
    assert list(t4["preset"]) == ["none", "center2", "center3", "center5"]
    assert t4.loc[1, "masked_segments"] == "6, 7" and t4.loc[1, "learned_config"][5:7] == ".."
    md = (tmp_path / "rep" / "table4.md").read_text()
    assert "| 6, 7 |" in md and "posterior clusters with anterior fill" in md and "not run" in md
    for png in ("velocity_vs_budget.png", "budget_map.png", "training_curves.png"):
        data = (tmp_path / "rep" / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000


def test_report_does_not_depend_on_the_order_runs_finished_in(runs_root, tmp_path):
    build_report([runs_root], tmp_path / "first")
    reordered = tmp_path / "reordered"
    shutil.copytree(runs_root, reordered)
    for i, result in enumerate(sorted(reordered.glob("*/result.json"), reverse=True)):  # reverse finish order
        os.utime(result, (1e9 + i, 1e9 + i))
    build_report([reordered], tmp_path / "second")
    for name in ("table3.csv", "table4.csv", "training_curves.png", "budget_map.png", "velocity_vs_budget.png"):
        assert (tmp_path / "first" / name).read_bytes() == (tmp_path / "second" / name).read_bytes(), name


def test_incomplete_interrupted_and_corrupt_runs_are_listed_not_fatal(runs_root, tmp_path):
    root = tmp_path / "mixed"
    shutil.copytree(runs_root, root)
    (root / "killed" / ".hydra").mkdir(parents=True)
    (root / "corrupt").mkdir()
    (root / "corrupt" / "result.json").write_text("{not json")
    running = json.loads((root / "0-0" / "result.json").read_text())
    (root / "0-0" / "result.json").write_text(json.dumps({**running, "status": "running"}))
    result = build_report([root], tmp_path / "rep")
    reasons = {ex.run_dir.name: ex.reason for ex in result["excluded"]}
    assert reasons["killed"].startswith("incomplete") and reasons["corrupt"] == "corrupt result.json"
    assert reasons["0-0"].startswith("incomplete") and result["runs"] == 7
    out = CliRunner().invoke(app, ["report", str(root), "--out", str(tmp_path / "cli")], prog_name="wormopt")
    assert out.exit_code == 0 and "left out" in out.output and (tmp_path / "cli" / "table3.md").is_file()


def test_missing_or_empty_directory_is_one_line_exit_2(tmp_path):
    for target in (tmp_path / "nope", tmp_path):
        out = CliRunner().invoke(app, ["report", str(target), "--out", str(tmp_path / "o")], prog_name="wormopt")
        assert out.exit_code == 2 and len(out.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()
