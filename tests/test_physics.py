"""The simulator against closed forms and docs/model.md's reference numbers."""

import math

import numpy as np
import pytest

from wormopt.model.configuration import enumerate_configs
from wormopt.model.params import Dynamics
from wormopt.simulator import engine, kernels
from wormopt.simulator.engine import Simulator


def test_full_activation_speed_is_model_md_value(model):
    v = Simulator(model).steady_state(np.ones((1, 11), bool))
    assert v.velocity[0] == pytest.approx(0.1214, rel=0.005)
    assert v.drift[0] < 1e-6  # steady: both halves of the window agree


def test_chain_without_active_actuator_stays_at_rest(short_model):
    for inactive in ("locked", "passive"):
        m = short_model.with_(dynamics={"inactive": inactive})
        sim = Simulator(m)
        x, v = sim.initial_state(1)
        x0 = x.copy()
        sim.advance(x, v, np.zeros((1, 11), bool), 0, 5000)
        np.testing.assert_array_equal(x, x0)
        np.testing.assert_array_equal(v, 0.0)


def test_rigid_slide_stops_after_v0_over_mu_g(short_model):
    """Every mass moving at v0, segments at rest length: the chain slides as one body under mu m g."""
    sim = Simulator(short_model)
    d, dt = short_model.dynamics, short_model.sim.dt
    v0 = 0.05
    stop = v0 / (d.mu * d.g)  # 12.76 ms
    x, v = sim.initial_state(1)
    v[:] = v0
    x_start = x.copy()
    n_before = int(stop / dt) - 1
    sim.advance(x, v, np.zeros((1, 11), bool), 0, n_before)
    assert np.all(v > 0)
    np.testing.assert_allclose(v, v0 - n_before * dt * d.mu * d.g, rtol=1e-9)
    sim.advance(x, v, np.zeros((1, 11), bool), n_before, 3)
    np.testing.assert_array_equal(v, 0.0)
    # distance v0^2 / (2 mu g) up to one step of the discretisation
    travelled = x - x_start
    assert travelled == pytest.approx(np.full_like(travelled, v0**2 / (2 * d.mu * d.g)), abs=v0 * dt)


def _two_mass_run(k, m, stretch, n_steps, dt):
    """One spring (N = 1) through the reference kernel, mu = 0, no damping, no actuator force."""
    x = np.array([stretch, -0.0385])
    v = np.zeros(2)
    chain = engine.chain_params(Dynamics(n_segments=1, k=k, m=m, c=0.0, mu=0.0, Kp=0.0, Kd=0.0, inactive="passive"))
    drive = engine.drive_params(0.3, 1.0, 0.0, 0.0, 0.0, 0.0385, 1)
    steps = engine.step_params(dt, 0, n_steps, None, None)
    rec = engine.recording(1, n_steps)
    status, _, _ = kernels.reference_run(
        x,
        v,
        np.zeros(1, np.bool_),
        np.zeros(1),
        np.zeros(1, np.int64),
        chain,
        drive,
        steps,
        np.zeros(0),
        np.zeros(4),
        rec,
    )
    assert status == kernels.OK
    return rec.x, rec.v, rec.length[:, 0]


def test_two_masses_on_a_spring_oscillate_at_sqrt_2k_over_m():
    k, m, dt = 205.0, 0.07, 1e-5
    omega = math.sqrt(2 * k / m)  # reduced mass m/2
    _, _, length = _two_mass_run(k, m, 0.004, 40000, dt)
    d = length - 0.0385
    crossings = np.flatnonzero(np.diff(np.sign(d)) != 0)
    # linear interpolation of each zero crossing, then the mean half-period
    t = (crossings + d[crossings] / (d[crossings] - d[crossings + 1])) * dt
    period = 2 * np.mean(np.diff(t))
    assert period == pytest.approx(2 * math.pi / omega, rel=1e-4)
    assert np.max(np.abs(d)) == pytest.approx(0.004, rel=1e-3)  # amplitude kept: no numerical damping


