"""objective=fault_tolerant: failures enumerated, the oracle's ranking against brute force, the charged evaluations."""

import json
from pathlib import Path

import numpy as np
import pytest
from settings import SHORT
from typer.testing import CliRunner

from wormopt.cli.main import app
from wormopt.config.compose import compose
from wormopt.config.method import MethodConf
from wormopt.config.resolve import Problem
from wormopt.errors import ConfigError
from wormopt.model import configuration
from wormopt.model.constraint import Constraint
from wormopt.model.objective import Objective, failures, single_failures
from wormopt.search.problem import velocity_problem
from wormopt.search.result import search
from wormopt.simulator import oracle
from wormopt.simulator.engine import Simulator
from wormopt.simulator.faults import FailureSimulator, failure_is_idle, failure_source, table_failures
from wormopt.simulator.store import OracleStore

FAULT = Objective(name="fault_tolerant")


def test_single_failures_remove_each_active_segment_and_failures_take_worst_and_mean():
    active = np.array([[1, 0, 1, 1], [0, 0, 0, 0]], dtype=bool)
    failed, owner, segment = single_failures(active)
    assert [configuration.format(r) for r in failed] == ["..XX", "X..X", "X.X."]
    assert owner.tolist() == [0, 0, 0] and segment.tolist() == [0, 2, 3]
    speeds = {"..XX": 0.03, "X..X": 0.01, "X.X.": 0.05}
    out = failures(active, [0.1, 0.0], lambda f, s: np.array([speeds[configuration.format(r)] for r in f]))
    assert out.worst.tolist() == [0.01, 0.0]  # nothing to fail: the configuration's own velocity
    assert out.mean == pytest.approx([0.03, 0.0])
    assert FAULT.score([0.1, 0.0], np.nan, [3, 0], np.nan, out).tolist() == [0.01, 0.0]
    with pytest.raises(ValueError, match="failed="):
        FAULT.score([0.1], np.nan, [3], np.nan)


def test_a_failed_actuator_is_idle_unless_masked_as_passive_differs_from_an_idle_one(model):
    d = model.dynamics
    assert failure_is_idle(d)
    assert not failure_is_idle(model.with_(dynamics={"masked_as": "passive"}).dynamics)
    assert failure_is_idle(model.with_(dynamics={"masked_as": "passive", "inactive": "passive"}).dynamics)
    assert failure_is_idle(model.with_(dynamics={"masked_as": "passive", "idle_gain": 0.0}).dynamics)


@pytest.fixture(scope="module")
def full_11(tmp_path_factory):
    """The whole N = 11 table under SHORT, and the store it sits in."""
    store = OracleStore(tmp_path_factory.mktemp("store"))
    problem = Problem.from_cfg(compose(SHORT))
    return problem.model, oracle.enumerate_velocities(problem.model, problem.constraint, store=store), store


def brute_worst(table, config: str) -> float:
    """The worst velocity over single failures, by strings: each active segment replaced by '.'."""
    fails = [config[:j] + "." + config[j + 1 :] for j, c in enumerate(config) if c == "X"]
    return min(table.velocity(f) for f in fails) if fails else table.velocity(config)


def test_fault_tolerant_ranking_at_n11_is_the_brute_force_over_the_oracles_table(full_11):
    model, table, store = full_11
    v = table.velocities()
    rows = table.best_per_budget(FAULT, failure_source(model, Constraint(11), table, store))
    assert [r["n_active"] for r in rows] == list(range(12))
    for row in rows:
        k = row["n_active"]
        configs = [c for c in v if c.count("X") == k]
        worst = {c: brute_worst(table, c) for c in configs}
        best = max(configs, key=lambda c: (worst[c], -table.row(c)))  # ties: first in enumeration order
        assert row["config"] == best and row["score"] == worst[best]
        fails = [best[:j] + "." + best[j + 1 :] for j, c in enumerate(best) if c == "X"]
        assert row["mean_failure_velocity_mps"] == pytest.approx(np.mean([v[f] for f in fails]) if fails else v[best])
    # under a budget the failures are rows of the table of one actuator fewer: the same answer
    budget5 = Constraint(11, 5)
    table5 = table.take(table.n_active == 5)
    assert table5.best_per_budget(FAULT, failure_source(model, budget5, table5, store)) == [rows[5]]
    assert store.path(model, Constraint(11, 4)).is_file()  # the k - 1 table, stored for the next lookup


def test_fault_tolerant_ranking_at_small_n_with_a_budget_when_a_failed_actuator_goes_passive(short_model):
    model = short_model.with_(dynamics={"n_segments": 6, "masked_as": "passive"})
    constraint = Constraint(6, 3, frozenset({2}))
    table = oracle.enumerate_velocities(model, constraint)
    source = failure_source(model, constraint, table)
    assert isinstance(source, FailureSimulator)  # a passive failure is no row of any table
    best = table.best_per_budget(FAULT, source)[0]
    worst = {}
    for c in table.config:  # brute force: each failure simulated with that segment masked (hence passive)
        vs = []
        for j in (i for i, ch in enumerate(c) if ch == "X"):
            masked = constraint.mask_vector()
            masked[j] = True
            failed = configuration.parse(c[:j] + "." + c[j + 1 :], 6)
            vs.append(float(Simulator(model, masked).steady_state(failed[None]).velocity[0]))
        worst[c] = min(vs)
    config = max(worst, key=lambda c: (worst[c], -table.row(c)))
    assert best["config"] == config and best["score"] == worst[config]
    assert source.simulated == len(table) * 3  # (configuration, failed segment): every pair distinct
    # an idle failure, by contrast, is a row of the budget-2 table
    idle = model.with_(dynamics={"masked_as": "inactive"})
    fewer = oracle.enumerate_velocities(idle, Constraint(6, 2, frozenset({2})))
    lookup = table_failures(fewer)
    row = configuration.parse("X..XX.", 6)[None]
    assert failures(row, [0.0], lookup).worst[0] == min(fewer.velocity(c) for c in ("...XX.", "X...X.", "X..X.."))


