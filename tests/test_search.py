"""Classical search: budgets and masks kept, cost counted, seeds reproducible, optima found."""

import csv
import io
from itertools import combinations
from math import comb

import numpy as np
import pytest

from wormopt.config.compose import compose
from wormopt.config.method import SEARCH_METHODS, GAConf, MethodConf, TPEConf, check, from_cfg
from wormopt.config.resolve import Problem
from wormopt.errors import ConfigError
from wormopt.model import configuration
from wormopt.model.constraint import Constraint
from wormopt.model.objective import Objective
from wormopt.record.curves import SEARCH_ANYTIME_COLUMNS
from wormopt.runs.search_task import search_from_cfg
from wormopt.search.moves import swaps
from wormopt.search.problem import SearchProblem, StopSearch, velocity_problem
from wormopt.search.result import anytime_csv, search, summary
from wormopt.simulator import oracle

N = 10
W = np.array([0.012, -0.004, 0.021, 0.009, 0.015, -0.011, 0.026, 0.007, 0.018, 0.003])
OPTIMUM_4 = "..X...XXX."  # the unique best of Landscape under budget 4 (checked by brute force below)
FAST = {"tpe": TPEConf(patience=10), "ga": GAConf(pop_size=10)}  # keep Optuna/pymoo runs short


class Landscape:
    """A cheap deterministic stand-in for the simulator [m/s]: per-segment gains, a bonus per adjacent
    active pair, a penalty when head and tail are both active. Records every configuration it is asked."""

    def __init__(self) -> None:
        self.asked: list[str] = []

    def __call__(self, active: np.ndarray) -> np.ndarray:
        self.asked += [configuration.format(r) for r in active]
        return value(active)


def value(active: np.ndarray) -> np.ndarray:
    a = np.atleast_2d(active).astype(float)
    return a @ W + 0.006 * (a[:, :-1] * a[:, 1:]).sum(1) - 0.02 * a[:, 0] * a[:, -1]


def conf(name: str, max_evaluations: int, **kw) -> MethodConf:
    c = MethodConf(name=name, max_evaluations=max_evaluations, **kw)
    if name in FAST and not kw:
        setattr(c, name, FAST[name])
    return c


def run(name, constraint, max_evaluations, seed=0, **kw):
    land = Landscape()
    problem = SearchProblem(constraint, land, max_evaluations, cycles_per_evaluation=3)
    return search(problem, conf(name, max_evaluations, **kw), seed), land


CONSTRAINTS = [
    Constraint(N, budget=4),
    Constraint(N, masked=frozenset({5, 6})),
    Constraint(N, budget=3, masked=frozenset({3, 4, 5})),
]


@pytest.mark.parametrize("constraint", CONSTRAINTS, ids=lambda c: c.label)
@pytest.mark.parametrize("name", SEARCH_METHODS)
def test_every_evaluated_configuration_keeps_mask_and_budget(name, constraint):
    result, land = run(name, constraint, 40)
    assert len(land.asked) == len(set(land.asked)) == result.evaluations  # each simulated once, all counted
    rows = np.array([configuration.parse(k, N) for k in land.asked])
    assert not rows[:, [s - 1 for s in constraint.masked]].any()
    if constraint.budget is None:
        return
    counts = rows.sum(axis=1)
    partial = counts != constraint.budget
    if name == "greedy":  # forward selection's partial sets: 1, 2, .. k-1 active, every free segment tried
        free = constraint.free
        assert sorted(counts[partial]) == sorted(j + 1 for j in range(constraint.budget - 1) for _ in range(free - j))
    elif name == "poss":  # POSS's archive: every size below 2k (tests/test_baselines.py checks it further)
        assert partial.any() and counts.max() < 2 * constraint.budget
    else:
        assert not partial.any()
    assert constraint.allows(configuration.parse(result.best_config, N))


