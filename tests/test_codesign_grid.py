"""The truth grid at a tiny size: every cell's best per budget is its oracle's, shards add up to the whole grid and
a second pass reads the store, and the refinement box sits one step around the best cell."""

import pytest
from settings import BASIC, SHORT

from wormopt.calibrate.parameters import model_at
from wormopt.codesign import grid
from wormopt.codesign.outcome import codesign
from wormopt.config.compose import compose
from wormopt.model.constraint import Constraint
from wormopt.model.objective import Objective
from wormopt.runs.parts import codesign_job
from wormopt.simulator import oracle
from wormopt.simulator.store import OracleStore

SIZES = [2, 2]  # dphi x f: 4 cells of 2^5 configurations


@pytest.fixture
def tiny(tmp_path):
    cfg = compose(
        [*SHORT, "dynamics.n_segments=5", "reward=speed", "codesign.free=[gait.dphi,gait.f]", "codesign.polish=0"]
    )
    return cfg, codesign_job(cfg).design, OracleStore(tmp_path / "store")


def test_each_cells_best_per_budget_is_its_oracles_and_shards_make_the_whole_grid(tiny):
    cfg, design, store = tiny
    speed = Objective(name="speed")
    points = grid.cells(design, SIZES)
    assert points == [
        {"gait.dphi": 0.05, "gait.f": 0.3},
        {"gait.dphi": 0.05, "gait.f": 4.0},
        {"gait.dphi": 6.2332, "gait.f": 0.3},
        {"gait.dphi": 6.2332, "gait.f": 4.0},
    ]
    halves = [grid.truth(design, speed, SIZES, store, (i, 2)) for i in range(2)]
    assert store.simulated == 4 * 32  # every configuration of every cell, once
    whole = grid.truth(design, speed, SIZES, store)
    assert halves[0] + halves[1] == whole and store.simulated == 4 * 32  # the merge reads the store back
    assert len(whole) == 4 * 6  # 0..5 actuators per cell
    for row in (r for r in whole if r["n_active"] > 0):  # (and the one configuration of none)
        table = oracle.enumerate_velocities(
            model_at(design.problem.model, points[row["cell"]]), Constraint(5, row["n_active"])
        )
        assert (row["config"], row["velocity_mps"]) == table.optimum() and row["score"] == row["velocity_mps"]
    best = grid.best_cell(whole, 2)
    assert best["score"] == max(r["score"] for r in whole if r["n_active"] == 2)


def test_refinement_starts_at_the_best_cell_within_one_step_and_never_reports_worse_than_it(tiny, tmp_path):
    cfg, design, store = tiny
    rows = grid.truth(design, Objective(name="speed"), SIZES, store)
    cell = grid.best_cell(rows, 2)
    refined = grid.refine(codesign_job(cfg), SIZES, cell, 2, gaits=6)
    start = refined.design.problem.model.gait
    assert refined.design.problem.constraint.budget == 2 and refined.conf.method == "nested"
    assert start.dphi == cell["gait.dphi"] and start.f == cell["gait.f"]
    box = refined.conf.bounds["gait"]
    assert box["f"] == [0.3, 4.0] and box["dphi"] == [0.05, 6.2332]  # one step of a 2-point axis: the box
    assert dict(zip(refined.design.space.params, refined.design.space.bounds)) == {
        "gait.dphi": (0.05, 6.2332),
        "gait.f": (0.3, 4.0),
    }
    out = codesign(refined, tmp_path)
    # nested starts at the cell: its first point is the cell's best placement there
    assert out["score"] >= cell["score"] and out["evaluations"] == out["points"] * 10


