"""The steady-state detector (sim.steady=detect) against the fixed window it replaces."""

import numpy as np
import pytest

from wormopt.errors import PhysicsError
from wormopt.model.configuration import enumerate_configs
from wormopt.simulator.engine import Simulator


@pytest.fixture(scope="module")
def five(model):
    """N = 5 with the full 6 + 4 window: every configuration, fixed and detected."""
    m = model.with_(dynamics={"n_segments": 5})
    configs = enumerate_configs(5)
    return (
        m,
        configs,
        Simulator(m).steady_state(configs),
        Simulator(m.with_(sim={"steady": "detect"})).steady_state(configs),
    )


def test_detector_meets_the_targets_on_every_n5_configuration(five):
    _, _, fixed, detected = five
    err = np.abs(detected.velocity - fixed.velocity)
    assert np.all((err <= 1e-3 * np.abs(fixed.velocity)) | (err <= 1e-6))
    assert np.all(fixed.cycles == 10) and np.median(detected.cycles) <= 4 and detected.cycles.min() >= 3
    assert detected.cycles.max() <= 10


def test_settled_configuration_is_measured_over_its_last_two_cycles(five):
    m, configs, _, detected = five
    b = int(np.flatnonzero(detected.cycles < 10)[-1])
    c = int(detected.cycles[b])
    sim = Simulator(m)
    x, v = sim.initial_state(1)
    a, z = m.steps(c - 2), m.steps(c)
    xc = sim.advance(x, v, configs[b : b + 1], 0, z, np.array([a, z]))
    assert detected.velocity[b] == pytest.approx((xc[0, 1] - xc[0, 0]) / ((z - a) * m.sim.dt), rel=1e-12)


def test_unsettled_configurations_get_the_fixed_window_numbers(five):
    _, _, fixed, detected = five
    fell_back = detected.cycles == 10
    assert fell_back.any()  # some N = 5 configurations settle slowly: the check is not vacuous
    np.testing.assert_array_equal(detected.velocity[fell_back], fixed.velocity[fell_back])
    np.testing.assert_array_equal(detected.drift[fell_back], fixed.drift[fell_back])
    np.testing.assert_allclose(detected.power_w[fell_back], fixed.power_w[fell_back], rtol=1e-12)


def test_a_window_too_short_to_judge_is_the_fixed_window(short_model):
    configs = enumerate_configs(11, budget=5)[::40]
    fixed = Simulator(short_model).steady_state(configs)
    detected = Simulator(short_model.with_(sim={"steady": "detect"})).steady_state(configs)
    np.testing.assert_array_equal(detected.velocity, fixed.velocity)
    np.testing.assert_array_equal(detected.cycles, 2.0)


@pytest.mark.parametrize("warmup, measure", [(0, 6), (1, 5)])
def test_detector_velocity_and_energy_match_the_fixed_window_whatever_cycle_it_starts_at(five, warmup, measure):
    """Six cycles from warm-up 0 or 1: the 23 configurations that settle by cycle 5 are within the detector's
    targets (0.1 % or 1e-6 m/s) of the reference window, in velocity and energy; the rest fall back to this
    window's own numbers. The detector sums energy from cycle 1 only when no window can start at cycle 0: with
    warm-up 0 the fixed window starts there and its fallback must still hold cycle 0's energy. (A window from
    cycle 0 averages over the start-up, so settled configurations are compared with the 6 + 4 reference.)"""
    m, configs, reference, _ = five
    m = m.with_(sim={"warmup_cycles": warmup, "measure_cycles": measure})
    fixed = Simulator(m).steady_state(configs)
    detected = Simulator(m.with_(sim={"steady": "detect"})).steady_state(configs)
    settled, fell_back = detected.cycles < 6, detected.cycles == 6
    assert np.bincount(detected.cycles.astype(int)).tolist() == [0, 0, 0, 1, 20, 2, 9]  # stopped after c cycles
    err = np.abs(detected.velocity - reference.velocity)[settled]
    assert np.all((err <= 1e-3 * np.abs(reference.velocity[settled])) | (err <= 1e-6))
    for energy in ("power_w", "abs_power_w"):
        got, want = getattr(detected, energy), getattr(reference, energy)
        np.testing.assert_allclose(got[settled], want[settled], rtol=1e-3, atol=1e-12)
        np.testing.assert_allclose(got[fell_back], getattr(fixed, energy)[fell_back], rtol=1e-12)
    np.testing.assert_array_equal(detected.velocity[fell_back], fixed.velocity[fell_back])
    # not vacuous: only the worm with no active segment (settled at cycle 3) draws no power
    assert np.sort(reference.power_w[settled])[1] > 0.03 and fixed.power_w[fell_back].min() > 0


def test_bad_steady_settings_fail_in_one_line(short_model):
    with pytest.raises(PhysicsError, match=r"sim.steady='auto' .* fixed or detect"):
        short_model.with_(sim={"steady": "auto"})
    with pytest.raises(PhysicsError, match="sim.steady_rtol"):
        short_model.with_(sim={"steady_rtol": -1.0})
