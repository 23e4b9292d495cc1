"""The report: aggregation numbers, Tables 3 and 4 read back, figures, and bad or partial run trees."""

import functools
import json
import os
import shutil

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf
from scipy import stats
from settings import ONE_UPDATE, SHORT
from typer.testing import CliRunner

from wormopt.cli.main import app
from wormopt.config.compose import compose
from wormopt.model.constraint import Constraint
from wormopt.report import aggregate, grouping
from wormopt.report.build import build_report
from wormopt.report.markdown import percent
from wormopt.runs import train_task

CONSTRAINTS = [["budget=1"], ["budget=3"], ["mask=none"], ["mask=center2"]]


@pytest.fixture(scope="module")
def runs_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    for i, constraint in enumerate(CONSTRAINTS):
        for seed in (0, 1):
            cfg = compose([*ONE_UPDATE, *constraint, f"seed={seed}"])
            composed = OmegaConf.to_yaml(cfg)  # as composed, before the run
            train_task.run(cfg, root / f"{i}-{seed}", progress=False)
            # the report reads the composed config of a run, as Hydra leaves it
            (root / f"{i}-{seed}" / ".hydra").mkdir()
            (root / f"{i}-{seed}" / ".hydra" / "config.yaml").write_text(composed)
    return root


@pytest.fixture(scope="module")
def report_of_runs(runs_root, tmp_path_factory):
    """The report of ``runs_root`` (its result and directory), built once for the tests that read it as is."""
    out = tmp_path_factory.mktemp("report") / "rep"
    return build_report([runs_root], out), out


def test_mode_confidence_interval_and_both_optimum_counts():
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
            "reached_optimum": [True, True, False],  # the first within 1 % with another configuration
        }
    )
    row = aggregate.per_constraint(runs).iloc[0]
    assert row["learned_config"] == "XX........." and row["n_seeds"] == 3
    assert (row["runs_at_optimum"], row["runs_within_1pct"]) == (1, 2)  # same configuration; within 1 %
    assert row["rl_velocity_mps"] == pytest.approx(0.2)
    assert row["rl_velocity_ci95_mps"] == pytest.approx(stats.t.ppf(0.975, 2) * 0.1 / np.sqrt(3))
    assert row["gap"] == pytest.approx(0.5)


def test_gaps_print_as_percent_without_a_negative_zero():
    assert [percent(g) for g in (0.0163, 0.00068, -1.1e-16, float("nan"))] == ["1.6%", "0.1%", "0.0%", ""]