def test_energy_is_conserved_without_friction_and_damping(short_model):
    m = short_model.with_(dynamics={"mu": 0.0, "c": 0.0, "Kd": 0.0}, sim={"dt": 1e-5})
    sim = Simulator(m)
    d = m.dynamics
    x, v = sim.initial_state(1)
    x[0, 0] += 0.003  # stretch the head segment, release
    rec_x, rec_v = [], []
    for step in range(10000):
        sim.advance(x, v, np.zeros((1, 11), bool), step, 1)
        rec_x.append(x[0].copy())
        rec_v.append(v[0].copy())
    xs, vs = np.array(rec_x), np.array(rec_v)
    # semi-implicit Euler conserves the energy with the half-step velocity average: use v at mid-steps
    vmid = 0.5 * (vs[1:] + vs[:-1])
    stretch = -np.diff(xs[1:], axis=1) - d.L0
    energy = 0.5 * d.m * np.sum(vmid**2, axis=1) + 0.5 * (d.k + d.Kp) * np.sum(stretch**2, axis=1)
    e0 = 0.5 * (d.k + d.Kp) * 0.003**2
    assert np.abs(energy / e0 - 1).max() < 5e-3  # bounded oscillation of the discrete energy
    assert abs(energy[-1000:].mean() / energy[:1000].mean() - 1) < 1e-3  # and no drift


def test_dt_convergence_every_configuration(model, full_oracle):
    """dt = 1e-4 against 2.5e-5: within 0.5 % (plus 3e-5 m/s for speeds near zero)."""
    configs, coarse = full_oracle.config.active(), full_oracle.velocity_mps
    assert len(np.unique(configs, axis=0)) == 2048
    fine = Simulator(model.with_(sim={"dt": 2.5e-5})).steady_state(configs).velocity
    assert np.all(np.abs(coarse - fine) <= 0.005 * np.abs(fine) + 3e-5)
    fast = np.abs(fine) > 0.01
    assert fast.sum() > 1700 and np.max(np.abs(coarse - fine)[fast] / np.abs(fine[fast])) < 0.005


def test_negative_phase_difference_reverses_travel(model):
    forward = Simulator(model).steady_state(np.ones((1, 11), bool)).velocity[0]
    backward = Simulator(model.with_(gait={"dphi": -2 * math.pi / 11})).steady_state(np.ones((1, 11), bool)).velocity[0]
    assert forward > 0.1 and backward < -0.1


def test_batched_kernel_matches_reference_formulas(short_model):
    rng = np.random.default_rng(0)
    configs = rng.random((40, 11)) < 0.5
    for inactive in ("locked", "passive"):
        sim = Simulator(short_model.with_(dynamics={"inactive": inactive}))
        fast = sim.steady_state(configs).velocity
        ref = np.array([sim.trajectory(c)[1].velocity[0] for c in configs[:8]])
        np.testing.assert_allclose(fast[:8], ref, rtol=1e-9, atol=1e-12)


def test_results_do_not_depend_on_batch_or_threads(short_model):
    configs = enumerate_configs(11, budget=3)[:70]
    many = Simulator(short_model).steady_state(configs).velocity
    one_by_one = np.array([Simulator(short_model).steady_state(c[None]).velocity[0] for c in configs[:5]])
    single_thread = Simulator(short_model.with_(sim={"threads": 1})).steady_state(configs).velocity
    np.testing.assert_array_equal(many[:5], one_by_one)
    np.testing.assert_array_equal(many, single_thread)


def test_non_integer_beta_uses_the_general_power(short_model):
    sim_int = Simulator(short_model.with_(dynamics={"beta": 5.0}))
    sim_frac = Simulator(short_model.with_(dynamics={"beta": 5.0 + 1e-12}))
    assert sim_frac.beta_int == -1 and sim_int.beta_int == 5
    a = sim_int.steady_state(np.ones((1, 11), bool)).velocity
    b = sim_frac.steady_state(np.ones((1, 11), bool)).velocity
    np.testing.assert_allclose(a, b, rtol=1e-8)
    c = Simulator(short_model.with_(dynamics={"beta": 2.5})).steady_state(np.ones((1, 11), bool)).velocity
    ref = Simulator(short_model.with_(dynamics={"beta": 2.5})).trajectory(np.ones(11, bool))[1].velocity
    np.testing.assert_allclose(c, ref, rtol=1e-9)


def test_masked_passive_segment_differs_from_locked(short_model):
    masked = np.zeros(11, bool)
    masked[[5, 6]] = True
    config = ~masked
    locked = Simulator(short_model, masked).steady_state(config[None]).velocity[0]
    failed = (
        Simulator(short_model.with_(dynamics={"masked_as": "passive"}), masked).steady_state(config[None]).velocity[0]
    )
    assert locked != failed and locked > 0 and failed > 0


def test_smaller_worms_run(short_model):
    for n in (2, 3, 5):
        m = short_model.with_(dynamics={"n_segments": n})
        v = Simulator(m).steady_state(enumerate_configs(n)).velocity
        assert v.shape == (2**n,) and np.all(np.isfinite(v))
        assert v[0] == 0.0  # nothing active, nothing moves
