"""The methods comparison of the report: synthetic search and training records with known numbers, read back
from methods.csv; the local optima count on a hand-made table; a report of searches only."""

import math

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf
from settings import SHORT

from wormopt.config.compose import compose
from wormopt.config.resolve import Problem
from wormopt.model.constraint import Constraint
from wormopt.record import record as records
from wormopt.record.curves import SIMULATED_FILE
from wormopt.record.record import Status
from wormopt.report import methods_table
from wormopt.report.build import build_report
from wormopt.report.collect import read_runs
from wormopt.report.local_optima import count_local_optima, local_optima
from wormopt.report.methods_figure import bands
from wormopt.simulator import oracle

N = 4  # four segments: budget 2 has 6 configurations, budget 3 has 4
HEADER = "evaluations,cycles,wall_s,best_velocity_mps,best_config\n"


def _run(root, name, method, budget, seed, final, curve, oracle_v=None, command="search", n=N, extra=()):
    """A done run of ``method`` in ``root/name``: its composed config as Hydra saves it, result.json through the
    record module, and ``curve`` [(evaluations, wall_s, best velocity, best config)] as anytime.csv."""
    run_dir = root / name
    cfg = compose([*SHORT, f"dynamics.n_segments={n}", f"budget={budget}", f"method={method}", f"seed={seed}", *extra])
    (run_dir / ".hydra").mkdir(parents=True)
    (run_dir / ".hydra" / "config.yaml").write_text(OmegaConf.to_yaml(cfg))
    record = records.for_run(command, cfg, run_dir, Constraint(n, budget))
    record.status = Status.done
    config, velocity = final
    record.result = {
        "method": method,
        "config": config,
        "velocity_mps": velocity,
        "evaluations": curve[-1][0],
        "cycles": 2 * curve[-1][0],
        "wall_s": curve[-1][1] + 0.5,
        "max_evaluations": 6,
        "stop": "max_evaluations" if curve[-1][0] == 6 else "converged",
        "oracle_config": None if oracle_v is None else "XX" + "." * (n - 2),
        "oracle_velocity_mps": oracle_v,
        "reached_optimum": config == "XX" + "." * (n - 2),
        "timesteps": 64,
    }
    records.write(record)
    rows = "".join(f"{e},{2 * e},{w},{v},{c}\n" for e, w, v, c in curve)
    (run_dir / "anytime.csv").write_text(HEADER + rows)


@pytest.fixture()
def searches(tmp_path):
    """Budget 2 (oracle 0.1 m/s at XX..): ga reaches 1 % in 2 of 3 seeds, random in 3 of 3, one PPO run.
    Budget 3 (no oracle): the best found is 0.2 m/s."""
    root = tmp_path / "runs"
    ga = [
        (("XX..", 0.1), [(1, 0.1, 0.05, "X.X."), (3, 0.3, 0.0995, "X..X"), (5, 0.5, 0.1, "XX..")]),
        (("X..X", 0.0995), [(2, 0.2, 0.08, "X.X."), (4, 0.4, 0.0995, "X..X")]),
        ((".XX.", 0.09), [(1, 0.1, 0.09, ".XX.")]),
    ]
    for seed, (final, curve) in enumerate(ga):
        _run(root, f"ga-{seed}", "ga", 2, seed, final, curve, oracle_v=0.1)
    for seed, (e, w) in enumerate([(2, 0.2), (6, 0.6), (4, 0.4)]):
        _run(
            root,
            f"random-{seed}",
            "random",
            2,
            seed,
            ("XX..", 0.1),
            [(1, 0.05, 0.06, "..XX"), (e, w, 0.1, "XX..")],
            0.1,
        )
    _run(root, "ppo-0", "ppo", 2, 0, ("X..X", 0.0995), [(3, 1.0, 0.07, "X.X."), (6, 2.0, 0.0995, "X..X")], 0.1, "train")
    _run(root, "b3-ga-0", "ga", 3, 0, ("XXX.", 0.2), [(1, 0.1, 0.15, "XX.X"), (2, 0.2, 0.2, "XXX.")])
    _run(root, "b3-ga-1", "ga", 3, 1, ("XX.X", 0.15), [(1, 0.1, 0.15, "XX.X")])
    return root