def test_tables_read_back_to_the_runs(runs_root, report_of_runs):
    result, rep = report_of_runs
    assert result["runs"] == 8 and result["constraints"] == 4
    t3 = pd.read_csv(rep / "table3.csv", dtype={"learned_config": str, "oracle_config": str, "cheapest_config": str})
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
    t4 = pd.read_csv(rep / "table4.csv", dtype={"learned_config": str})
    assert list(t4["preset"]) == ["none", "center2", "center3", "center5"]
    assert t4.loc[1, "masked_segments"] == "6, 7" and t4.loc[1, "learned_config"][5:7] == ".."
    md = (rep / "table4.md").read_text()
    assert "| 6, 7 |" in md and "posterior clusters with anterior fill" in md and "not run" in md
    for png in ("velocity_vs_budget.png", "budget_map.png", "training_curves.png", "kymographs.png"):
        data = (rep / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    assert result["written"][-1].name == "kymographs.png"  # the gaits of Table 3's best configurations
    # the speed-energy front of every row's constraint, and Table 3's fastest beside its cheapest per metre
    front = pd.read_csv(rep / "pareto.csv", dtype={"config": str})
    assert {"full", "budget=1", "budget=3", "budget=5", "mask=6,7"} <= set(front["constraint"])
    assert (front["config"].str.count("X") == front["n_active"]).all()
    three = t3[t3["actuators"] == 3].iloc[0]
    assert (
        three["cheapest_config"].count("X") == 3
        and three["cheapest_cost_of_transport"] <= (three["oracle_cost_of_transport"])
    )
    assert (rep / "pareto.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_report_does_not_depend_on_the_order_runs_finished_in(runs_root, report_of_runs, tmp_path):
    _, first = report_of_runs  # the runs as they finished
    reordered = tmp_path / "reordered"
    shutil.copytree(runs_root, reordered)
    for i, result in enumerate(sorted(reordered.glob("*/result.json"), reverse=True)):  # reverse finish order
        os.utime(result, (1e9 + i, 1e9 + i))
    build_report([reordered], tmp_path / "second")
    for name in (
        "table3.csv",
        "table4.csv",
        "training_curves.png",
        "budget_map.png",
        "velocity_vs_budget.png",
        "kymographs.png",
    ):
        assert (first / name).read_bytes() == (tmp_path / "second" / name).read_bytes(), name


def test_no_figures_writes_the_same_tables_and_no_png(runs_root, report_of_runs, tmp_path):
    result, with_figures = report_of_runs
    out = CliRunner().invoke(
        app, ["report", str(runs_root), "--out", str(tmp_path / "tables"), "--no-figures"], prog_name="wormopt"
    )
    assert out.exit_code == 0, out.output
    tables = sorted(p.name for p in (tmp_path / "tables").iterdir())
    drawn = sorted(p.name for p in result["written"])
    figures = ["budget_map.png", "kymographs.png", "methods.png", "pareto.png", "training_curves.png"]
    assert [name for name in drawn if name.endswith(".png")] == [*figures, "velocity_vs_budget.png"]  # all six
    assert tables == [name for name in drawn if not name.endswith(".png")]
    for name in tables:  # every table, byte for byte as the report with figures wrote it
        assert (tmp_path / "tables" / name).read_bytes() == (with_figures / name).read_bytes(), name


def test_incomplete_interrupted_and_corrupt_runs_are_listed_not_fatal(runs_root, tmp_path):
    root = tmp_path / "mixed"
    shutil.copytree(runs_root, root)
    (root / "killed" / ".hydra").mkdir(parents=True)
    (root / "corrupt").mkdir()
    (root / "corrupt" / "result.json").write_text("{not json")
    running = json.loads((root / "0-0" / "result.json").read_text())
    (root / "0-0" / "result.json").write_text(json.dumps({**running, "status": "running"}))
    result = build_report([root], tmp_path / "rep", draw=False)
    reasons = {ex.run_dir.name: ex.reason for ex in result["excluded"]}
    assert reasons["killed"].startswith("incomplete") and reasons["corrupt"] == "corrupt result.json"
    assert reasons["0-0"].startswith("dead: killed while running") and result["runs"] == 7  # no live owner
    out = CliRunner().invoke(
        app, ["report", str(root), "--out", str(tmp_path / "cli"), "--no-figures"], prog_name="wormopt"
    )
    assert out.exit_code == 0 and "left out" in out.output and (tmp_path / "cli" / "table3.md").is_file()


def test_missing_or_empty_directory_is_one_line_exit_2(tmp_path):
    for target in (tmp_path / "nope", tmp_path):
        out = CliRunner().invoke(app, ["report", str(target), "--out", str(tmp_path / "o")], prog_name="wormopt")
        assert out.exit_code == 2 and len(out.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()
    (tmp_path / "runs").mkdir()
    write_run(tmp_path / "runs", "b1", ["budget=1"])
    (tmp_path / "file").write_text("")
    out = CliRunner().invoke(app, ["report", str(tmp_path / "runs"), "--out", str(tmp_path / "file")])
    assert out.exit_code == 2 and out.stderr.strip().splitlines() == [
        f"wormopt: error: --out {tmp_path / 'file'}: is a file; the report needs a directory"
    ]


# Synthetic runs: the result.json and .hydra/config.yaml a training run leaves, with chosen numbers.


@functools.cache
def _composed(overrides: tuple[str, ...]):
    """The config of ``overrides`` with the short simulation, composed once per module (only ever read)."""
    return compose([*SHORT, *overrides])


def write_run(root, name, overrides=(), **result):
    """A finished training run directory under ``root``: ``overrides`` compose its config (with the
    short simulation), ``result`` replaces result.json fields. Returns the directory."""
    cfg = _composed(tuple(overrides))
    run_dir = root / name
    (run_dir / ".hydra").mkdir(parents=True)
    (run_dir / ".hydra" / "config.yaml").write_text(OmegaConf.to_yaml(cfg))
    budget, masked = cfg.budget, sorted(cfg.mask.segments)
    record = {
        "command": "train",
        "status": "done",
        "constraint": Constraint(11, budget, frozenset(masked)).label,
        "seed": cfg.seed,
        "budget": budget,
        "masked": masked,
        "config": "X" * (budget or 11) + "." * (11 - (budget or 11)),
        "velocity_mps": 0.05,
        "oracle_config": "X" * (budget or 11) + "." * (11 - (budget or 11)),
        "oracle_velocity_mps": 0.1,
        "gap": 0.5,
        "reached_optimum": False,
        "timesteps": cfg.ppo.total_timesteps,
        "run_dir": str(run_dir),
        **result,
    }
    (run_dir / "result.json").write_text(json.dumps(record))
    return run_dir


def _csv(path):
    return pd.read_csv(path, dtype={"learned_config": str, "oracle_config": str, "constraint": str})


def test_two_settings_of_one_constraint_are_two_rows_with_the_differing_key_as_a_column(tmp_path):
    root = tmp_path / "runs"
    for seed, v in ((0, 0.06), (1, 0.04)):
        write_run(root, f"long-{seed}", ["budget=5", f"seed={seed}"], velocity_mps=v)
        write_run(root, f"short-{seed}", ["budget=5", f"seed={seed}", "ppo.total_timesteps=30000"], velocity_mps=v / 2)
    result = build_report([root], tmp_path / "rep")
    assert result["setting_keys"] == ["ppo.total_timesteps"] and result["groups"] == 2 and result["runs"] == 4
    t3 = _csv(tmp_path / "rep" / "table3.csv")
    assert list(t3.columns[:3]) == ["actuators", "constraint", "ppo.total_timesteps"]
    five = t3[t3["actuators"] == 5]
    assert list(five["ppo.total_timesteps"]) == [30000, 40000]  # numeric order
    assert list(five["rl_velocity_mps"]) == pytest.approx([0.025, 0.05]) and list(five["n_runs"]) == [2, 2]
    # the study's other rows appear once each, without a setting, with the oracle of their budget
    others = t3[t3["actuators"] != 5]
    assert list(others["actuators"]) == [1, 3, 7, 10, 11] and others["ppo.total_timesteps"].isna().all()
    assert [c.count("X") for c in others["oracle_config"]] == [1, 3, 7, 10, 11]
    md = (tmp_path / "rep" / "table3.md").read_text()
    assert "| actuators | ppo.total_timesteps | learned (RL) |" in md
    assert "| 5 | 30000 | `XXXXX......` |" in md and "| 5 | 40000 | `XXXXX......` |" in md
    for png in ("velocity_vs_budget.png", "budget_map.png", "training_curves.png"):
        assert (tmp_path / "rep" / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_budget_11_run_beside_full_actuation_is_two_rows_told_apart_by_constraint(tmp_path):
    root = tmp_path / "runs"
    write_run(root, "b11", ["budget=11"], velocity_mps=0.12, oracle_velocity_mps=0.12, gap=0.0)
    write_run(root, "full", [], velocity_mps=0.1, oracle_velocity_mps=0.12, gap=1 / 6)
    result = build_report([root], tmp_path / "rep", draw=False)
    assert result["setting_keys"] == [] and result["groups"] == 2
    t3 = _csv(tmp_path / "rep" / "table3.csv")
    eleven = t3[t3["actuators"] == 11]
    assert list(eleven["constraint"]) == ["budget=11", "full"]
    assert list(eleven["rl_velocity_mps"]) == pytest.approx([0.12, 0.1])
    assert list(t3["actuators"]) == [1, 3, 5, 7, 10, 11, 11]
    md = (tmp_path / "rep" / "table3.md").read_text()
    assert "| actuators | constraint | learned (RL) |" in md and "| 11 | budget=11 |" in md and "| 11 | full |" in md
    t4 = _csv(tmp_path / "rep" / "table4.csv")  # a budget is no mask: only full actuation is in Table 4
    assert list(t4["constraint"]) == ["full", "mask=6,7", "mask=5,6,7", "mask=4,5,6,7,8"]
    assert t4.loc[0, "rl_velocity_mps"] == pytest.approx(0.1) and t4["rl_velocity_mps"].iloc[1:].isna().all()


def test_a_seed_run_twice_is_kept_and_counted_as_a_run(tmp_path):
    root = tmp_path / "runs"
    write_run(root, "a", ["budget=3", "seed=0"], velocity_mps=0.03, reached_optimum=True)
    write_run(root, "b", ["budget=3", "seed=0"], velocity_mps=0.01)  # e.g. a forced re-run
    write_run(root, "c", ["budget=3", "seed=1"], velocity_mps=0.02, reached_optimum=True)
    result = build_report([root], tmp_path / "rep", draw=False)
    assert result["runs"] == 3 and result["seeds"] == 2 and result["groups"] == 1
    row = _csv(tmp_path / "rep" / "table3.csv").set_index("actuators").loc[3]
    assert (row["n_runs"], row["n_seeds"], row["runs_at_optimum"], row["runs_within_1pct"]) == (3, 2, 3, 2)
    assert row["rl_velocity_mps"] == pytest.approx(0.02)  # the mean over runs
    assert row["rl_velocity_ci95_mps"] == pytest.approx(stats.t.ppf(0.975, 2) * 0.01 / np.sqrt(3))
    assert "| 3/3 runs, 2 seeds | 2/3 runs, 2 seeds |" in (tmp_path / "rep" / "table3.md").read_text()


def test_runs_that_differ_only_in_env_keys_are_not_merged(tmp_path):
    root = tmp_path / "runs"
    write_run(root, "default", ["mask=center2"], velocity_mps=0.06)
    write_run(root, "fewer-starts", ["mask=center2", "env.exploring_starts=0.5"], velocity_mps=0.02)
    result = build_report([root], tmp_path / "rep", draw=False)
    assert result["setting_keys"] == ["env.exploring_starts"]
    t4 = _csv(tmp_path / "rep" / "table4.csv")
    two = t4[t4["masked_segments"] == "6, 7"]
    assert list(two["env.exploring_starts"]) == [0.5, 0.8] and list(two["rl_velocity_mps"]) == pytest.approx(
        [0.02, 0.06]
    )
    assert list(t4["preset"]) == ["none", "center2", "center2", "center3", "center5"]


def test_default_out_is_beside_the_runs_and_is_not_read_back_as_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    root = tmp_path / "runs"
    write_run(root, "b1", ["budget=1"])
    for _ in range(2):  # the second report walks over the first one's folder
        out = CliRunner().invoke(app, ["report"], prog_name="wormopt")
        assert out.exit_code == 0, out.output
        assert "1 runs, 1 constraints" in out.output and "left out" not in out.output
    assert (root / "report" / "table3.md").is_file() and not (tmp_path / "reports").exists()


def test_a_skipped_sweep_job_counts_the_run_it_points_to_once(tmp_path):
    earlier = write_run(tmp_path / "elsewhere", "b1", ["budget=1"], velocity_mps=0.01)
    sweep = tmp_path / "sweep"
    write_run(sweep, "0", ["budget=3"])
    (sweep / "1").mkdir()
    marker = {"command": "sweep-job", "status": "skipped", "existing_run": str(earlier)}
    (sweep / "1" / "result.json").write_text(json.dumps(marker))
    (sweep / "2").mkdir()
    (sweep / "2" / "result.json").write_text(json.dumps({**marker, "existing_run": str(sweep / "0")}))
    result = build_report([sweep], tmp_path / "rep", draw=False)
    assert result["runs"] == 2 and result["excluded"] == []  # budget 1 from elsewhere, budget 3 once
    t3 = _csv(tmp_path / "rep" / "table3.csv").set_index("actuators")
    assert t3.loc[1, "rl_velocity_mps"] == pytest.approx(0.01) and t3.loc[3, "n_runs"] == 1
    shutil.rmtree(earlier)  # the run a job skipped for is gone: the job is listed, not counted
    result = build_report([sweep], tmp_path / "rep", draw=False)
    assert result["runs"] == 1 and [(e.run_dir.name, e.reason) for e in result["excluded"]] == [
        ("1", f"sweep job skipped: {earlier} is gone")
    ]


def test_grouped_report_does_not_depend_on_directory_names(tmp_path):
    """The same runs under other job numbers (another sweep order) give the same bytes."""
    runs = [
        (["budget=3", "seed=0"], 0.03),
        (["budget=3", "seed=1", "env.exploring_starts=0.5"], 0.02),
        (["budget=3", "seed=0", "env.exploring_starts=0.5"], 0.01),
        (["seed=0"], 0.1),
    ]
    for name, order in (("first", runs), ("second", runs[::-1])):
        for job, (overrides, v) in enumerate(order):
            write_run(tmp_path / name, str(job), overrides, velocity_mps=v)
        build_report([tmp_path / name], tmp_path / f"{name}-report")
    for file in ("table3.csv", "table3.md", "table4.csv", "velocity_vs_budget.png", "budget_map.png"):
        assert (tmp_path / "first-report" / file).read_bytes() == (tmp_path / "second-report" / file).read_bytes()
    t3 = _csv(tmp_path / "first-report" / "table3.csv").set_index(["actuators", "env.exploring_starts"])
    assert t3.loc[(3, 0.5), "rl_velocity_mps"] == pytest.approx(0.015) and t3.loc[(3, 0.8), "n_runs"] == 1


def test_runs_with_different_physics_leave_rows_not_run_without_an_oracle(tmp_path):
    root = tmp_path / "runs"
    write_run(root, "soft", ["budget=3", "dynamics.k=150"], oracle_velocity_mps=0.02)
    write_run(root, "stiff", ["budget=3"], oracle_velocity_mps=0.03)
    result = build_report([root], tmp_path / "rep")
    assert result["setting_keys"] == ["dynamics.k"]
    t3 = _csv(tmp_path / "rep" / "table3.csv")
    three = t3[t3["actuators"] == 3]
    assert list(three["dynamics.k"]) == [150.0, 205.0] and list(three["oracle_velocity_mps"]) == [0.02, 0.03]
    # which physics would the oracle of a budget no run covered use? neither: it stays empty
    assert t3[t3["actuators"] != 3]["oracle_velocity_mps"].isna().all()
    assert (tmp_path / "rep" / "velocity_vs_budget.png").read_bytes()[:4] == b"\x89PNG"


def test_a_setting_leaves_out_where_and_how_to_run_the_constraint_and_the_seed():
    cfg = OmegaConf.to_container(compose(["budget=3", "mask=center2", "seed=4", "sim.threads=1"]))
    setting = grouping.setting_of({**cfg, "hydra": {"run": {"dir": "x"}}})
    for key in ("resume", "force", "sim.threads", "ppo.torch_threads", "sim.trajectory_hz", "budget", "seed"):
        assert key not in setting, key
    assert not any(k.startswith(("hydra", "mask")) for k in setting)
    assert setting["ppo.total_timesteps"] == 40000 and setting["env.exploring_starts"] == 0.8
    assert (
        setting["dynamics.k"] == 205.0 and setting["sim.measure_cycles"] == 4 and setting["ppo.shared_layers"] == (64,)
    )
    # a key one setting lacks (an older config) differs; 30000 and 30000.0 do not
    assert grouping.differing_keys([{"a": 1, "b": 30000}, {"b": 30000.0}, {"a": 1, "b": 30000}]) == ["a"]
    assert [
        grouping.matches(v, t) for v, t in ((30000, "30000"), (0.5, "0.50"), ((6, 7), "[6,7]"), (None, "null"))
    ] == [True] * 4
    assert [grouping.matches(v, t) for v, t in ((1, "true"), ("5", "6"), ((6, 7), "[6]"))] == [False] * 3


def test_runs_that_differ_only_in_threads_are_one_group(tmp_path):
    root = tmp_path / "runs"
    write_run(root, "direct", ["budget=3", "seed=0"], velocity_mps=0.03)
    write_run(root, "sweep-job", ["budget=3", "seed=1", "sim.threads=1", "ppo.torch_threads=1"], velocity_mps=0.01)
    result = build_report([root], tmp_path / "rep", draw=False)
    assert result["setting_keys"] == [] and result["groups"] == 1
    row = _csv(tmp_path / "rep" / "table3.csv").set_index("actuators").loc[3]
    assert (row["n_runs"], row["n_seeds"]) == (2, 2) and row["rl_velocity_mps"] == pytest.approx(0.02)


def test_tables_carry_the_study_check_and_the_best_calibration(tmp_path):
    root = tmp_path / "runs"
    write_run(root, "b5", ["budget=5"], oracle_velocity_mps=0.0663)
    write_run(root, "c5", ["mask=center5"], oracle_velocity_mps=0.0193)
    for name, loss, v5 in (("cal-worse", 1.5, 0.05), ("cal-best", 1.1, 0.0689)):
        rows = [
            {
                "constraint": "budget=5",
                "target_velocity_mps": 0.068,
                "model_velocity_mps": v5,
                "rel_error": (v5 - 0.068) / 0.068,
            },
            {
                "constraint": "mask=4,5,6,7,8",
                "target_velocity_mps": 0.070,
                "model_velocity_mps": 0.032,
                "rel_error": (0.032 - 0.070) / 0.070,
            },
        ]
        (root / name).mkdir(parents=True)
        (root / name / "result.json").write_text(
            json.dumps(
                {
                    "command": "calibrate",
                    "status": "done",
                    "run_dir": str(root / name),
                    "target": "study",
                    "loss": loss,
                    "start_loss": 1.8,
                    "rows": rows,
                    "overrides": ["gait.f=0.54"],
                }
            )
        )
    build_report([root], tmp_path / "rep", draw=False)
    t3 = _csv(tmp_path / "rep" / "table3.csv").set_index("actuators")
    assert t3.loc[5, "study_check"] == "strains pattern-words (strict reading)"
    assert t3.loc[3, "study_check"] == "consistent with the other rows"
    assert t3.loc[5, "model_rel_error"] == pytest.approx((0.0663 - 0.068) / 0.068)
    assert t3.loc[5, "calibrated_velocity_mps"] == 0.0689  # the lower-loss calibration
    t4 = _csv(tmp_path / "rep" / "table4.csv").set_index("masked_segments")
    assert t4.loc["4, 5, 6, 7, 8", "study_check"] == "breaks mask-pattern"
    assert t4.loc["4, 5, 6, 7, 8", "calibrated_rel_error"] == pytest.approx((0.032 - 0.070) / 0.070)
    md = (tmp_path / "rep" / "study_check.md").read_text()
    assert "| mask=4,5,6,7,8 | 0.070 | breaks mask-pattern |" in md and "fitted `gait.f=0.54`" in md
    assert "loss 1.1 (default model 1.8)" in md and "cal-best" in md
    assert "| 0.0689 (+1.3%) | strains pattern-words (strict reading) |" in (tmp_path / "rep" / "table3.md").read_text()


def test_one_policy_for_every_budget_fills_table3_in_a_group_of_its_own(tmp_path):
    root = tmp_path / "runs"
    write_run(root, "single", ["budget=3"], config="XXX........", velocity_mps=0.03, oracle_config="XXX........")
    per_budget = [
        {
            "budget": k,
            "config": "X" * k + "." * (11 - k),
            "velocity_mps": v,
            "oracle_config": "X" * k + "." * (11 - k),
            "oracle_velocity_mps": v,
            "gap": 0.0,
            "gap_mps": 0.0,
            "reached_optimum": True,
            "timesteps_to_optimum": 32,
        }
        for k, v in ((2, 0.016), (3, 0.031))
    ]
    multi = write_run(root, "multi", ["env.budgets=[2,3]"], per_budget=per_budget)
    record = json.loads((multi / "result.json").read_text())
    for key in ("config", "velocity_mps", "oracle_config", "oracle_velocity_mps", "gap", "reached_optimum"):
        record.pop(key)  # a multi-budget run has no single answer, only its per-budget rows
    (multi / "result.json").write_text(json.dumps({**record, "constraint": "full", "budget": None}))
    result = build_report([root], tmp_path / "rep", draw=False)
    assert result["runs"] == 3 and result["setting_keys"] == ["env.budgets"]
    t3 = _csv(tmp_path / "rep" / "table3.csv")
    from_multi = t3[t3["env.budgets"] == "[2,3]"].set_index("actuators")
    assert list(from_multi.index) == [2, 3] and list(from_multi["rl_velocity_mps"]) == [0.016, 0.031]
    assert list(from_multi["constraint"]) == ["budget=2", "budget=3"]
    single = t3[(t3["actuators"] == 3) & (t3["env.budgets"] == "[]")]
    assert list(single["rl_velocity_mps"]) == [0.03]


def test_a_key_newer_than_some_runs_differs_only_where_the_others_left_its_default():
    from wormopt.report.grouping import defaults, differing_keys

    assert defaults()["reward.objective"] == "study" and defaults()["ppo.policy"] == "mlp"
    assert differing_keys([{"reward.objective": "study", "ppo.policy": "mlp"}, {}]) == []
    assert differing_keys([{"reward.objective": "cost_of_transport"}, {}]) == ["reward.objective"]
    assert differing_keys([{"not.a.schema.key": 1}, {}]) == ["not.a.schema.key"]  # no default: missing differs
