"""docs/model.md §8's options: defaults change nothing, both kernels agree, limits and symmetries hold."""

import math

import numpy as np
import pytest

from wormopt.errors import PhysicsError
from wormopt.model import configuration
from wormopt.model.configuration import enumerate_configs
from wormopt.simulator.engine import Simulator

GOLDEN = ["XXXXXXXXXXX", "....XXXXX..", "X.X.X.X.X.X", "..........X", ".XX..XXX.X."]
# velocities [m/s] of GOLDEN with short_model, written by the simulator before the options existed (float.hex)
BEFORE = {
    "locked": ["0x1.f1393b5001974p-4", "0x1.050ca3a3bea8ap-4", "0x1.6c49e4ae0cda3p-5", "-0x1.72cb6702b7073p-19"],
    "passive": ["0x1.f1393b5001974p-4", "-0x1.0511eccfed575p-5", "0x1.410a5b0795775p-5", "0x1.5e45e8945d1dcp-16"],
}


def _configs(rows: list[str]) -> np.ndarray:
    return np.array([configuration.parse(c, len(c)) for c in rows])


@pytest.mark.parametrize("inactive", ["locked", "passive"])
def test_options_at_their_defaults_give_the_velocities_of_before_bitwise(short_model, inactive):
    explicit = short_model.with_(
        dynamics={"inactive": inactive, "friction_segment": "own", "idle_gain": 1.0}, gait={"phase": "index"}
    )
    velocity = Simulator(explicit).steady_state(_configs(GOLDEN[:4])).velocity
    assert [float(v).hex() for v in velocity] == BEFORE[inactive]


@pytest.mark.parametrize(
    "dynamics, gait",
    [
        ({"friction_segment": "prev"}, {}),
        ({"friction_segment": "mean"}, {}),
        ({"friction_segment": "mean", "beta": 2.5}, {}),  # the non-integer power path
        ({}, {"phase": "rank"}),
        ({"idle_gain": 0.4}, {}),
        ({"idle_gain": 0.4, "friction_segment": "prev"}, {"phase": "rank"}),
    ],
)
def test_reference_and_batched_kernels_agree_on_each_option(short_model, dynamics, gait):
    sim = Simulator(short_model.with_(dynamics=dynamics, gait=gait))
    configs = _configs(GOLDEN)
    fast = sim.steady_state(configs)
    for b, active in enumerate(configs):
        ref = sim.trajectory(active)[1]
        np.testing.assert_allclose(fast.velocity[b], ref.velocity[0], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(fast.power_w[b], ref.power_w[0], rtol=1e-9)


def test_the_options_change_the_numbers(short_model):
    """Each option is wired through: off its default the full-activation velocity moves."""
    active = _configs(["XXXX.XXX.XX"])
    base = Simulator(short_model).steady_state(active).velocity[0]
    for dynamics, gait in (
        ({"friction_segment": "prev"}, {}),
        ({"friction_segment": "mean"}, {}),
        ({}, {"phase": "rank"}),
    ):
        assert Simulator(short_model.with_(dynamics=dynamics, gait=gait)).steady_state(active).velocity[0] != base
    assert Simulator(short_model.with_(dynamics={"idle_gain": 0.5})).steady_state(active).velocity[0] != base


def test_idle_gain_zero_is_passive_and_one_is_locked(short_model):
    configs = enumerate_configs(11, budget=4)[::9]
    passive = Simulator(short_model.with_(dynamics={"inactive": "passive"})).steady_state(configs).velocity
    zero = Simulator(short_model.with_(dynamics={"idle_gain": 0.0})).steady_state(configs).velocity
    np.testing.assert_allclose(zero, passive, rtol=0, atol=1e-12)
    locked = Simulator(short_model).steady_state(configs).velocity
    one = Simulator(short_model.with_(dynamics={"idle_gain": 1.0})).steady_state(configs).velocity
    np.testing.assert_array_equal(one, locked)
    # inactive=passive means g = 0 whatever idle_gain says
    both = Simulator(short_model.with_(dynamics={"inactive": "passive", "idle_gain": 0.7})).steady_state(configs)
    np.testing.assert_array_equal(both.velocity, passive)


def test_masked_as_passive_zeroes_the_idle_gain_of_masked_segments_only(short_model):
    masked = np.zeros(11, bool)
    masked[[5, 6]] = True
    sim = Simulator(short_model.with_(dynamics={"masked_as": "passive", "idle_gain": 0.3}), masked)
    np.testing.assert_array_equal(sim.idle, np.where(masked, 0.0, 0.3))


def test_rank_phase_with_every_segment_active_is_the_index_phase(short_model):
    full = np.ones((1, 11), bool)
    index = Simulator(short_model).steady_state(full).velocity
    rank = Simulator(short_model.with_(gait={"phase": "rank"})).steady_state(full).velocity
    np.testing.assert_array_equal(rank, index)


def test_rank_phase_counts_active_segments_only(short_model):
    sim = Simulator(short_model.with_(gait={"phase": "rank"}))
    ranks = sim.phase_index(_configs(["X..XX.X....", ".........XX"]))
    active = _configs(["X..XX.X....", ".........XX"])
    assert ranks[0][active[0]].tolist() == [0, 1, 2, 3] and ranks[1][active[1]].tolist() == [0, 1]


@pytest.mark.parametrize("friction, mirrored", [("own", "prev"), ("mean", "mean")])
def test_mirrored_worm_swaps_own_and_prev_friction_and_reverses_velocity(short_model, friction, mirrored):
    """Reflect the worm head to tail: mass i's own (rear) segment becomes its front one, so `own` maps to `prev`
    (and `mean` to itself). With dphi = 2 pi / (N - 1) the reflected wave -dphi has the same phases up to 2 pi, so
    the reflected configuration under the mirrored option crawls at exactly minus the velocity, up to rounding."""
    n = 5
    dphi = 2 * math.pi / (n - 1)
    model = short_model.with_(dynamics={"n_segments": n, "friction_segment": friction}, gait={"dphi": dphi})
    other = short_model.with_(dynamics={"n_segments": n, "friction_segment": mirrored}, gait={"dphi": -dphi})
    configs = enumerate_configs(n)
    v = Simulator(model).steady_state(configs).velocity
    v_mirror = Simulator(other).steady_state(configs[:, ::-1].copy()).velocity
    assert np.abs(v).max() > 0.02  # the check is not vacuous
    np.testing.assert_allclose(v_mirror, -v, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize(
    "section, key, value, allowed",
    [
        ("dynamics", "friction_segment", "next", "own or prev or mean"),
        ("dynamics", "idle_gain", 1.5, "[0, 1]"),
        ("dynamics", "idle_gain", float("nan"), "[0, 1]"),
        ("gait", "phase", "ranked", "index or rank"),
    ],
)
def test_bad_option_values_fail_in_one_line(short_model, section, key, value, allowed):
    with pytest.raises(PhysicsError) as err:
        short_model.with_(**{section: {key: value}})
    message = str(err.value)
    assert f"{section}.{key}={value!r}" in message and allowed in message and "\n" not in message
