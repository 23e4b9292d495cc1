"""bench/bench_design.py's bookkeeping: the fixed problem set, the truth, evaluations to 1 %, the ECDF and the
break-even on hand-made rows with known answers, and a resumed run that skips what is done."""

import dataclasses
import importlib.util
import math
import sys
from pathlib import Path

import pytest
from settings import SHORT

BENCH = Path(__file__).resolve().parents[1] / "bench" / "bench_design.py"


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("bench_design", BENCH)
    module = importlib.util.module_from_spec(spec)
    sys.modules["bench_design"] = module
    spec.loader.exec_module(module)
    return module


def row(problem, method, curve, role="run", seed=0, cap=100, config="XX......", velocity=""):
    return {
        "problem": str(problem), "label": f"p{problem}", "overrides": "", "role": role, "method": method,
        "seed": str(seed), "cap": str(cap), "evaluations": "0", "wall_s": "0", "fresh_cache": "0", "stop": "",
        "best_config": config, "best_velocity_mps": velocity or curve.rsplit(":", 1)[-1], "curve": curve,
    }  # fmt: skip


# problem 0: the oracle's optimum 0.1 m/s, a block; problem 1: no oracle, the truth a truth run's 0.2, not a block
ROWS = [
    row(0, "oracle", "", role="oracle", config="XX......", velocity="0.1"),
    row(0, "a", "1:0.05;5:0.0995", seed=0),  # within 1 % after 5
    row(0, "a", "3:0.0992;40:0.1", seed=1),  # after 3
    row(0, "b", "1:0.1", config="XX......"),  # after 1
    row(1, "a", "2:0.1;50:0.199", seed=0, config=".X.X....", velocity="0.199"),  # after 50
    row(1, "a", "7:0.15", seed=1, config=".X..X...", velocity="0.15"),  # never
    row(1, "b", "1:0.18;90:0.1985", config="X.X.....", velocity="0.1985"),  # after 90
    row(1, "anneal", "600:0.2", role="truth", cap=2000, config="X...X...", velocity="0.2"),
]


def test_truth_is_the_oracle_else_the_best_run_and_says_which_and_whether_a_block(bench):
    truth = bench.truths(ROWS)
    assert truth[0] == {"velocity": 0.1, "config": "XX......", "source": "oracle", "block": True, "label": "p0"}
    assert truth[1]["velocity"] == 0.2 and truth[1]["config"] == "X...X..." and not truth[1]["block"]
    assert truth[1]["source"] == "best found (anneal seed 0, cap 2000)"


def test_evaluations_to_one_percent_ecdf_and_percentiles_on_known_rows(bench):
    runs = bench.method_runs(ROWS, bench.truths(ROWS), 100)
    assert runs == {"a": [5.0, 3.0, 50.0, math.inf], "b": [1.0, 90.0]}  # the truth run at cap 2000 is not a run
    assert bench.ecdf(runs["a"], (1, 10, 32, 100)) == [(1, 0, 4), (10, 2, 4), (32, 2, 4), (100, 3, 4)]
    assert bench.ecdf(runs["b"], (1, 10, 100)) == [(1, 1, 2), (10, 1, 2), (100, 2, 2)]
    assert bench.nearest_rank(runs["a"], 0.5) == 5.0 and bench.nearest_rank(runs["a"], 0.9) == math.inf
    assert bench.nearest_rank(runs["b"], 0.5) == 1.0 and bench.nearest_rank(runs["b"], 0.9) == 90.0
    only_block = bench.method_runs(ROWS, bench.truths(ROWS), 100, problems={0})
    assert only_block == {"a": [5.0, 3.0], "b": [1.0]}


def test_break_even_is_the_smallest_p_with_pretraining_plus_p_policy_below_p_classical(bench):
    assert bench.break_even(100, 5, 15) == 11  # 100 + 10 x 5 = 10 x 15 is not below; 100 + 55 < 165
    assert bench.break_even(99, 5, 15) == 10  # 99 + 50 < 150
    assert bench.break_even(100, 15, 15) is None and bench.break_even(100, math.inf, 15) is None
    assert bench.break_even(100, 5, math.inf) == 1


def test_problem_set_poses_every_draw_at_both_gaits_and_refuses_one_met_in_pretraining(bench):
    problems = bench.test_problems(6, [])
    assert [p.waves for p in problems] == [1.0, 2.0] * 3
    for one, two in zip(problems[::2], problems[1::2]):
        assert dataclasses.replace(one, waves=2.0) == two
    assert all(8 <= p.n_segments <= 40 and len(p.masked) <= 3 for p in problems)
    assert bench.test_problems(6, []) == problems  # seeded: the same set every time
    with pytest.raises(AssertionError, match="met in pretraining"):
        bench.test_problems(6, [dataclasses.replace(problems[3], seed=1)])  # the problem's own seed= is not physics


def test_a_validation_stream_shares_no_problem_with_the_benchmark_and_none_with_pretraining(bench):
    benchmark = {bench.content(p) for p in bench.test_problems(bench.MAX_PROBLEMS, [])}
    validation = bench.test_problems(20, [], stream=2027)
    assert len(validation) == 20 and not {bench.content(p) for p in validation} & benchmark
    with pytest.raises(AssertionError, match="met in pretraining"):
        bench.test_problems(20, [dataclasses.replace(validation[5], seed=1)], stream=2027)


RUN = ["--problems", "2", "--seeds", "1", "--cap", "4", "--methods", "policy,block", "--truth-factor", "2"]


@pytest.fixture(scope="module")
def first_run(bench, tmp_path_factory):
    """A tiny benchmark run: its csv, its md, and the arguments that ran it."""
    root = tmp_path_factory.mktemp("design")
    out = root / "design.csv"
    args = [*RUN, "--oracle-limit", "0", "--out", str(out), *SHORT, f"runs_root={root}"]
    assert bench.main(args) == 0
    return out, args


