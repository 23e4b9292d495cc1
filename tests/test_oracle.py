"""The exhaustive oracle: row counts, constraints honoured, finite numbers, pattern words."""

from math import comb

import numpy as np
import pytest

from wormopt.model import configuration
from wormopt.model.constraint import Constraint
from wormopt.simulator import oracle


def test_columns_are_in_the_documented_order():
    assert oracle.COLUMNS == [
        "config",
        "n_active",
        "velocity_mps",
        "drift",
        "power_w",
        "abs_power_w",
        "cost_of_transport",
    ]


@pytest.mark.parametrize("k", [1, 3, 10])
def test_budget_gives_n_choose_k_rows(short_model, k):
    table = oracle.enumerate_velocities(short_model, Constraint(11, budget=k)).to_frame()
    assert len(table) == comb(11, k) and set(table["n_active"]) == {k}
    assert table["config"].is_unique and np.isfinite(table["velocity_mps"]).all()
    assert list(table.columns) == oracle.COLUMNS


def test_mask_is_honoured_and_counts_are_powers_of_two(short_model):
    table = oracle.enumerate_velocities(short_model, Constraint(11, masked=frozenset({4, 5, 6, 7, 8}))).to_frame()
    assert len(table) == 2**6
    assert all(c[3:8] == "....." for c in table["config"])
    both = oracle.enumerate_velocities(short_model, Constraint(11, budget=2, masked=frozenset({6, 7}))).to_frame()
    assert len(both) == comb(9, 2) and all(c[5:7] == ".." for c in both["config"])


def test_unconstrained_oracle_has_every_configuration(short_model):
    m = short_model.with_(dynamics={"n_segments": 5})
    table = oracle.enumerate_velocities(m, Constraint(5))
    assert len(table) == 32 and len(set(table.config)) == 32
    best = table.best_per_budget()
    assert [b["n_active"] for b in best] == list(range(6))
    assert best[5]["config"] == "XXXXX"


def test_full_oracle_best_is_full_activation(full_oracle):
    table = full_oracle
    assert len(table) == 2048
    config, velocity = table.optimum()
    assert config == "X" * 11 and velocity == pytest.approx(0.1214, rel=0.005)
    best = [b["velocity_mps"] for b in table.best_per_budget()]
    assert best[1:] == sorted(best[1:])  # more actuators never hurt the best
    assert abs(best[1]) < 1e-6  # one actuator alone cannot crawl
    assert (table.drift < 1e-4).all()  # every configuration reached its steady state
    frame = table.to_frame()
    assert list(frame.columns) == oracle.COLUMNS and len(frame) == 2048


def test_configuration_strings_round_trip_and_reject_bad_text():
    active = configuration.parse("....XXXXX..", 11)
    assert list(np.flatnonzero(active) + 1) == [5, 6, 7, 8, 9]
    assert configuration.format(active) == "....XXXXX.."
    for bad in ("....XXXXX.", "....XXXXX.x", "0000111110"):
        with pytest.raises(Exception, match="is not a configuration"):
            configuration.parse(bad, 11)


def test_pattern_words():
    p = configuration.pattern(configuration.parse("..........X", 11))
    assert (p.posterior_bias, p.clusters, p.symmetry) == (1.0, 1, pytest.approx(9 / 11))
    p = configuration.pattern(configuration.parse("XX.......XX", 11))
    assert (p.posterior_bias, p.clusters, p.symmetry) == (0.0, 2, 1.0)
    assert p.words() == "central bias +0.00, 2 clusters, symmetric"
    assert configuration.pattern(np.zeros(11, bool)).words() == "no actuator"