@pytest.mark.parametrize("name", ["random", "anneal", "ga", "tpe"])
def test_same_seed_same_curve_other_seed_other_curve(name):
    c = Constraint(N, budget=4)
    (a, la), (b, lb), (_, ld) = run(name, c, 30, seed=3), run(name, c, 30, seed=3), run(name, c, 30, seed=4)
    curve = lambda r: [(x.evaluations, x.cycles, x.best_velocity_mps, x.best_config) for x in r.rows]  # noqa: E731
    assert la.asked == lb.asked and curve(a) == curve(b)
    assert la.asked != ld.asked


@pytest.mark.parametrize("name", ["greedy", "exhaustive"])
def test_deterministic_methods_ignore_the_seed(name):
    c = Constraint(N, budget=3, masked=frozenset({2}))
    (_, l3), (_, l4) = run(name, c, 100, seed=3), run(name, c, 100, seed=4)
    assert l3.asked == l4.asked and len(l3.asked) > 0


@pytest.mark.parametrize("name", SEARCH_METHODS)
def test_stops_at_exactly_max_evaluations(name):
    result, land = run(name, Constraint(N, budget=5), 17)  # 252 configurations, far more than 17
    assert result.stop == "max_evaluations"
    assert result.evaluations == len(land.asked) == len(result.rows) == 17
    assert result.cycles == 17 * 3


def test_greedy_ends_at_a_swap_local_optimum():
    c = Constraint(N, budget=4, masked=frozenset({7}))
    result, _ = run("greedy", c, 1000)
    assert result.stop == "converged"
    best = configuration.parse(result.best_config, N)
    neighbours = swaps(best, ~c.mask_vector())
    assert len(neighbours) == 4 * 5  # 4 active x 5 idle free segments
    assert value(neighbours).max() <= value(best)[0]


def test_exhaustive_finds_the_oracle_optimum_evaluating_every_configuration():
    c = Constraint(N, budget=4)
    result, land = run("exhaustive", c, 210)  # the budget is exactly the space: it is completed
    assert result.stop == "complete" and result.evaluations == comb(10, 4) == 210
    assert land.asked == [configuration.format(r) for r in c.configurations()]  # the oracle's order
    assert result.best_config == OPTIMUM_4
    assert result.best_velocity_mps == pytest.approx(0.012 * 0 + 0.021 + 0.026 + 0.007 + 0.018 + 2 * 0.006)


def test_landscape_optimum_is_unique():
    configs = Constraint(N, budget=4).configurations()
    v = np.sort(value(configs))
    assert configuration.format(configs[np.argmax(value(configs))]) == OPTIMUM_4
    assert v[-1] - v[-2] == pytest.approx(0.001)  # runner-up ..XXX.X... 0.083 m/s


@pytest.mark.parametrize(("name", "max_evaluations"), [("greedy", 60), ("anneal", 80), ("ga", 40), ("tpe", 40)])
def test_method_finds_the_unique_optimum_within_budget(name, max_evaluations):
    result, _ = run(name, Constraint(N, budget=4), max_evaluations, seed=0, **{})
    assert result.best_config == OPTIMUM_4  # out of 210 configurations
    assert result.evaluations_to(OPTIMUM_4) <= max_evaluations


@pytest.mark.parametrize("name", SEARCH_METHODS)
def test_anytime_curve_is_monotone_and_its_csv_reads_back(name):
    result, _ = run(name, Constraint(N, masked=frozenset({5, 6})), 50)
    table = list(csv.DictReader(io.StringIO(anytime_csv(result))))
    assert list(table[0].keys()) == SEARCH_ANYTIME_COLUMNS and len(table) == result.evaluations
    evals = [int(r["evaluations"]) for r in table]
    assert evals == list(range(1, result.evaluations + 1))
    assert [int(r["cycles"]) for r in table] == [3 * e for e in evals]
    best = [float(r["best_velocity_mps"]) for r in table]
    assert all(b2 >= b1 for b1, b2 in zip(best, best[1:]))
    assert all(w2 >= w1 for w1, w2 in zip([float(r["wall_s"]) for r in table], [float(r["wall_s"]) for r in table][1:]))
    assert table[-1]["best_config"] == result.best_config
    assert float(table[-1]["best_velocity_mps"]) == pytest.approx(value(configuration.parse(result.best_config, N))[0])
    assert [r["best_score"] for r in table] == [r["best_velocity_mps"] for r in table]  # the default scores v


