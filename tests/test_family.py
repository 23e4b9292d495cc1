"""Problem families: the seeded sampler's draws and ranges, overrides that pose a problem to every command, bad
families refused in one line before a run directory exists."""

import math
import re

import numpy as np
import pytest
from typer.testing import CliRunner

from wormopt.cli.main import app
from wormopt.config import problem_family
from wormopt.config.compose import compose
from wormopt.config.problem_family import DesignProblem, ProblemFamilyConf
from wormopt.config.resolve import Problem
from wormopt.errors import ConfigError
from wormopt.model.params import WormModel


def test_the_sampler_is_seeded_and_pinned_to_the_same_draws_on_any_machine():
    conf = problem_family.from_cfg(ProblemFamilyConf(n_segments=[8, 20], budget_fraction=[0.2, 0.5]))
    first = problem_family.sample_many(conf, 3, seed=0)
    assert first == problem_family.sample_many(conf, 3, seed=0) != problem_family.sample_many(conf, 3, seed=1)
    # PCG64 draws, numbers pinned: a change of the draw order or of the generator shows here
    assert first[0] == DesignProblem(15, 3, (13,), 1.27, 1.335, 0.3, None, None, 430744)
    assert first[1] == DesignProblem(8, 4, (4,), 2.03, 1.335, 0.3, None, None, 21655)
    assert first[0].overrides() == [
        "dynamics.n_segments=15",
        "budget=3",
        "mask.segments=[13]",
        "gait.dphi=0.5319763560078716",  # 2 pi 1.27 / 15
        "gait.f=1.335",
        "gait.a=0.3",
        "seed=430744",
    ]


def test_every_draw_of_the_default_family_lies_in_its_ranges():
    problems = problem_family.sample_many(problem_family.from_cfg(compose([])), 300, seed=5)
    assert {p.n_segments for p in problems} == set(range(8, 33))  # 300 draws meet all 25 sizes
    assert {len(p.masked) for p in problems} == {0, 1, 2}
    for p in problems:
        assert 1 <= p.budget <= p.free and abs(p.budget / p.n_segments - 0.325) <= 0.175 + 0.5 / p.n_segments
        assert all(1 <= s <= p.n_segments for s in p.masked) and len(set(p.masked)) == len(p.masked)
        assert 0.75 <= p.waves <= 2.25 and round(p.waves, 2) == p.waves
        assert p.dphi == pytest.approx(2 * math.pi * p.waves / p.n_segments, rel=1e-15)
        assert (p.f, p.a, p.mu, p.beta) == (1.335, 0.3, None, None)


def test_mask_layouts_waves_values_and_friction_ranges():
    rng = np.random.default_rng(0)
    central = ProblemFamilyConf(n_segments=[10, 10], masked=[3, 3], mask_layout="central", waves_values=[1.0, 2.0])
    block = ProblemFamilyConf(n_segments=[12, 12], masked=[3, 3], mask_layout="block", mu=[0.2, 0.6], beta=[4, 6])
    for _ in range(20):
        c, b = problem_family.sample(central, rng), problem_family.sample(block, rng)
        assert c.masked == (4, 5, 6) and c.waves in (1.0, 2.0)  # (10 - 3) // 2 segments before the block
        assert np.all(np.diff(b.masked) == 1) and 1 <= b.masked[0] <= 10
        assert b.mu is not None and 0.2 <= b.mu <= 0.6 and b.beta is not None and 4 <= b.beta <= 6
    fixed = ProblemFamilyConf(n_segments=[9, 9], budget=[4, 4], masked=[0, 0])
    assert problem_family.sample(fixed, rng).budget == 4


def test_a_sampled_problems_overrides_compose_to_the_same_model_and_constraint():
    conf = ProblemFamilyConf(n_segments=[8, 30], masked=[0, 3], mu=[0.3, 0.5], beta=[4.0, 6.0], f=[1.0, 2.0])
    for p in problem_family.sample_many(conf, 3, seed=2):
        cfg = compose(p.overrides())
        problem = Problem.from_cfg(cfg)
        assert problem.model == p.model(WormModel()) and problem.constraint == p.constraint()
        assert cfg.seed == p.seed and problem.constraint.budget == p.budget


def test_the_test_family_is_wider_with_two_gaits():
    test = problem_family.from_cfg(compose(["problems=test"]))
    problems = problem_family.sample_many(test, 200, seed=0)
    assert max(p.n_segments for p in problems) == 40 and max(len(p.masked) for p in problems) == 3
    assert {p.waves for p in problems} == {1.0, 2.0}


@pytest.mark.parametrize(
    "key, value, words",
    [
        ("n_segments", [20, 8], "problems.n_segments=[20, 8] is an empty range"),
        ("n_segments", [1, 5], "problems.n_segments=[1, 5] is not physical: must be >= 2"),
        ("budget", [2, 30], "problems.budget=[2, 30] is infeasible: N = 8 with 2 masked has only 6 free"),
        ("a", [0.3, 1.2], "a >= 1 collapses the segment"),
        ("f", [0, 1], "the gait frequency must be > 0"),
        ("masked", [0, 8], "N = 8 would keep no free segment"),
        ("waves", [0, 1], "waves per body must be > 0"),
        ("mask_layout", "zigzag", "problems.mask_layout='zigzag' is unknown"),
        ("budget_fraction", [0.5, 1.5], "must lie in (0, 1]"),
    ],
)
def test_a_bad_family_is_refused_in_one_line_before_anything_is_drawn(key, value, words):
    conf = ProblemFamilyConf(**{key: value})
    with pytest.raises(ConfigError, match=re.escape(words)):
        problem_family.sample(conf, np.random.default_rng(0))


@pytest.mark.parametrize(
    "override, words",
    [
        ("problems.n_segments=[20,8]", "problems.n_segments=[20, 8] is an empty range"),
        ("problems.a=[0.3,1.2]", "a >= 1 collapses the segment"),
        ("problems.budget=[2,30]", "problems.budget=[2, 30] is infeasible"),
    ],
)
def test_a_bad_family_on_the_command_line_is_exit_2_and_no_run_dir(tmp_path, monkeypatch, override, words):
    monkeypatch.chdir(tmp_path)
    out = CliRunner().invoke(app, ["pretrain", override], prog_name="wormopt")
    assert out.exit_code == 2 and words in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "runs").exists()
