"""wormopt codesign: each method's bill, its design against the oracle at that gait, the outputs read back, recovery,
and bad input."""

import csv
import json

import numpy as np
import pytest
import yaml
from settings import SHORT
from typer.testing import CliRunner

from wormopt.calibrate.parameters import model_at
from wormopt.cli.main import app
from wormopt.codesign.designer import Point
from wormopt.codesign.outcome import at_bound, codesign, recovered
from wormopt.config.compose import compose
from wormopt.config.resolve import Problem
from wormopt.model import configuration
from wormopt.model.objective import Objective
from wormopt.model.params import WormModel
from wormopt.runs.parts import codesign_job
from wormopt.simulator import oracle
from wormopt.simulator.engine import Simulator

SMALL = [
    *SHORT,
    "dynamics.n_segments=5",
    "budget=2",
    "reward=speed",
    "codesign.polish=0",
]  # C(5, 2) = 10 placements a gait


@pytest.fixture(autouse=True)
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the oracle store goes under the test's runs/


def run(tmp_path, *overrides):
    cfg = compose([*SMALL, *overrides])
    out = codesign(codesign_job(cfg), tmp_path)
    return cfg, out, list(csv.DictReader(open(tmp_path / "points.csv")))


def test_nested_charges_every_placement_of_every_gait_and_picks_the_oracles_best_at_its_design(tmp_path):
    cfg, out, points = run(tmp_path, "codesign.free=[gait.dphi]", "codesign.gaits=4")
    # the start, a scan of 3 (one key: no CMA-ES), then Brent's search with the rest
    assert out["method"] == "nested" and out["points"] == len(points) >= 4
    assert [float(p["gait.dphi"]) for p in points[:4]] == pytest.approx([2 * np.pi / 5, 0.05, 3.1416, 6.2332])
    assert out["evaluations"] == len(points) * 10 and out["cycles"] == out["evaluations"] * 2
    assert [int(p["evaluations"]) for p in points] == [10 * (i + 1) for i in range(len(points))]
    best = max(points, key=lambda p: float(p["score"]))
    assert out["design"] == {"gait.dphi": float(best["gait.dphi"])} and out["config"] == best["config"]
    model = model_at(WormModel.from_cfg(cfg), out["design"])
    table = oracle.enumerate_velocities(model, Problem.from_cfg(cfg).constraint)
    assert table.optimum() == (out["config"], out["velocity_mps"]) and out["score"] == out["velocity_mps"]
    # the fixed gait's optimum (docs/model.md §3's dphi = 2 pi / N) and the gain over it
    fixed = oracle.enumerate_velocities(WormModel.from_cfg(cfg), Problem.from_cfg(cfg).constraint)
    assert (out["fixed_config"], out["fixed_velocity_mps"]) == fixed.optimum()
    assert out["gain_mps"] == pytest.approx(out["velocity_mps"] - out["fixed_velocity_mps"], abs=1e-15)
    assert out["gain"] == pytest.approx(out["gain_score"] / abs(out["fixed_score"]))


@pytest.mark.parametrize("free", ["[gait.dphi]", "[gait.dphi,gait.a]"])  # Brent's search, CMA-ES
def test_the_polish_tunes_each_candidate_placements_gait_a_pair_a_point_and_ends_on_the_oracles_best_there(
    tmp_path, free
):
    base = [f"codesign.free={free}", "codesign.gaits=4", "codesign.scan=2"]
    _, plain, tables = run(tmp_path / "plain", *base)  # the search alone (codesign.polish=0)
    cfg, out, points = run(tmp_path / "polished", *base, "codesign.polish=8", "codesign.candidates=3")
    assert points[: len(tables)] == tables  # the same search first, then the polish
    bill = [int(p["evaluations"]) for p in points]
    steps = [b - a for a, b in zip(bill[len(tables) - 1 :], bill[len(tables) :])]
    assert set(steps) <= {0, 1, 10}  # a pair, the whole table that checks a polished gait, or a point asked again
    pairs = [p["config"] for p, step in zip(points[len(tables) :], steps) if step == 1]  # simulated pairs
    # the candidates: the best table's placement, then the other tables' best by score, then its runners-up
    keys = [k for k in tables[0] if k.startswith("gait.")]
    best = max(tables, key=lambda p: float(p["score"]))
    others = [p["config"] for p in sorted(tables, key=lambda p: -float(p["score"])) if p is not best]
    table = oracle.enumerate_velocities(
        model_at(WormModel.from_cfg(cfg), {k: float(best[k]) for k in keys}), Problem.from_cfg(cfg).constraint
    )
    expected = list(dict.fromkeys([best["config"], *others, *table.ranked(Objective(name="speed"), top=3)[1:]]))[:3]
    assert list(dict.fromkeys(pairs))[:3] == expected
    assert all(1 <= pairs.count(c) <= 12 for c in expected)  # codesign.polish, and CMA-ES's last generation of 6
    assert out["score"] >= plain["score"] and out["evaluations"] == bill[-1] == plain["evaluations"] + sum(steps)
    there = oracle.enumerate_velocities(
        model_at(WormModel.from_cfg(cfg), out["design"]), Problem.from_cfg(cfg).constraint
    )
    assert there.optimum() == (out["config"], out["velocity_mps"])  # the checking table agrees with the answer