def test_greedy_partial_sets_leave_the_curve_blank_until_the_first_allowed_configuration():
    result, _ = run("greedy", Constraint(N, budget=3), 1000)
    table = list(csv.DictReader(io.StringIO(anytime_csv(result))))
    blank = 10 + 9  # one and two active segments
    assert all(r["best_velocity_mps"] == "" and r["best_config"] == "" for r in table[:blank])
    assert table[blank]["best_config"] != ""


def test_problem_refuses_configurations_outside_the_constraint():
    problem = SearchProblem(Constraint(N, budget=2, masked=frozenset({1})), Landscape(), 10)
    with pytest.raises(ValueError, match="masked"):
        problem.evaluate(configuration.parse("XX........", N))
    with pytest.raises(ValueError, match="budget 2"):
        problem.evaluate(configuration.parse(".XXX......", N))
    assert problem.evaluations == 0


def test_problem_counts_distinct_configurations_and_truncates_the_last_batch():
    land = Landscape()
    problem = SearchProblem(Constraint(N, budget=1), land, 3, cycles_per_evaluation=10)
    eye = np.eye(N, dtype=bool)
    np.testing.assert_allclose(problem.evaluate(eye[[0, 1, 0]]), [W[0], W[1], W[0]])
    assert problem.evaluations == 2 and problem.cycles == 20  # the repeat is free
    with pytest.raises(StopSearch) as stop:
        problem.evaluate(eye[[0, 4, 5, 6]])
    assert stop.value.reason == "max_evaluations"
    assert land.asked == [configuration.format(eye[i]) for i in (0, 1, 4)]  # only the first new one fitted
    assert problem.best_config == "....X....." and problem.best_velocity == pytest.approx(0.015)


def test_objective_hook_changes_what_is_best():
    c = Constraint(N, masked=frozenset({5, 6}))
    problem = SearchProblem(c, Landscape(), 10_000, objective=Objective(alpha=1.0, beta=-0.016))  # v - 0.016 n
    result = search(problem, MethodConf(name="exhaustive", max_evaluations=10_000), 0)
    configs = c.configurations()
    score = value(configs) - 0.016 * configs.sum(axis=1)
    assert result.best_config == configuration.format(configs[np.argmax(score)]) == "..X...XXX."
    assert result.evaluations == c.count == 2**8
    plain, _ = run("exhaustive", c, 10_000)  # velocity alone: every segment worth its bonus joins
    assert plain.best_config == configuration.format(configs[np.argmax(value(configs))]) == "XXXX..XXX."


def test_summary_reports_the_oracle_optimum_and_gap():
    result, _ = run("random", Constraint(N, budget=4), 30, seed=1)
    out = summary(result, (OPTIMUM_4, 0.084))
    assert out["method"] == "random" and out["evaluations"] == 30 and out["max_evaluations"] == 30
    assert out["cycles"] == 90 and out["oracle_config"] == OPTIMUM_4
    assert out["gap"] == pytest.approx(1 - result.best_velocity_mps / 0.084)
    assert out["reached_optimum"] == (out["gap"] <= 0.01)
    assert out["evaluations_to_optimum"] == result.evaluations_to(OPTIMUM_4)
    assert summary(result)["velocity_mps"] == result.best_velocity_mps and "gap" not in summary(result)


def test_constraint_count_matches_enumeration():
    for c in CONSTRAINTS + [Constraint(N), Constraint(N, budget=10)]:
        assert c.count == len(c.configurations())
    assert [len(list(combinations(range(7), 3)))] == [CONSTRAINTS[2].count]
    assert CONSTRAINTS[2].free == 7