def test_a_budgets_grid_holds_only_that_budget_and_its_placement_map_is_a_png(tiny, tmp_path):
    from wormopt.codesign.placement_map import placement_map

    cfg, design, store = tiny
    rows = grid.truth(design, Objective(name="speed"), SIZES, store, budget=2)
    assert [r["n_active"] for r in rows] == [2] * 4 and store.simulated == 4 * 10  # C(5, 2) a cell
    path = placement_map(rows, ("gait.dphi", "gait.f"), 2, tmp_path / "placement_map.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_grid_as_a_run_shards_then_merges_writes_its_cells_and_refines_the_budgets_best(tmp_path, monkeypatch):
    import pandas as pd

    monkeypatch.chdir(tmp_path)  # the store under ./runs/oracle-store
    base = [*SHORT, "dynamics.n_segments=5", "reward=speed", "codesign.free=[gait.dphi,gait.f]", "codesign.polish=0"]
    base += ["codesign.method=grid", "codesign.grid=[2,2]", "codesign.gaits=6"]
    shards = [
        codesign(codesign_job(compose([*base, "oracle.shards=2", f"oracle.shard={i}"])), tmp_path / f"s{i}")
        for i in (0, 1)
    ]
    assert [s["cells"] for s in shards] == [2, 2] and [s["simulated"] for s in shards] == [64, 64]
    assert all(s["evaluations"] == 2 * 32 and "refined_score" not in s for s in shards)
    out = codesign(codesign_job(compose([*base, "budget=2"])), tmp_path / "whole")
    assert out["simulated"] == 0 and out["cells"] == 4  # every cell read back from the store
    cfg = compose([*base, "budget=2"])
    rows = grid.truth(
        codesign_job(cfg).design, Objective(name="speed"), SIZES, OracleStore(tmp_path / "runs/oracle-store")
    )
    written = pd.read_csv(tmp_path / "whole" / "grid.csv", dtype={"config": str})
    assert written.to_dict("records") == rows
    cell = grid.best_cell(rows, 2)
    assert (out["grid_config"], out["grid_score"]) == (cell["config"], cell["score"])
    refined = pd.read_csv(tmp_path / "whole" / "refined" / "points.csv")
    assert out["refined_score"] == refined["score"].max()
    assert out["score"] == max(cell["score"], out["refined_score"])
    assert out["evaluations"] == 4 * 32 + int(refined["evaluations"].iloc[-1])


def test_a_codesign_sweep_computes_the_grids_shards_as_jobs_a_merge_reads_them_and_a_rerun_keeps_them(
    tmp_path, monkeypatch
):
    import json

    from typer.testing import CliRunner

    from wormopt.cli.main import app

    monkeypatch.chdir(tmp_path)  # the store under ./runs/oracle-store, shared by the jobs and the merge
    base = [*SHORT, "dynamics.n_segments=5", "reward=speed", "codesign.free=[gait.dphi,gait.f]", "budget=null"]
    base += ["codesign.method=grid", "codesign.grid=[2,2]"]
    args = ["sweep", "--codesign", *base, "oracle.shards=2", "oracle.shard=0..1", "hydra.sweep.dir=sw"]
    args += [BASIC]
    out = CliRunner().invoke(app, args, prog_name="wormopt")
    assert out.exit_code == 0, out.output
    jobs = [json.loads((tmp_path / "sw" / str(i) / "result.json").read_text()) for i in (0, 1)]
    assert [(j["command"], j["status"], j["cells"], j["simulated"]) for j in jobs] == [("codesign", "done", 2, 64)] * 2
    merged = codesign(codesign_job(compose(base)), tmp_path / "whole")
    assert merged["simulated"] == 0 and merged["cells"] == 4  # every cell from the jobs' shards
    cfg = compose(base)
    rows = grid.truth(
        codesign_job(cfg).design, Objective(name="speed"), SIZES, OracleStore(tmp_path / "runs/oracle-store")
    )
    assert merged["score"] == max(r["score"] for r in rows)
    again = CliRunner().invoke(app, args, prog_name="wormopt")  # the same sweep again: both jobs kept as they were
    assert again.exit_code == 0, again.output
    assert [json.loads((tmp_path / "sw" / str(i) / "result.json").read_text()) for i in (0, 1)] == jobs


def test_a_cell_where_some_configurations_collapse_keeps_the_budgets_that_do_not(tiny, monkeypatch):
    from wormopt.errors import PhysicsError
    from wormopt.simulator.answer import answer_key

    cfg, design, store = tiny

    def collapsing(model, constraint, store, limit):  # at the first cell, the 3-actuator configurations collapse
        if model.gait.f == 0.3 and model.gait.dphi == 0.05 and constraint.budget in (None, 3):
            raise PhysicsError("segment 2 collapsed")
        return answer_key(model, constraint, store, limit)

    monkeypatch.setattr(grid, "answer_key", collapsing)
    rows = grid.truth(design, Objective(name="speed"), SIZES, store)
    first = [r for r in rows if r["cell"] == 0]
    assert [r["n_active"] for r in first] == [1, 2, 4, 5]  # one table per budget, none of 3 (nor of 0 actuators)
    for row in first:
        table = oracle.enumerate_velocities(
            model_at(design.problem.model, grid.cells(design, SIZES)[0]), Constraint(5, row["n_active"])
        )
        assert (row["config"], row["velocity_mps"]) == table.optimum()
    assert len(rows) == 4 + 3 * 6  # the other cells whole: 0..5 actuators
    assert grid.truth(design, Objective(name="speed"), SIZES, store, budget=3)[0]["cell"] == 1  # cell 0: none
