"""The classical baselines (nevergrad, ea, poss, block): constraint kept in every evaluation, cap, seeds,
planted optima, block's scan, POSS's front against brute force and the oracle, Nevergrad's counts, bad input."""

import csv
import io
import json

import numpy as np
import pytest
from settings import SHORT
from typer.testing import CliRunner

from wormopt.cli.main import app
from wormopt.config.compose import compose
from wormopt.config.method import EAConf, MethodConf, NevergradConf, POSSConf, from_cfg
from wormopt.config.resolve import Problem
from wormopt.model import configuration
from wormopt.model.constraint import Constraint
from wormopt.record.curves import FRONT_COLUMNS
from wormopt.search.block import blocks
from wormopt.search.ea import power_law, strength
from wormopt.search.moves import mutate
from wormopt.search.problem import SearchProblem
from wormopt.search.result import search, summary
from wormopt.simulator import oracle

N = 10
# per-segment gains [m/s]: the best 4 are segments 3, 5, 7, 9 (not a block); the best block of 4 is 3-6
GAIN = np.array([0.010, -0.002, 0.030, 0.001, 0.028, 0.002, 0.026, -0.004, 0.024, 0.003])
PLANTED = {
    "budget=4": (Constraint(N, budget=4), "..X.X.X.X."),
    "budget=4,mask=5": (Constraint(N, budget=4, masked=frozenset({5})), "X.X...X.X."),
    "full": (Constraint(N), "X.XXXXX.XX"),  # every segment of positive gain
}
QUICK = 40  # Nevergrad's patience here: each proposal costs it milliseconds, repeats included
VARIANTS = {
    "nevergrad": {"nevergrad": NevergradConf(patience=QUICK)},
    "nevergrad-portfolio": {"nevergrad": NevergradConf(optimizer="PortfolioDiscreteOnePlusOne", patience=QUICK)},
    "nevergrad-ngopt": {"nevergrad": NevergradConf(optimizer="NGOpt", patience=QUICK)},
    "ea": {},
    "ea-fast": {"ea": EAConf(variant="fast")},
    "poss": {},
    "block": {},
}


class Fake:
    """A deterministic stand-in for the simulator [m/s]; records every configuration and every call."""

    def __init__(self, pairs: float = 0.0) -> None:
        self.pairs = pairs  # bonus per adjacent active pair [m/s]
        self.asked: list[str] = []
        self.calls: list[int] = []

    def __call__(self, active: np.ndarray) -> np.ndarray:
        self.asked += [configuration.format(r) for r in active]
        self.calls.append(len(active))
        return value(active, self.pairs)


def value(active: np.ndarray, pairs: float = 0.0) -> np.ndarray:
    a = np.atleast_2d(active).astype(float)
    return a @ GAIN + pairs * (a[:, :-1] * a[:, 1:]).sum(1)


def run(variant: str, constraint: Constraint, cap: int, seed: int = 0, fake: Fake | None = None):
    fake = fake or Fake()
    name = variant.split("-")[0]
    conf = MethodConf(name=name, max_evaluations=cap, **VARIANTS[variant])
    return search(SearchProblem(constraint, fake, cap, cycles_per_evaluation=2), conf, seed), fake


@pytest.mark.parametrize("key", ["budget=4,mask=5", "full"])
@pytest.mark.parametrize("variant", VARIANTS)
def test_every_evaluation_keeps_mask_and_budget_and_the_cap(variant, key):
    constraint, _ = PLANTED[key]
    result, fake = run(variant, constraint, 25)
    assert len(fake.asked) == len(set(fake.asked)) == result.evaluations <= 25
    rows = np.array([configuration.parse(k, N) for k in fake.asked])
    assert not rows[:, [s - 1 for s in constraint.masked]].any()
    if constraint.budget is not None:
        sizes = rows.sum(axis=1)
        if variant == "poss":  # POSS keeps every size below 2k; only exactly k answers
            assert sizes.max() < 2 * constraint.budget and (sizes != constraint.budget).any()
        else:
            assert (sizes == constraint.budget).all()
    assert constraint.allows(configuration.parse(result.best_config, N))
    n = result.notes
    if variant != "block":  # every proposal is simulated, a repeat, or (poss) rejected without simulation
        assert n["proposals"] == result.evaluations + n["repeats"] + n.get("rejected", 0)