@pytest.mark.parametrize(
    ("setting", "message"),
    [
        ({"name": "hillclimb"}, "method.name='hillclimb' is unknown: choose one of ppo, random, greedy"),
        ({"max_evaluations": 0}, "method.max_evaluations=0 is invalid: must be >= 1"),
        ({"ga": GAConf(pop_size=1)}, "method.ga.pop_size=1 is invalid: must be >= 2"),
        ({"tpe": TPEConf(patience=0)}, "method.tpe.patience=0 is invalid: must be >= 1"),
    ],
)
def test_bad_method_settings_are_one_line_config_errors(setting, message):
    problem = SearchProblem(Constraint(N, budget=2), Landscape(), 10)
    kw = {"name": "random", "max_evaluations": 10} | setting
    with pytest.raises(ConfigError) as err:
        search(problem, MethodConf(**kw), 0)
    assert str(err.value).startswith(message) and "\n" not in str(err.value)
    assert problem.evaluations == 0


def test_budget_above_the_free_segments_and_ppo_are_refused_in_one_line():
    with pytest.raises(ConfigError) as err:
        Problem.from_cfg(compose(["method=random", "mask=center5", "budget=7"]))
    assert str(err.value) == "budget=7 is infeasible with mask.segments=[4, 5, 6, 7, 8]: only 6 segments are available"
    with pytest.raises(ConfigError) as err:
        search(SearchProblem(Constraint(N), Landscape(), 5), MethodConf(name="ppo", max_evaluations=5), 0)
    assert "training method" in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(ConfigError) as err:
        compose(["method=hillclimb"])
    assert str(err.value).startswith("unknown method 'hillclimb': choose one of anneal, block, ea, exhaustive")


@pytest.mark.parametrize("name", ("ppo",) + SEARCH_METHODS)
def test_every_preset_composes_into_its_method(name):
    cfg = compose([f"method={name}"])
    method = from_cfg(cfg)
    assert method.name == name and method.max_evaluations >= 1
    check(method, Problem.from_cfg(cfg).constraint)


def test_ppo_is_the_default_method_and_settings_override():
    assert from_cfg(compose([])).name == "ppo"  # training stays the default
    assert from_cfg(compose(["method=anneal", "method.anneal.t_start=0.01"])).anneal.t_start == 0.01


def test_short_simulator_end_to_end_matches_the_oracle(short_model):
    model = short_model.with_(dynamics={"n_segments": 8})
    c = Constraint(8, budget=3, masked=frozenset({4}))
    table = oracle.enumerate_velocities(model, c)
    best, v_best = table.optimum()
    exhaustive = search(velocity_problem(model, c, 1000), MethodConf(name="exhaustive", max_evaluations=1000), 0)
    assert (exhaustive.best_config, exhaustive.evaluations, exhaustive.cycles) == (best, comb(7, 3), 35 * 2)
    assert exhaustive.best_velocity_mps == v_best  # same simulator, same number
    greedy = search(velocity_problem(model, c, 1000), MethodConf(name="greedy", max_evaluations=1000), 0)
    assert greedy.best_velocity_mps == table.velocities()[greedy.best_config]
    assert summary(greedy, (best, v_best))["gap"] == pytest.approx(1 - greedy.best_velocity_mps / v_best)


def test_search_from_cfg_reports_cost_optimum_and_gap():
    cfg = compose(
        ["dynamics.n_segments=8", "sim.warmup_cycles=1", "sim.measure_cycles=1", "budget=3", "mask=center2"]
        + ["method=anneal", "method.max_evaluations=12", "seed=2"]
    )
    result, fields = search_from_cfg(cfg)
    table = oracle.enumerate_velocities(Problem.from_cfg(cfg).model, Constraint(8, 3, frozenset({6, 7})))
    best, v_best = table.optimum()
    assert (fields["method"], fields["seed"], fields["evaluations"], fields["cycles"]) == ("anneal", 2, 12, 24)
    assert fields["max_evaluations"] == 12 and fields["constraint"] == "budget=3,mask=6,7"
    assert (fields["oracle_config"], fields["oracle_velocity_mps"]) == (best, v_best)
    assert fields["velocity_mps"] == table.velocities()[fields["config"]]
    assert fields["gap"] == pytest.approx(1 - fields["velocity_mps"] / v_best)
    assert result.rows[-1].evaluations == 12
