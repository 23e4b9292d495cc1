"""The one rule of a run's gap and of the optimum "reached" (wormopt.model.gap, docs/model.md §7)."""

import math

import pytest

from wormopt.model.gap import NEAR_ZERO_MPS, reached, relative_gap, score_gap, unknown_gap, velocity_gap


def test_gap_is_relative_for_a_moving_optimum_and_absolute_near_zero_or_below():
    assert velocity_gap(0.1069, 0.1087) == {
        "gap": pytest.approx(0.01656, abs=1e-5),
        "gap_mps": pytest.approx(0.0018),
        "reached_optimum": False,
    }
    assert reached(0.0975, 0.0978) and reached(-1e-7, 1e-7)
    assert not reached(0.0, 0.001)  # 0.001 m/s short where the optimum is near zero
    assert velocity_gap(-0.1205, -0.1204) == {"gap": None, "gap_mps": pytest.approx(1e-4), "reached_optimum": True}
    assert not reached(-0.13, -0.12)


def test_reached_switches_from_relative_to_absolute_at_ten_times_near_zero():
    optimum = 10 * NEAR_ZERO_MPS  # 0.005 m/s: still judged relatively, 1 % = 5e-5 m/s
    assert reached(optimum * 0.995, optimum) and not reached(optimum * 0.98, optimum)
    below = 0.0049  # judged in m/s: 0.0004 short is reached, 0.0006 short is not
    assert reached(below - 0.0004, below) and not reached(below - 0.0006, below)


def test_relative_gap_is_one_minus_the_ratio_and_none_without_a_positive_optimum():
    assert relative_gap(0.075, 0.1) == pytest.approx(0.25)
    assert relative_gap(0.1, 0.0) is None and relative_gap(0.1, -0.1) is None


def test_velocity_gap_of_nothing_evaluated_and_of_an_unknown_optimum():
    assert velocity_gap(math.nan, 0.1) == {"gap": None, "gap_mps": None, "reached_optimum": False}
    assert unknown_gap() == {"gap": None, "gap_mps": None, "reached_optimum": None}


def test_score_gap_is_relative_to_the_oracles_best_score():
    assert score_gap(-0.55, -0.5) == {
        "gap": pytest.approx(0.1),
        "gap_score": pytest.approx(0.05),
        "reached_optimum": False,
    }
    assert score_gap(-0.504, -0.5)["reached_optimum"] and score_gap(0.0, 0.0)["reached_optimum"]
    assert score_gap(math.nan, 1.0) == {"gap": None, "gap_score": None, "reached_optimum": False}
