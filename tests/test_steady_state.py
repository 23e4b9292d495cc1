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


@pytest.mark.parametrize("warmup", [0, 1])
def test_detector_energy_matches_the_fixed_window_whatever_cycle_it_starts_at(model, warmup):
    """The detector sums energy from cycle 1 only when no window can start at cycle 0: with warmup 0 the fixed
    window (its fallback) starts there and must still hold cycle 0's energy."""
    m = model.with_(dynamics={"n_segments": 5}, sim={"warmup_cycles": warmup, "measure_cycles": 2})
    configs = enumerate_configs(5)
    fixed = Simulator(m).steady_state(configs)
    detected = Simulator(m.with_(sim={"steady": "detect"})).steady_state(configs)
    fell_back = detected.cycles == warmup + 2
    assert fell_back.sum() == len(configs)  # too few cycles to judge: every configuration falls back
    np.testing.assert_array_equal(detected.velocity, fixed.velocity)
    np.testing.assert_allclose(detected.power_w, fixed.power_w, rtol=1e-12)
    np.testing.assert_allclose(detected.abs_power_w, fixed.abs_power_w, rtol=1e-12)
    assert fixed.power_w.max() > 0


def test_bad_steady_settings_fail_in_one_line(short_model):
    with pytest.raises(PhysicsError, match=r"sim.steady='auto' .* fixed or detect"):
        short_model.with_(sim={"steady": "auto"})
    with pytest.raises(PhysicsError, match="sim.steady_rtol"):
        short_model.with_(sim={"steady_rtol": -1.0})