@pytest.mark.parametrize("variant", [v for v in VARIANTS if v != "block"])
def test_same_seed_same_curve_other_seed_other_curve(variant):
    c = PLANTED["budget=4"][0]
    (a, fa), (b, fb), (_, fc) = (run(variant, c, 20, seed=s) for s in (3, 3, 4))
    curve = [(r.evaluations, r.best_velocity_mps, r.best_config) for r in a.rows]
    assert fa.asked == fb.asked and curve == [(r.evaluations, r.best_velocity_mps, r.best_config) for r in b.rows]
    assert a.notes == b.notes and fa.asked != fc.asked


@pytest.mark.parametrize("key", PLANTED)
@pytest.mark.parametrize("variant", VARIANTS)
def test_finds_the_planted_optimum_within_the_cap(variant, key):
    constraint, optimum = PLANTED[key]
    configs = constraint.configurations()
    assert configuration.format(configs[np.argmax(value(configs))]) == optimum  # brute force agrees
    result, _ = run(variant, constraint, 150)
    assert result.best_config == optimum
    assert result.best_velocity_mps == pytest.approx(value(configuration.parse(optimum, N))[0])


def test_block_scans_the_n_minus_k_plus_1_blocks_in_one_batch_then_climbs_to_the_optimum():
    constraint, optimum = PLANTED["budget=4"]
    result, fake = run("block", constraint, 1000)
    assert fake.calls[0] == N - 4 + 1 == 7
    assert fake.asked[:7] == [
        "X" * 4 + "." * 6,
        ".XXXX.....",
        "..XXXX....",
        "...XXXX...",
        "....XXXX..",
        ".....XXXX.",
        "......XXXX",
    ]
    assert result.rows[6].best_config == "..XXXX...."  # the best block: 0.061 m/s
    assert result.best_config == optimum and result.stop == "converged"


def test_block_skips_blocks_across_a_mask_and_without_a_budget_takes_every_length():
    free = ~Constraint(N, masked=frozenset({5})).mask_vector()
    assert [configuration.format(b) for b in blocks(free, 3)] == [
        "XXX.......",
        ".XXX......",
        ".....XXX..",
        "......XXX.",
        ".......XXX",
    ]
    _, fake = run("block", Constraint(N), 1000)
    assert fake.calls[0] == N * (N + 1) // 2 == 55  # the blocks of lengths 1..10 before the local search


def test_poss_front_is_the_brute_force_best_of_every_size():
    everything = Constraint(N).configurations()
    v, sizes = value(everything, 0.006), everything.sum(axis=1)
    best = {j: configuration.format(everything[sizes == j][np.argmax(v[sizes == j])]) for j in range(N + 1)}
    result, fake = run("poss", Constraint(N, budget=3), 150, fake=Fake(pairs=0.006))
    front = result.notes["front"]
    assert [r["budget"] for r in front] == [0, 1, 2, 3, 4, 5]  # sizes below 2k
    assert [r["config"] for r in front] == [best[j] for j in range(6)]
    assert result.best_config == best[3] == front[3]["config"]
    assert [r["velocity_mps"] for r in front] == pytest.approx([v[sizes == j].max() for j in range(6)])
    assert [r["pareto"] for r in front] == [True] * 6  # more active segments is faster here: nothing dominated
    counts = result.notes
    assert counts["proposals"] == result.evaluations + counts["repeats"] + counts["rejected"]
    result, _ = run("poss", Constraint(N), 300, fake=Fake(pairs=0.006))  # no budget: every size, one run
    assert [r["config"] for r in result.notes["front"]] == [best[j] for j in range(N + 1)]


def test_nevergrad_counts_add_up_and_reach_result_json():
    for constraint, repairs in ((PLANTED["budget=4"][0], True), (PLANTED["full"][0], False)):
        result, _ = run("nevergrad", constraint, 60)
        n = result.notes
        assert n["proposals"] == result.evaluations + n["repeats"] and n["repeats"] > 0
        assert (0 < n["repaired"] <= n["proposals"]) if repairs else n["repaired"] == 0
        fields = summary(result)
        assert (fields["proposals"], fields["repaired"], fields["repeats"]) == (
            n["proposals"],
            n["repaired"],
            n["repeats"],
        )