def test_methods_csv_has_the_medians_fractions_and_not_reached_text(searches, tmp_path):
    out = tmp_path / "report"
    written = methods_table.build(read_runs([searches]), out, methods_table.oracle_local_optima)
    assert [p.name for p in written] == ["methods.csv", "methods.md", "methods.png"]
    table = pd.read_csv(out / "methods.csv", dtype={"evaluations_to_1pct_median": str, "local_optima": "Int64"})
    assert list(table.columns) == methods_table.COLUMNS
    assert list(table["problem"]) == ["N=4 budget=2"] * 3 + ["N=4 budget=3"]
    ga, ppo, rnd, b3 = (table.iloc[i] for i in range(4))
    assert list(table["method"]) == ["ga", "ppo", "random", "ga"]
    assert (ga["truth"], ga["truth_config"], ga["truth_velocity_mps"]) == ("oracle", "XX..", 0.1)
    assert ga["n_runs"] == 3 and ga["n_seeds"] == 3
    assert ga["median_gap"] == pytest.approx(0.005)  # gaps 0, 0.005, 0.1
    assert ga["frac_within_1pct"] == pytest.approx(2 / 3) and ga["frac_at_truth_config"] == pytest.approx(1 / 3)
    assert ga["reached_1pct"] == "2/3"
    assert ga["evaluations_to_1pct_median"] == ga["evaluations_to_1pct_max"] == "n/a (2/3 reached)"
    assert ga["wall_to_1pct_median_s"] == "n/a (2/3 reached)"
    assert ga["median_evaluations"] == 4 and ga["median_cycles"] == 8  # final evaluations 5, 4, 1
    assert ga["stops"] == "converged:3"
    assert float(rnd["evaluations_to_1pct_median"]) == 4 and float(rnd["evaluations_to_1pct_max"]) == 6
    assert float(rnd["wall_to_1pct_median_s"]) == pytest.approx(0.4) and float(rnd["wall_to_1pct_max_s"]) == 0.6
    assert rnd["frac_within_1pct"] == 1 and rnd["frac_at_truth_config"] == 1
    assert rnd["stops"] == "converged:2 max_evaluations:1"
    assert float(ppo["evaluations_to_1pct_median"]) == 6 and ppo["median_gap"] == pytest.approx(0.005)
    # no oracle: the truth is the best any run found, and it says so
    assert (b3["truth"], b3["truth_config"], b3["truth_velocity_mps"]) == ("best_found", "XXX.", 0.2)
    assert b3["median_gap"] == pytest.approx(0.125)  # gaps 0 and 0.25
    assert b3["reached_1pct"] == "1/2" and b3["evaluations_to_1pct_median"] == "n/a (1/2 reached)"
    # the local optima come from the enumerated table of the runs' physics
    for budget, row in ((2, ga), (3, b3)):
        problem = Problem.from_cfg(compose([*SHORT, f"dynamics.n_segments={N}", f"budget={budget}"]))
        table_ = oracle.enumerate_velocities(problem.model, problem.constraint)
        assert row["local_optima"] == count_local_optima(table_.config, table_.velocity_mps) >= 1
    md = (out / "methods.md").read_text()
    assert "## N=4 budget=3" in md and "best configuration any method found (no oracle)" in md
    assert "| ga | 3 | 0.50% | 67% | 33% | n/a (2/3 reached) |" in md
    assert (out / "methods.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_ppo_with_a_simulated_curve_is_read_a_second_time_as_a_search(searches, tmp_path):
    # the PPO run's policy ends at X..X (0.5 % short); it had simulated the optimum XX.. after 4 evaluations
    # (its curve's 9 digits round the optimum up: still a gap of 0, not -0.00 %)
    (searches / "ppo-0" / SIMULATED_FILE).write_text(HEADER + "2,4,0.5,0.0995,X..X\n4,8,0.9,0.1000000001,XX..\n")
    out = tmp_path / "report"
    methods_table.build(read_runs([searches]), out)
    table = pd.read_csv(out / "methods.csv", dtype={"evaluations_to_1pct_median": str})
    two = table[table["problem"] == "N=4 budget=2"].set_index("method")
    assert list(two.index) == ["ga", "ppo", "ppo (best simulated)", "random"]
    policy, found = two.loc["ppo"], two.loc["ppo (best simulated)"]
    assert float(policy["evaluations_to_1pct_median"]) == 6 and policy["frac_at_truth_config"] == 0
    assert float(found["evaluations_to_1pct_median"]) == 2 and float(found["wall_to_1pct_median_s"]) == 0.5
    assert found["median_gap"] == 0 and found["frac_at_truth_config"] == 1 and found["n_runs"] == 1
    assert found["median_evaluations"] == policy["median_evaluations"] == 6  # the same run's cost
    assert "| ppo (best simulated) | 1 | 0.00% | 100% | 100% | 2 / 2 |" in (out / "methods.md").read_text()


def test_a_report_of_searches_only_writes_the_comparison_and_no_tables(searches, tmp_path):
    (searches / "ppo-0" / "result.json").unlink()  # the one training run gone: searches only
    result = build_report([searches], tmp_path / "report")
    assert sorted(p.name for p in result["written"]) == ["methods.csv", "methods.md", "methods.png"]
    assert not (tmp_path / "report" / "table3.csv").exists()


def test_local_optima_on_a_hand_made_table():
    # budget 2 of 4: the swap neighbours of XX.. are X.X., X..X, .XX., .X.X (not ..XX)
    configs = ["XX..", "X.X.", "X..X", ".XX.", ".X.X", "..XX"]
    velocities = [0.5, 0.1, 0.2, 0.3, 0.2, 0.4]  # XX.. the best; ..XX beaten by none of X.X., X..X, .XX., .X.X
    assert list(local_optima(configs, velocities)) == [True, False, False, False, False, True]
    assert count_local_optima(configs, [0.1] * 6) == 6  # a plateau: ties are not faster
    # a masked segment (4): the table lacks its configurations, so no swap leads there
    assert list(local_optima(["XX..", "X.X.", ".XX."], [0.1, 0.3, 0.2])) == [False, True, False]


def test_bands_hold_a_runs_last_answer_and_are_empty_before_its_first():
    grid = np.array([1.0, 2.0, 3.0, 5.0, 10.0])
    curves = [(np.array([2.0, 5.0]), np.array([0.5, 0.0])), (np.array([1.0, 3.0]), np.array([0.2, 0.1]))]
    med, lo, hi = bands(curves, grid)
    assert np.allclose(med, [0.2, 0.35, 0.3, 0.05, 0.05])
    assert np.allclose(lo, [0.2, 0.2, 0.1, 0.0, 0.0]) and np.allclose(hi, [0.2, 0.5, 0.5, 0.1, 0.1])
    assert math.isnan(bands([(np.array([3.0]), np.array([0.1]))], grid)[0][0])


def test_tables_3_and_4_keep_the_study_segment_count_and_list_the_other_runs(searches, tmp_path):
    # a training run of the study's 11 segments beside the 4-segment one: the tables are of N = 11 only
    # (oracle.limit=1: the study's rows it did not run stay empty rather than enumerated, to keep the test short)
    one = ("XX.........", 0.01), [(4, 1.0, 0.01, "XX.........")]
    _run(searches, "ppo-n11", "ppo", 2, 0, *one, 0.01, "train", 11, ["oracle.limit=1"])
    result = build_report([searches], tmp_path / "report", draw=False)
    assert result["runs"] == 1 and list(result["table3"].dropna(subset=["learned_config"])["constraint"]) == [
        "budget=2"
    ]
    left = {e.run_dir.name: e.reason for e in result["excluded"]}
    assert left["ppo-0"].startswith("Tables 3 and 4 are of one segment count (N=11 here)")
    table = pd.read_csv(tmp_path / "report" / "methods.csv")
    assert list(table["problem"]) == ["N=4 budget=2"] * 3 + ["N=4 budget=3", "N=11 budget=2"]  # every N compared