def test_a_rerun_skips_done_rows_and_redoes_a_torn_last_one(bench, first_run, tmp_path, capsys):
    first_out, first_args = first_run
    out = tmp_path / "design.csv"
    out.write_text(first_out.read_text())
    args = [*first_args[: first_args.index("--out")], "--out", str(out), *SHORT, f"runs_root={tmp_path}"]
    first = out.read_text()
    rows = bench.read_rows(out)
    # per problem: policy and block at cap 4, then the truth methods at cap 8
    assert [(r["problem"], r["role"], r["method"], r["cap"]) for r in rows] == [
        (str(i), role, m, str(cap))
        for i in range(2)
        for role, m, cap in [("run", "policy", 4), ("run", "block", 4), ("truth", "anneal", 8), ("truth", "ea-fast", 8)]
    ]
    assert all(int(r["evaluations"]) == int(r["cap"]) for r in rows)
    assert [r["fresh_cache"] for r in rows] == ["1", "1", "0", "0"] * 2  # seed 0 of a method: a fresh cache
    kept = first[: first.rstrip("\n").rfind("\n") + 1]
    out.write_text(kept + "1,N=")  # the last row cut mid-write
    capsys.readouterr()
    assert bench.main(args) == 0
    ran = [line for line in capsys.readouterr().out.splitlines() if " seed 0: " in line]
    assert len(ran) == 1 and " truth ea-fast seed 0: 8 evaluations" in ran[0]  # only the torn row ran again
    again = bench.read_rows(out)
    assert out.read_text().startswith(kept) and [bench.key(r) for r in again] == [bench.key(r) for r in rows]
    md = out.with_suffix(".md").read_text()
    assert "| policy | 2 |" in md and "| block | 2 |" in md and out.with_suffix(".png").stat().st_size > 0


def test_a_report_goes_where_asked_and_leaves_the_csv_and_its_md_as_they_were(bench, first_run, tmp_path):
    out, args = first_run
    csv_before, md_before = out.read_text(), out.with_suffix(".md").read_text()
    elsewhere = tmp_path / "design-cap4.md"
    assert bench.main([*args, "--report-only", "--report", str(elsewhere), "--label", "cap 4"]) == 0
    assert out.read_text() == csv_before and out.with_suffix(".md").read_text() == md_before
    text = elsewhere.read_text()
    assert "**cap 4**" in text and "| policy | 2 |" in text and "(design-cap4.png)" in text
    assert elsewhere.with_suffix(".png").stat().st_size > 0


def test_by_default_the_benchmark_runs_every_method_but_the_validation_sets_and_the_other_policies(bench):
    validation = {"policy-b4", "policy-b16", "policy-b32", "policy-b8-all", "policy-b16-all", "policy-b32-all"}
    validation |= {"policy-b32-no-swap", "policy-reheat2", "policy-sb1", "policy-sb2", "policy-sb4"}
    validation |= {"policy-ordered", "policy-adjacent", "policy-adjacent-sb4", "policy-pattern"}
    validation |= {"policy-adjacent-pattern-sb4", "policy-adjacent-pattern-b4"}
    v1 = {"policy-v1", "policy-v1-no-swap", "policy-v1-no-finetune", "policy-v1-b4", "policy-v1-b8", "policy-v1-b16"}
    shipped_labels = {"policy", "policy-no-swap", "policy-no-finetune", *validation}
    v2 = {"policy-v2" + m.removeprefix("policy") for m in shipped_labels}
    tried = {"policy-ent001", "policy-k9d3", "policy-k15d3", "policy-p1024e001", "policy-p1024s1"}
    now = {f"{m}-adjacent-pattern" for m in tried}  # under the present preset
    now |= {"policy-rbest0-adjacent-pattern", "policy-rbest1-adjacent-pattern"}  # under it only
    assert set(bench.METHODS) - set(bench.DEFAULT_METHODS) == validation | v1 | v2 | tried | now
    for earlier, zip_name in ((v1, "v1.zip"), (v2, "v2.zip")):
        assert all(bench.names_a_policy(m) and zip_name in " ".join(bench.METHODS[m]) for m in earlier)
    for m in v2:  # the shipped policy's label's settings, on v2
        same = "policy" + m.removeprefix("policy-v2")
        assert bench.METHODS[m] == (*bench.METHODS[same][:1], f"method.policy={bench.OTHER_POLICIES['v2']}",
                                    *bench.METHODS[same][1:])  # fmt: skip
    for m in tried:  # the preset's settings of when they were tried (the descent then), another policy
        zip_path = bench.OTHER_POLICIES[m[len("policy-") :]]
        assert bench.METHODS[m] == ("method=policy", f"method.policy={zip_path}", *bench.ORDERED)
        adjacent_pattern = ("method.design.swap_order=adjacent", "method.design.pattern=true")
        assert bench.METHODS[f"{m}-adjacent-pattern"] == (
            "method=policy",
            f"method.policy={zip_path}",
            *adjacent_pattern,
        )
        assert bench.other_record(m[len("policy-") :])["command"].startswith("wormopt pretrain problems=default")
    expected = {"policy", "policy-no-swap", "policy-no-finetune", "block", "ea", "poss", "ng-NGOpt"}
    assert expected <= set(bench.DEFAULT_METHODS)


def test_unknown_method_is_one_line_and_exit_2(bench, tmp_path, capsys):
    assert bench.main(["--methods", "policy,bogus", "--out", str(tmp_path / "d.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bogus" in err and not (tmp_path / "d.csv").exists()
