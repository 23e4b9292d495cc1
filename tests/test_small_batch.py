"""The small-batch kernel (body_kernel, batches below engine.SMALL_BATCH) against the batched and reference kernels."""

import numpy as np
import pytest

from wormopt.simulator import engine, kernels
from wormopt.simulator.engine import Simulator

N = 6
MASKED = np.array([False, False, True, False, False, False])
FIELDS = ("velocity", "drift", "power_w", "abs_power_w", "dissipation_w", "cost_of_transport", "cycles")
OPTIONS = {
    "defaults": {},
    "inactive passive": {"dynamics": {"inactive": "passive"}},
    "masked_as passive": {"dynamics": {"masked_as": "passive"}},
    "friction prev": {"dynamics": {"friction_segment": "prev"}},
    "friction mean": {"dynamics": {"friction_segment": "mean"}},
    "phase rank": {"gait": {"phase": "rank"}},
    "idle_gain 0.4": {"dynamics": {"idle_gain": 0.4}},
    "beta 2.5": {"dynamics": {"beta": 2.5}},
}


def configurations(count: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return (rng.random((count, N)) < 0.5) & ~MASKED


def model_with(short_model, option: str, steady: str):
    o = OPTIONS[option]
    # detect needs at least three cycles to judge; fixed is checked over the two-cycle window
    sim = {"steady": steady, **({"warmup_cycles": 2, "measure_cycles": 2} if steady == "detect" else {})}
    return short_model.with_(dynamics={"n_segments": N, **o.get("dynamics", {})}, gait=o.get("gait", {}), sim=sim)


@pytest.mark.parametrize("steady", ["fixed", "detect"])
@pytest.mark.parametrize("option", list(OPTIONS))
def test_small_batches_give_the_batched_kernels_numbers_bitwise(short_model, monkeypatch, option, steady):
    model = model_with(short_model, option, steady)
    configs = configurations(engine.SMALL_BATCH - 1, seed=len(option))
    sim = Simulator(model, MASKED)
    small = sim.steady_state(configs)
    one_by_one = [sim.steady_state(c[None]) for c in configs[:3]]  # a lone configuration, as a sequential search
    monkeypatch.setattr(engine, "SMALL_BATCH", 0)  # every batch through kernels.advance_batch
    batched = Simulator(model, MASKED).steady_state(configs)
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(small, name), getattr(batched, name), err_msg=name)
        np.testing.assert_array_equal([getattr(s, name)[0] for s in one_by_one], getattr(batched, name)[:3])
    assert np.all(np.isfinite(small.velocity)) and np.abs(small.velocity).max() > 1e-3  # something moved
    assert np.all(small.power_w >= 0) and small.power_w.max() > 0


@pytest.mark.parametrize("option", list(OPTIONS))
def test_small_batch_kernel_matches_reference_formulas(short_model, option):
    model = model_with(short_model, option, "fixed")
    sim = Simulator(model, MASKED)
    configs = configurations(2, seed=7)
    fast = sim.steady_state(configs)
    for b, config in enumerate(configs):
        ref = sim.trajectory(config)[1]
        for name in ("velocity", "power_w", "abs_power_w", "dissipation_w"):
            np.testing.assert_allclose(getattr(fast, name)[b], getattr(ref, name)[0], rtol=1e-9, atol=1e-12)


def test_advance_without_energy_leaves_states_and_centroids_as_with_it(short_model, monkeypatch):
    """The small-batch kernel always sums energy into some array; without one, positions and centroids are the same
    as with one, and as the batched kernel's."""
    sim = Simulator(short_model.with_(dynamics={"n_segments": N}), MASKED)
    configs = configurations(3, seed=1)
    marks = np.array([10, 500, 1000])
    runs = []
    for energy in (None, np.zeros((3, kernels.N_ENERGY))):
        x, v = sim.initial_state(3)
        xc = sim.advance(x, v, configs, 0, 1000, marks, energy, 0 if energy is not None else None)
        runs.append((x, v, xc))
    monkeypatch.setattr(engine, "SMALL_BATCH", 0)
    x, v = sim.initial_state(3)
    runs.append((x, v, sim.advance(x, v, configs, 0, 1000, marks)))
    for other in runs[1:]:
        for a, b in zip(runs[0], other):
            np.testing.assert_array_equal(a, b)
    assert np.all(np.diff(runs[0][2], axis=1) != 0)  # the centroid moved between marks


def test_wave_table_grows_and_reads_back_sin_and_cos(short_model):
    sim = Simulator(short_model.with_(dynamics={"n_segments": N}))
    s, c = sim.wave(3, 5)
    t = np.arange(3, 8) * short_model.sim.dt
    np.testing.assert_array_equal(s, np.sin(sim.w * t))
    np.testing.assert_array_equal(c, np.cos(sim.w * t))
    s2, _ = sim.wave(100, 50)  # past the table: it grows, earlier steps unchanged
    np.testing.assert_array_equal(s2, np.sin(sim.w * (np.arange(100, 150) * short_model.sim.dt)))
    np.testing.assert_array_equal(sim.wave(3, 5)[0], s)


def test_small_batch_split_over_threads_gives_the_single_thread_numbers(short_model):
    model = short_model.with_(dynamics={"n_segments": N})
    configs = configurations(5, seed=3)  # two parts on two threads, one part on one
    split = Simulator(model.with_(sim={"threads": 2})).steady_state(configs)
    single = Simulator(model.with_(sim={"threads": 1})).steady_state(configs)
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(split, name), getattr(single, name), err_msg=name)


def test_precompile_runs_every_variant_of_every_kernel_once():
    """``python -m wormopt.simulator.precompile`` (make test runs it beside lint) leaves nothing for a later process
    to compile: in a fresh interpreter its groups reach the batched kernel's four variants (shared or ranked drive,
    energy or not), the body kernel's one and the reference kernel's one."""
    import subprocess
    import sys

    script = (
        "from wormopt.simulator import precompile, kernels, body_kernel\n"
        "for i in range(len(precompile.GROUPS)): precompile.compile_group(i)\n"
        "print(len(kernels.advance_batch.signatures), len(body_kernel.advance_body.signatures),"
        " len(kernels.reference_run.signatures))\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["4", "1", "1"]