def test_design_yaml_holds_the_placement_and_gait_as_config_and_as_overrides(tmp_path):
    cfg, out, _ = run(tmp_path, "codesign.free=[gait.dphi,gait.f]", "codesign.gaits=6")
    text = (tmp_path / "design.yaml").read_text()
    lines = text.splitlines()
    assert lines[0] == "# @package _global_" and lines[2].startswith("# as overrides: ")
    overrides = lines[2][len("# as overrides: ") :].split()
    assert overrides == [f"config={out['config']}", *(f"{k}={v!r}" for k, v in out["design"].items())]
    assert yaml.safe_load(text) == {"config": out["config"], "gait": {k[5:]: v for k, v in out["design"].items()}}
    again = compose([*SMALL, *overrides])  # the design, composed from its own overrides, simulates to its velocity
    steady = Simulator(Problem.from_cfg(again).model).steady_state(configuration.parse(again.config, 5)[None])
    assert float(steady.velocity[0]) == out["velocity_mps"]


def test_joint_charges_one_pair_a_distinct_trial_and_fixed_is_the_fixed_gaits_optimum(tmp_path):
    _, out, points = run(tmp_path, "codesign.method=joint", "codesign.trials=12", "codesign.free=[gait.f]")
    pairs = {(p["config"], p["gait.f"]) for p in points}
    assert out["points"] == 12 and out["evaluations"] == len(pairs) and out["cycles"] == 2 * len(pairs)
    assert all(p["config"].count("X") == 2 for p in points)  # the budget holds
    _, fixed, _ = run(tmp_path, "codesign.method=fixed", "codesign.free=[gait.f]")
    assert fixed["evaluations"] == 10 and fixed["design"] == {"gait.f": 1.335}  # docs/model.md §3's f
    assert (fixed["config"], fixed["score"], fixed["gain_score"]) == (fixed["fixed_config"], fixed["fixed_score"], 0)


def test_the_same_seed_gives_the_same_design_and_another_seed_another_path(tmp_path):
    nested = ["codesign.free=[gait.dphi,gait.a]", "codesign.gaits=8", "codesign.scan=2"]
    a = run(tmp_path / "a", *nested)[1]
    b = run(tmp_path / "b", *nested)[1]
    c = run(tmp_path / "c", *nested, "seed=3")[1]
    assert {k: v for k, v in a.items() if k != "wall_s"} == {k: v for k, v in b.items() if k != "wall_s"}
    points = [(tmp_path / d / "points.csv").read_text() for d in "abc"]
    assert points[0] == points[1] != points[2]
    assert c["evaluations"] == a["evaluations"] == 9 * 10  # the start, a scan of 2, then one generation of 6


def test_recovery_retunes_the_gait_of_a_placement_with_a_failed_actuator(tmp_path):
    place = ["budget=null", "codesign.placement=XXX..", "codesign.failed=2", "codesign.free=[gait.f]"]
    cfg, out, points = run(tmp_path, *place, "codesign.gaits=4")
    assert out["evaluations"] == len(points) and all(p["config"] == "XXX.." for p in points)  # one pair a gait
    assert out["velocity_mps"] >= out["fixed_velocity_mps"]  # the start (the config's own gait) is among them
    model = WormModel.from_cfg(cfg)
    intact = Simulator(model).steady_state(configuration.parse("XXX..", 5)[None]).velocity[0]
    masked = np.array([False, True, False, False, False])  # the failed actuator, as dynamics.masked_as says
    failed = Simulator(model, masked).steady_state(configuration.parse("X.X..", 5)[None]).velocity[0]
    assert (out["intact_velocity_mps"], out["fixed_velocity_mps"]) == (intact, failed)
    retuned = Simulator(model_at(model, out["design"]), masked).steady_state(configuration.parse("X.X..", 5)[None])
    assert out["velocity_mps"] == retuned.velocity[0]
    assert out["recovered"] == pytest.approx((out["velocity_mps"] - failed) / (intact - failed))
    assert recovered(0.1, 0.04, 0.07) == pytest.approx(0.5) and recovered(0.1, 0.1, 0.2) is None