def exhaustive(model, constraint, cap):
    problem = velocity_problem(model, constraint, cap, FAULT)
    result = search(problem, MethodConf(name="exhaustive", max_evaluations=cap), 0)
    return problem, result


@pytest.mark.parametrize(
    "masked_as, n, budget, charged",
    [
        ("inactive", 5, 3, 10 + 10),  # C(5,3) designs, and every 2-subset once as a failure: shared between them
        ("passive", 5, 3, 10 + 30),  # each (design, failed segment) its own physics: k = 3 more per design
        ("inactive", 4, None, 16),  # without a budget every failure is itself a design: nothing extra
    ],
)
def test_a_fault_tolerant_search_is_charged_for_every_failed_configuration_it_simulates(
    short_model, masked_as, n, budget, charged
):
    model = short_model.with_(dynamics={"n_segments": n, "masked_as": masked_as})
    constraint = Constraint(n, budget)
    problem, result = exhaustive(model, constraint, 1000)
    assert result.evaluations == charged and result.stop == "complete"
    assert result.cycles == charged * 2
    table = oracle.enumerate_velocities(model, constraint)
    config, _, score = table.best(FAULT, failure_source(model, constraint, table))
    assert (result.best_config, result.best_score) == (config, score)
    # a cap counts the failures too, exactly: never more simulated than allowed
    capped, out = exhaustive(model, constraint, 7)
    assert out.evaluations <= 7 and out.stop == "max_evaluations"
    simulated = capped.velocities_fn.__self__.simulated + capped.failure_only  # the cache's, and failures alone
    assert simulated == out.evaluations


def test_fault_tolerant_under_budget_1_is_refused_in_one_line():
    with pytest.raises(ConfigError, match="budget=1: every design fails to a standstill"):
        Problem.from_cfg(compose(["reward=fault_tolerant", "budget=1"]))


@pytest.mark.parametrize("command", ["oracle", "search", "train"])
def test_fault_tolerant_bad_input_is_one_line_exit_2_and_no_run_directory(command, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = ["budget=1"] if command != "train" else ["budget=3"]
    out = CliRunner().invoke(app, [command, "reward=fault_tolerant", *args, *SHORT], prog_name="wormopt")
    assert out.exit_code == 2, out.output
    assert len(out.stderr.strip().splitlines()) == 1 and "fault_tolerant" in out.stderr
    assert not (tmp_path / "runs").exists()


def test_the_oracle_command_ranks_by_the_worst_failure(tmp_path, monkeypatch, full_11):
    monkeypatch.chdir(tmp_path)
    model, table, store = full_11
    out = CliRunner().invoke(
        app, ["oracle", "reward=fault_tolerant", "budget=4", f"oracle.store={store.root}", *SHORT], prog_name="wormopt"
    )
    assert out.exit_code == 0, out.output
    (run_dir,) = (Path(tmp_path) / "runs" / "oracle").iterdir()
    result = json.loads((run_dir / "result.json").read_text())
    configs = [c for c in table.config if c.count("X") == 4]
    best = max(configs, key=lambda c: (brute_worst(table, c), -table.row(c)))
    assert result["objective"] == "fault_tolerant" and result["objective_config"] == best
    assert result["best_per_budget"][0]["score"] == brute_worst(table, best)


def test_the_search_command_under_fault_tolerant_reaches_the_oracles_most_tolerant_design(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    small = ["dynamics.n_segments=5", "budget=3", "reward=fault_tolerant", *SHORT]
    out = CliRunner().invoke(app, ["search", "method=exhaustive", *small], prog_name="wormopt")
    assert out.exit_code == 0, out.output
    (run_dir,) = (Path(tmp_path) / "runs" / "search").iterdir()
    result = json.loads((run_dir / "result.json").read_text())
    problem = Problem.from_cfg(compose(small))
    table = oracle.enumerate_velocities(problem.model, problem.constraint)
    fewer = oracle.enumerate_velocities(problem.model, Constraint(5, 2))
    worst = {c: min(fewer.velocity(c[:j] + "." + c[j + 1 :]) for j in range(5) if c[j] == "X") for c in table.config}
    best = max(worst, key=lambda c: (worst[c], -table.row(c)))
    assert (result["config"], result["score"]) == (best, worst[best])
    assert (result["oracle_config"], result["oracle_score"]) == (best, worst[best])
    assert result["evaluations"] == 10 + 10 and result["gap_score"] == 0.0  # C(5,3) designs and C(5,2) failures
    fails = [fewer.velocity(best[:j] + "." + best[j + 1 :]) for j in range(5) if best[j] == "X"]
    assert result["mean_failure_velocity_mps"] == pytest.approx(np.mean(fails))
