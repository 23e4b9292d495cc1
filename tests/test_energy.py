"""docs/model.md §9's energy measures against closed forms, the energy balance, and kernel agreement."""

import math

import numpy as np
import pytest

from wormopt.model import configuration
from wormopt.model.params import Dynamics
from wormopt.simulator import engine, kernels
from wormopt.simulator.engine import Simulator

CONFIGS = ["XXXXXXXXXXX", "....XXXXX..", "X.X.X.X.X.X", ".XX..XXX.X."]


def _configs(rows: list[str]) -> np.ndarray:
    return np.array([configuration.parse(c, len(c)) for c in rows])


def test_driven_damper_dissipates_pi_c_w_a_squared_per_cycle():
    """One active segment between two free masses (mu = 0): its length is a linear oscillator driven by the PD target,
    (m/2) d'' = -k d - c d' + Kp (a L0 sin wt - d) + Kd (a L0 w cos wt - d'), so d = A sin(wt + theta) with
    A = a L0 |Kp + i w Kd| / |k + Kp - (m/2) w^2 + i w (c + Kd)|, and the damper dissipates pi c w A^2 per cycle;
    the actuator's net work per cycle equals it (nothing else dissipates) up to the scheme's first-order error:
    measured -1.0 % of D at dt = 1e-5 (-0.5 % at 5e-6), which is 6e-5 of the actuator's absolute work."""
    d = Dynamics(n_segments=1, mu=0.0)
    a, f, dt = 0.3, 1.25, 1e-5
    w = 2 * math.pi * f
    cycle = int(round(1 / (f * dt)))  # 80000 steps
    chain = engine.chain_params(d)
    drive = engine.drive_params(a, w, 0.0, d.Kp, d.Kd, d.L0, 1)
    steps = engine.step_params(dt, 0, 3 * cycle, None, energy_from=cycle)  # one cycle of transient, two measured
    rec = engine.recording(1, 3 * cycle // 100, stride=100)
    x, v, energy = np.array([0.0, -d.L0]), np.zeros(2), np.zeros(kernels.N_ENERGY)
    status, _, _ = kernels.reference_run(
        x, v, np.ones(1, np.bool_), np.zeros(1), np.zeros(1, np.int64), chain, drive, steps, np.zeros(0), energy, rec
    )
    assert status == kernels.OK
    amplitude = a * d.L0 * abs(d.Kp + 1j * w * d.Kd) / abs(d.k + d.Kp - d.m / 2 * w**2 + 1j * w * (d.c + d.Kd))
    last = rec.length[-cycle // 100 :, 0] - d.L0
    assert (last.max() - last.min()) / 2 == pytest.approx(amplitude, rel=1e-3)
    per_cycle = energy / (2 * cycle) / f  # mean power [W] times the period [s]
    assert per_cycle[kernels.E_DAMP] == pytest.approx(math.pi * d.c * w * amplitude**2, rel=2e-3)
    assert per_cycle[kernels.E_FRIC] == 0.0
    net = 2 * per_cycle[kernels.E_POS] - per_cycle[kernels.E_ABS]  # P+ - P-
    assert net == pytest.approx(per_cycle[kernels.E_DAMP], rel=0.015)
    assert abs(net - per_cycle[kernels.E_DAMP]) < 1e-4 * per_cycle[kernels.E_ABS]


def test_actuator_net_work_equals_dissipation_over_steady_cycles(model):
    """Kinetic and spring energy are periodic, so mean net actuator power = D. The scheme closes the balance to
    first order in dt: measured -0.05 % .. -0.12 % at dt = 1e-4 (the default), halving with dt."""
    configs = _configs(CONFIGS)
    errors = []
    for dt in (1e-4, 5e-5):
        steady = Simulator(model.with_(sim={"dt": dt, "warmup_cycles": 3, "measure_cycles": 2})).steady_state(configs)
        net = 2 * steady.power_w - steady.abs_power_w
        errors.append((net - steady.dissipation_w) / steady.dissipation_w)
        assert np.all(steady.dissipation_w > 0.1)  # watts: the check is not vacuous
    assert np.abs(errors[0]).max() < 2e-3
    np.testing.assert_allclose(errors[0] / errors[1], 2.0, rtol=0.1)  # first order in dt


@pytest.mark.parametrize("dynamics", [{}, {"inactive": "passive"}, {"friction_segment": "mean", "idle_gain": 0.5}])
def test_reference_and_batched_kernels_agree_on_energy(short_model, dynamics):
    sim = Simulator(short_model.with_(dynamics=dynamics))
    configs = _configs(CONFIGS)
    fast = sim.steady_state(configs)
    for b, active in enumerate(configs):
        ref = sim.trajectory(active)[1]
        for name in ("power_w", "abs_power_w", "dissipation_w", "cost_of_transport"):
            np.testing.assert_allclose(getattr(fast, name)[b], getattr(ref, name)[0], rtol=1e-9, err_msg=name)


def test_cost_of_transport_is_power_over_weight_times_speed_and_nan_without_progress(short_model):
    steady = Simulator(short_model).steady_state(_configs(["XXXXXXXXXXX", "..........X", "..........."]))
    d = short_model.dynamics
    weight = 12 * d.m * d.g  # (N + 1) m g [N]
    assert steady.cost_of_transport[0] == steady.power_w[0] / (weight * steady.velocity[0])
    assert 0.3 < steady.cost_of_transport[0] < 1.0
    assert steady.velocity[1] <= 0 and math.isnan(steady.cost_of_transport[1])
    # nothing active and every idle actuator locked at rest: no motion, no power
    assert steady.velocity[2] == 0 and steady.power_w[2] == steady.dissipation_w[2] == 0.0
    assert math.isnan(steady.cost_of_transport[2])


def test_recorded_power_is_force_times_post_step_rate_and_passive_segments_do_no_work(short_model):
    sim = Simulator(short_model.with_(dynamics={"inactive": "passive"}))
    active = configuration.parse("....XXXXX..", 11)
    traj, steady = sim.trajectory(active)
    assert np.all(traj.power[:, ~active] == 0.0)
    assert np.abs(traj.power[:, active]).max() > 0.01  # watts
    assert steady.abs_power_w[0] >= steady.power_w[0] > 0