def test_a_free_key_at_an_end_of_its_box_is_reported_at_that_bound():
    space = codesign_job(compose([*SMALL, "codesign.free=[gait.a,gait.f]"])).design.space
    point = Point({"gait.a": 0.6, "gait.f": 0.3 + 1e-9}, "XX...", 0.1, 0.1, 1.0, 0.1, 1, 2)
    assert at_bound(point, space) == {"gait.a": "high", "gait.f": "low"}
    assert at_bound(Point({"gait.a": 0.3, "gait.f": 2.0}, "XX...", 0.1, 0.1, 1.0, 0.1, 1, 2), space) == {}


def test_fault_tolerant_codesign_charges_the_failures_too(tmp_path):
    _, out, _ = run(tmp_path, "reward=fault_tolerant", "codesign.method=fixed", "codesign.free=[gait.f]")
    assert out["objective"] == "fault_tolerant" and out["evaluations"] == 10 + 5  # and the 5 one-actuator ones
    cfg = compose([*SMALL, "reward=fault_tolerant"])
    model = WormModel.from_cfg(cfg)
    table = oracle.enumerate_velocities(model, Problem.from_cfg(cfg).constraint)
    one = oracle.enumerate_velocities(model, Problem.from_cfg(compose([*SMALL, "budget=1"])).constraint)
    scores = {c: min(one.velocity(c[:j] + "." + c[j + 1 :]) for j in range(5) if c[j] == "X") for c in table.config}
    assert out["score"] == max(scores.values()) and scores[out["config"]] == out["score"]


@pytest.mark.parametrize(
    "args, message",
    [
        (["codesign.free=[gait.zeta]"], "codesign.free has unknown key 'gait.zeta'"),
        (["codesign.free=[gait.phase]"], "categorical"),
        (["codesign.bounds.gait.a=[0.1,1.2]"], "codesign.bounds.gait.a=[0.1, 1.2] is not physical"),
        (["codesign.bounds.gait.f=[0,2]"], "codesign.bounds.gait.f=[0, 2] is not physical"),
        (["codesign.bounds.gait.f=[1,1]"], "allowed low < high"),
        (["codesign.bounds.gait.dphi=[0.1,7]"], "not inside (0, 2 pi)"),
        (["codesign.free=[]"], "nothing to design"),
        (["codesign.failed=3"], "needs codesign.placement"),
        (["codesign.placement=XX...", "codesign.failed=4"], "is not an actuator of"),
        (["codesign.placement=XXX.."], "violates the constraint budget=2"),
        (["codesign.method=simplex"], "codesign.method='simplex' is unknown"),
        (["codesign.method=grid", "codesign.grid=[4]"], "codesign.grid=[4]: one integer >= 1 per free key"),
        (["codesign.method=grid", "codesign.grid=[4,0,2]"], "one integer >= 1 per free key"),
        (["codesign.method=grid", "codesign.placement=XX..."], "grid enumerates every placement"),
        (["codesign.method=grid", "oracle.limit=16"], "32 configurations a cell, over oracle.limit=16"),
        (["codesign.scan=-1"], "codesign.scan=-1 is out of range"),
        (["reward=fault_tolerant", "budget=1"], "every design fails to a standstill"),
    ],
)
def test_bad_codesign_input_is_one_line_exit_2_and_no_run_directory(args, message, tmp_path):
    out = CliRunner().invoke(app, ["codesign", *SMALL, *args], prog_name="wormopt")
    assert out.exit_code == 2, out.output
    assert len(out.stderr.strip().splitlines()) == 1 and message in out.stderr, out.stderr
    assert not (tmp_path / "runs").exists()