def test_ea_mutations_keep_the_budget_and_draw_their_strength_as_specified():
    rng = np.random.default_rng(0)
    free = ~Constraint(N, masked=frozenset({5})).mask_vector()
    parent = configuration.parse("XX.X......", N)
    for s in (1, 2, 3, 9):  # clipped at 3 swaps: three active segments
        child = mutate(parent, free, 3, s, rng)
        assert child.sum() == 3 and not child[4] and (child != parent).sum() == 2 * min(s, 3)
    conf = MethodConf(name="ea")
    draws = [strength(conf, 5, rng) for _ in range(20000)]
    assert min(draws) == 1 and np.mean(draws) == pytest.approx(2.0, abs=0.03)  # 1 + Poisson(1)
    fast = [power_law(4, 1.5, rng) for _ in range(20000)]
    p = np.arange(1, 5) ** -1.5
    assert np.bincount(fast, minlength=5)[1:] / 20000 == pytest.approx(p / p.sum(), abs=0.01)
    assert power_law(1, 1.5, rng) == 1


# --- through the command line, with the simulator --------------------------------------------------------


def invoke(*args):
    return CliRunner().invoke(app, list(args), prog_name="wormopt")


@pytest.fixture(scope="module")
def best_per_size():
    """The oracle's velocities of every size 1..3 of the study's worm (N = 11) under SHORT."""
    model = Problem.from_cfg(compose(SHORT)).model
    out = {}
    for k in range(1, 4):
        table = oracle.enumerate_velocities(model, Constraint(11, budget=k))
        out[k] = table.velocities()
    return out


def test_poss_run_writes_a_front_that_agrees_with_the_oracle(tmp_path, monkeypatch, best_per_size):
    monkeypatch.chdir(tmp_path)
    out = invoke("search", "method=poss", "budget=2", "method.max_evaluations=40", *SHORT)
    assert out.exit_code == 0, out.output
    (run_dir,) = list((tmp_path / "runs" / "search").iterdir())
    result = json.loads((run_dir / "result.json").read_text())
    rows = list(csv.DictReader(io.StringIO((run_dir / "front.csv").read_text())))
    assert list(rows[0]) == FRONT_COLUMNS and result["front_file"] == "front.csv"
    assert [int(r["budget"]) for r in rows] == [r["budget"] for r in result["front"]]
    assert max(int(r["budget"]) for r in rows) <= 3 and result["evaluations"] == 40  # sizes below 2k
    assert result["config"] == next(r["config"] for r in rows if r["budget"] == "2")  # the answer: exactly 2
    assert result["config"].count("X") == 2 and result["oracle_velocity_mps"] == max(best_per_size[2].values())
    assert [float(r["velocity_mps"]) for r in rows] == pytest.approx([r["velocity_mps"] for r in result["front"]])
    for r in result["front"][1:]:  # each member is the oracle's velocity of its configuration, at most its best
        known = best_per_size[r["budget"]]
        assert r["velocity_mps"] == known[r["config"]] and r["velocity_mps"] <= max(known.values())
    hits = [r["budget"] for r in result["front"][1:] if r["velocity_mps"] == max(best_per_size[r["budget"]].values())]
    assert hits == [2]  # seed 0, 40 evaluations: the budget's optimum found; sizes 1 and 3 not yet


@pytest.mark.parametrize(
    "args, message",
    [
        (["method=nevergrad", "method.nevergrad.optimizer=Nope"], "method.nevergrad.optimizer='Nope' is not in"),
        (["method=ea", "method.ea.variant=slow"], "method.ea.variant='slow' is unknown: choose one of standard, fast"),
        (["method=ea", "method.ea.rate=-1"], "method.ea.rate=-1.0 is invalid: must be >= 0"),
        (["method=ea", "method.ea.variant=fast", "method.ea.beta=1"], "method.ea.beta=1.0 is invalid: must be > 1"),
        (["method=poss", "method.poss.patience=0"], "method.poss.patience=0 is invalid: must be >= 1"),
        (["method=nevergrad", "method.nevergrad.patience=0"], "method.nevergrad.patience=0 is invalid"),
    ],
)
def test_bad_baseline_input_is_one_line_exit_2_and_no_run_directory(args, message, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = invoke("search", *args, *SHORT)
    assert out.exit_code == 2, out.output
    assert len(out.stderr.strip().splitlines()) == 1 and message in out.stderr
    assert not (tmp_path / "runs").exists()


def test_presets_compose_to_the_documented_values():
    ng, ea, poss = (from_cfg(compose([f"method={m}"])) for m in ("nevergrad", "ea", "poss"))
    assert (ng.nevergrad.optimizer, ng.nevergrad.patience, ng.max_evaluations) == ("DiscreteOnePlusOne", 100, 100)
    assert (ea.ea.variant, ea.ea.rate, ea.ea.beta) == ("standard", 1.0, 1.5)
    assert (poss.poss, from_cfg(compose(["method=block"])).max_evaluations) == (POSSConf(), 1000)
