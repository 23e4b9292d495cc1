"""A cheaper steady state: a per-configuration detector on the per-cycle centroid displacement.

Every configuration runs cycle by cycle (cycle c spans steps ``steps(c) .. steps(c+1)``). Its cycle velocity
``v_c`` is the centroid displacement over the cycle divided by the cycle's duration. After cycle c >= 2 a
configuration stops when both of the last two changes are small:

    |v_c - v_{c-1}| <= rtol |vbar| + atol  and  |v_{c-1} - v_{c-2}| <= rtol |vbar| + atol,  vbar = (v_c + v_{c-1})/2

and its steady state is measured over its last two cycles (velocity vbar, drift |v_c - v_{c-1}|, energy over both
cycles). Two cycles, not one: the period is not a whole number of steps, so single cycles alternate between two step
counts and a stick-slip worm's v_c alternates with them. Two changes, not one: a slowly settling configuration can
show one small change early. A configuration that has not settled when the fixed window (docs/model.md §4:
warm-up + measured cycles) is complete gets the fixed window's numbers, so the fixed window stays the reference.
"""

from __future__ import annotations

import numpy as np

from wormopt.simulator import kernels
from wormopt.simulator.engine import Simulator, SteadyState, sim_cycles


def detect_steady_state(sim: Simulator, active: np.ndarray) -> SteadyState:
    """Steady state of configurations (B, N) with the detector; ``cycles`` (B,) says how many cycles each ran."""
    model = sim.model
    total = sim_cycles(model)
    B = active.shape[0]
    ends = np.array([model.steps(c) for c in range(total + 1)], dtype=np.int64)  # cycle boundaries [steps]
    start, mid, end = sim.measurement_marks()
    rtol, atol, dt = model.sim.steady_rtol, model.sim.steady_atol, model.sim.dt
    x, v = sim.initial_state(B)
    xc = np.zeros((B, total + 1))  # centroid at each cycle boundary [m]
    xc[:, 0] = x[0].mean()
    xc_mid = np.zeros(B)  # centroid at the fixed window's middle, for the configurations that reach it
    energy = np.zeros((B, total, kernels.N_ENERGY))  # per-cycle energy sums
    cycles = np.full(B, float(total))
    out = {name: np.zeros(B) for name in ("velocity", "drift")}
    window_energy = np.zeros((B, kernels.N_ENERGY))
    window_steps = np.zeros(B)
    live = np.arange(B)
    first_summed = min(1, model.sim.warmup_cycles)  # the first cycle whose energy a window can hold
    for c in range(total):
        n0, n1 = int(ends[c]), int(ends[c + 1])
        marks = [n1 - n0] if not (n0 < mid < n1) else [mid - n0, n1 - n0]
        xs, vs, e = x[live], v[live], np.zeros((live.size, kernels.N_ENERGY))
        # a window is two cycles ending at c >= 2, or the fixed window: cycle 0 needs energy sums only when the
        # fixed window starts there. The kernel runs faster without them, with bitwise the same positions; summing
        # from the cycle's end (none) rather than passing no array keeps to one compiled variant (a second one
        # costs about 0.1 s to load from numba's cache).
        energy_from = n0 if c >= first_summed else n1
        got = sim.advance(xs, vs, active[live], n0, n1 - n0, np.array(marks, dtype=np.int64), e, energy_from)
        x[live], v[live] = xs, vs
        xc[live, c + 1] = got[:, -1]
        if len(marks) == 2:
            xc_mid[live] = got[:, 0]
        energy[live, c] = e
        if c < 2 or c + 1 >= total:
            continue  # too few cycles to judge, or the fixed window is complete anyway
        cyc = [(xc[live, k + 1] - xc[live, k]) / ((ends[k + 1] - ends[k]) * dt) for k in (c - 2, c - 1, c)]
        mean2 = (xc[live, c + 1] - xc[live, c - 1]) / ((ends[c + 1] - ends[c - 1]) * dt)  # last two cycles
        bound = rtol * np.abs(mean2) + atol
        settled = (np.abs(cyc[2] - cyc[1]) <= bound) & (np.abs(cyc[1] - cyc[0]) <= bound)
        stop = live[settled]
        out["velocity"][stop] = mean2[settled]
        out["drift"][stop] = np.abs(cyc[2] - cyc[1])[settled]
        window_energy[stop] = energy[stop, c - 1] + energy[stop, c]
        window_steps[stop] = ends[c + 1] - ends[c - 1]
        cycles[stop] = c + 1
        live = live[~settled]
        if live.size == 0:
            break
    if live.size:
        # not settled within the fixed window: its numbers, as sim.steady=fixed computes them
        xc_start, xc_end = xc[live, model.sim.warmup_cycles], xc[live, total]
        if mid in ends:  # an even number of measured cycles: the middle is a cycle boundary
            xc_mid[live] = xc[live, int(np.flatnonzero(ends == mid)[0])]
        out["velocity"][live] = (xc_end - xc_start) / ((end - start) * dt)
        first = (xc_mid[live] - xc_start) / ((mid - start) * dt)
        last = (xc_end - xc_mid[live]) / ((end - mid) * dt)
        out["drift"][live] = np.abs(last - first)
        window_energy[live] = energy[live, model.sim.warmup_cycles :].sum(axis=1)
        window_steps[live] = end - start
    return sim.summarise(out["velocity"], out["drift"], window_energy, window_steps, cycles)