def test_the_codesign_command_writes_its_record(tmp_path):
    out = CliRunner().invoke(app, ["codesign", *SMALL, "codesign.method=fixed"], prog_name="wormopt")
    assert out.exit_code == 0, out.output
    (run_dir,) = (tmp_path / "runs" / "codesign").iterdir()
    record = json.loads((run_dir / "result.json").read_text())
    assert record["command"] == "codesign" and record["status"] == "done" and record["constraint"] == "budget=2"
    assert record["evaluations"] == 10 and (run_dir / "design.yaml").is_file() and str(run_dir) in out.output


def test_beyond_the_oracles_limit_each_point_is_charged_the_inner_searchs_evaluations(tmp_path):
    from dataclasses import replace

    from wormopt.config.method import from_cfg
    from wormopt.search.problem import velocity_problem
    from wormopt.search.result import search

    over = ["oracle.limit=5", "codesign.method=fixed", "codesign.inner=random", "codesign.inner_evaluations=6"]
    cfg, out, _ = run(tmp_path, *over)  # C(5, 2) = 10 placements > 5: the oracle would refuse
    problem = Problem.from_cfg(cfg)
    method = replace(from_cfg(cfg), name="random", max_evaluations=6)
    alone = search(
        velocity_problem(
            model_at(WormModel.from_cfg(cfg), {"gait.dphi": out["design"]["gait.dphi"]}),
            problem.constraint,
            6,
            Objective(name="speed"),
        ),
        method,
        0,
    )
    assert out["evaluations"] == alone.evaluations == 6 and out["config"] == alone.best_config
    assert out["velocity_mps"] == alone.best_velocity_mps


def test_beyond_the_oracles_limit_the_inner_search_may_be_the_pretrained_policy_reading_each_points_gait(tmp_path):
    from dataclasses import replace

    from wormopt.config.method import from_cfg
    from wormopt.design.policy_search import searcher
    from wormopt.search.problem import velocity_problem

    over = ["oracle.limit=5", "codesign.method=fixed", "codesign.inner=policy", "codesign.inner_evaluations=4"]
    over += ["codesign.free=[gait.dphi]", "gait.dphi=0.9"]
    cfg, out, _ = run(tmp_path, *over)  # C(5, 2) = 10 placements > 5: the oracle would refuse
    point = {"gait.dphi": out["design"]["gait.dphi"]}
    model = model_at(WormModel.from_cfg(cfg), point)
    assert point == {"gait.dphi": 0.9} and model.gait.dphi == 0.9
    problem = velocity_problem(model, Problem.from_cfg(cfg).constraint, 4, Objective(name="speed"))
    method = replace(from_cfg(cfg), name="policy", max_evaluations=4)
    alone = searcher(Problem(model, problem.constraint), method, 1)(problem, method, 0)
    assert alone.method == "policy" and out["evaluations"] == alone.evaluations == 4
    assert (out["config"], out["velocity_mps"]) == (alone.best_config, alone.best_velocity_mps)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["codesign.inner=exhaustive"], "codesign.inner='exhaustive' is not a classical search or the policy"),
        (["codesign.inner=policy", "budget=null"], "method=policy picks exactly k segments: set budget=k"),
    ],
)
def test_an_inner_search_that_cannot_serve_is_one_line_and_exit_2(args, message, tmp_path):
    out = CliRunner().invoke(app, ["codesign", *SMALL, *args, "hydra.run.dir=run"], prog_name="wormopt")
    assert out.exit_code == 2 and message in out.output and not (tmp_path / "run").exists()


def test_the_codesign_group_yaml_holds_the_schemas_defaults():
    from dataclasses import asdict
    from pathlib import Path

    import wormopt
    from wormopt.config.codesign import CodesignConf

    shipped = yaml.safe_load((Path(wormopt.__file__).parent / "conf" / "codesign" / "default.yaml").read_text())
    assert shipped == asdict(CodesignConf())


def test_pymoos_mixed_variable_ga_charges_one_pair_a_distinct_individual(tmp_path):
    over = ["codesign.method=ga", "codesign.trials=16", "codesign.pop_size=8", "codesign.free=[gait.dphi]"]
    _, out, points = run(tmp_path, *over)
    pairs = {(p["config"], p["gait.dphi"]) for p in points}
    assert 8 <= out["points"] <= 16 and out["evaluations"] == len(pairs)  # pymoo drops duplicate individuals
    assert all(p["config"].count("X") == 2 for p in points)
    assert out["score"] == max(float(p["score"]) for p in points)
    again = run(tmp_path / "again", *over)[1]
    assert {k: v for k, v in again.items() if k != "wall_s"} == {k: v for k, v in out.items() if k != "wall_s"}
