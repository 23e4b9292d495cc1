"""The simulator's Python face: gains per configuration, batched runs, steady state, trajectories.

Shapes: B configurations, N segments, M = N + 1 masses. Configurations are boolean (B, N), head first.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import cache

import numba
import numpy as np

from wormopt.errors import PhysicsError, WormoptError
from wormopt.model import configuration
from wormopt.model.objective import cost_of_transport
from wormopt.model.params import Dynamics, WormModel
from wormopt.simulator import body_kernel, kernels

FRICTION_CODES = {"own": kernels.FRICTION_OWN, "prev": kernels.FRICTION_PREV, "mean": kernels.FRICTION_MEAN}
NO_ENERGY = np.iinfo(np.int64).max  # energy_from that sums no energy
# Batches smaller than this run laid out along the body (body_kernel), larger ones (mass, configuration) in parallel
# chunks (kernels.advance_batch): the same numbers bitwise, so the choice is only one of speed (docs/simulator-speed.md)
SMALL_BATCH = 16


@dataclass(frozen=True)
class SteadyState:
    """Steady state over the measured window (docs/model.md §4 and 9), each (B,).

    velocity [m/s] and drift [m/s]; power_w: mean positive actuator power P+ [W]; abs_power_w: mean absolute
    actuator power |P| [W]; dissipation_w: mean dissipation D in dampers and friction [W]; cost_of_transport:
    P+ / (M g v) [-] with M = (N+1) m, NaN where M g v <= 0 (a worm that does not advance has no cost of transport);
    cycles: gait cycles simulated for each configuration (``sim.steady``: fixed window or detector).
    """

    velocity: np.ndarray
    drift: np.ndarray
    power_w: np.ndarray
    abs_power_w: np.ndarray
    dissipation_w: np.ndarray
    cost_of_transport: np.ndarray
    cycles: np.ndarray


def sim_cycles(model: WormModel) -> int:
    """Gait cycles of the fixed window: warm-up plus measured (docs/model.md §4)."""
    return model.sim.warmup_cycles + model.sim.measure_cycles


def chain_params(d: Dynamics) -> kernels.Chain:
    """The kernels' :data:`kernels.Chain` for these dynamics (no validation: the tests use N = 1 chains)."""
    beta_int = int(d.beta) if float(d.beta).is_integer() and 0 <= d.beta <= 15 else -1
    return kernels.Chain(
        float(d.L0),
        float(d.beta),
        beta_int,
        float(d.m),
        float(d.g),
        float(d.k),
        float(d.c),
        float(d.mu),
        float(d.Kp),
        float(d.Kd),
        FRICTION_CODES[d.friction_segment],
    )


def drive_coefficients(
    a: float, w: float, dphi: float, Kp: float, Kd: float, L0: float, phase: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients [N] of sin(w t) and cos(w t) in the drive, each shaped like ``phase`` (phase indices k_j,
    phi_j = k_j dphi): D_j = Kp a L0 sin(wt - phi_j) + Kd a L0 w cos(wt - phi_j) = sin(wt) s_j + cos(wt) c_j."""
    phi = np.asarray(phase, dtype=np.float64) * dphi
    amp_p, amp_d = Kp * a * L0, Kd * a * L0 * w
    drive_sin = np.ascontiguousarray(amp_p * np.cos(phi) + amp_d * np.sin(phi))
    drive_cos = np.ascontiguousarray(amp_d * np.cos(phi) - amp_p * np.sin(phi))
    return drive_sin, drive_cos


def drive_params(a: float, w: float, dphi: float, Kp: float, Kd: float, L0: float, n_segments: int) -> kernels.Drive:
    """The kernels' :data:`kernels.Drive` with phi_j = (j-1) dphi (gait.phase=index)."""
    drive_sin, drive_cos = drive_coefficients(a, w, dphi, Kp, Kd, L0, np.arange(n_segments))
    return kernels.Drive(float(a), float(w), float(dphi), drive_sin, drive_cos)


def step_params(
    dt: float,
    step0: int,
    n_steps: int,
    marks: np.ndarray | None,
    energy_from: int | None,
    wave: tuple[np.ndarray, np.ndarray] | None = None,
) -> kernels.Steps:
    """The kernels' :data:`kernels.Steps`; energy_from None sums no energy. wave: the steps' (sin(w t), cos(w t)),
    which the fast kernels need (:meth:`Simulator.wave`); None leaves them empty (enough for the reference kernel)."""
    marks = np.zeros(0, dtype=np.int64) if marks is None else np.asarray(marks, dtype=np.int64)
    start = NO_ENERGY if energy_from is None else int(energy_from)
    sin_wt, cos_wt = (np.zeros(0), np.zeros(0)) if wave is None else wave
    return kernels.Steps(float(dt), int(step0), int(n_steps), marks, start, sin_wt, cos_wt)


def recording(n_segments: int, n_rec: int, stride: int = 1) -> kernels.Recording:
    """Zeroed :data:`kernels.Recording` buffers of n_rec rows for a chain of n_segments (n_rec = 0 records nothing)."""
    n, M = n_segments, n_segments + 1
    return kernels.Recording(
        int(stride),
        np.zeros((n_rec, M)),
        np.zeros((n_rec, M)),
        np.zeros((n_rec, n)),
        np.zeros((n_rec, n)),
        np.zeros((n_rec, n)),
        np.zeros((n_rec, n)),
        np.zeros((n_rec, M)),
        np.zeros((n_rec, M), dtype=np.bool_),
        np.zeros((n_rec, n)),
    )


@dataclass(frozen=True)
class Trajectory:
    """Samples of one run every ``1/rate`` seconds; row r is the state at ``time[r]``.

    time (R,) [s]; x, v (R, M) [m], [m/s]; length, target (R, N) [m]; S (R, N) radial factor [-];
    actuator (R, N) actuator force Fd [N]; friction (R, M) applied friction Ff [N] (positive opposes +x
    motion, including static friction while stuck); stick (R, M) whether the mass is at rest after the step;
    power (R, N) actuator power Fd_j l_j' [W] with the post-step rate l_j' (docs/model.md §9).
    """

    active: np.ndarray
    time: np.ndarray
    x: np.ndarray
    v: np.ndarray
    length: np.ndarray
    target: np.ndarray
    S: np.ndarray
    actuator: np.ndarray
    friction: np.ndarray
    stick: np.ndarray
    power: np.ndarray


@cache
def _pool(threads: int, pid: int) -> ThreadPoolExecutor:
    """Worker threads for the small-batch kernel, a batch of a few configurations split into one part per thread
    (per process: a forked child does not inherit the parent's threads)."""
    return ThreadPoolExecutor(threads, thread_name_prefix="wormopt-sim")


class Simulator:
    """Runs docs/model.md's worm for many configurations at once.

    ``masked`` (N,) booleans marks unavailable segments: they are never active and behave as
    ``dynamics.masked_as`` says.
    """

    def __init__(self, model: WormModel, masked: np.ndarray | None = None) -> None:
        self.model = model
        n = model.n
        self.masked = np.zeros(n, dtype=bool) if masked is None else np.asarray(masked, dtype=bool)
        if self.masked.shape != (n,):
            raise ValueError(f"masked must have shape ({n},), got {self.masked.shape}")
        d, gait = model.dynamics, model.gait
        self.w = 2.0 * math.pi * gait.f
        self.dphi = gait.phase_step(n)
        self.chain = chain_params(d)
        self.beta_int = self.chain.beta_int
        # gain g_j of each segment's actuator when not activated: passive segments have none (g = 0), locked ones
        # dynamics.idle_gain (docs/model.md §8); inactive=passive and masked_as=passive override idle_gain
        self.idle = np.full(n, 0.0 if d.inactive == "passive" else float(d.idle_gain))
        if d.masked_as == "passive":
            self.idle[self.masked] = 0.0
        self.drive = drive_params(gait.a, self.w, self.dphi, d.Kp, d.Kd, d.L0, n)
        self._wave = (np.zeros(0), np.zeros(0))  # sin(w t_n), cos(w t_n) of global steps 0.., grown on demand

    def wave(self, step0: int, n_steps: int) -> tuple[np.ndarray, np.ndarray]:
        """sin(w t_n) and cos(w t_n) of the global steps step0 .. step0 + n_steps - 1 (:func:`kernels.drive_wave`),
        kept for the next call: a sequential search simulates the same steps for every configuration it asks for."""
        end = step0 + n_steps
        if end > self._wave[0].size:
            self._wave = kernels.drive_wave(self.w, self.model.sim.dt, 0, max(end, 2 * self._wave[0].size))
        return self._wave[0][step0:end], self._wave[1][step0:end]

    def ranked_drive(self, active: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """Per-configuration drive coefficients (B, N) each for gait.phase=rank, None for index (shared drive)."""
        if self.model.gait.phase != "rank":
            return None
        d, gait = self.model.dynamics, self.model.gait
        return drive_coefficients(gait.a, self.w, self.dphi, d.Kp, d.Kd, d.L0, self.phase_index(active))

    def phase_index(self, active: np.ndarray) -> np.ndarray:
        """Phase indices k_j (phi_j = k_j dphi) of configurations (B, N) -> (B, N) int (docs/model.md §2 and 8)."""
        active = np.atleast_2d(active)
        if self.model.gait.phase == "rank":
            return np.maximum(np.cumsum(active, axis=1) - 1, 0)  # rank among active segments, head first
        return np.broadcast_to(np.arange(self.model.n), active.shape).copy()

    # -- building blocks -------------------------------------------------------------------
    def check(self, active: np.ndarray) -> np.ndarray:
        active = np.atleast_2d(np.asarray(active, dtype=bool))
        if active.shape[1] != self.model.n:
            raise ValueError(f"configurations must have {self.model.n} segments, got {active.shape[1]}")
        if np.any(active & self.masked):
            raise WormoptError("a configuration activates a masked segment")
        return active

    def gains(self, active: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-segment stiffness K [N/m], damping C [N s/m] and drive gain G, each (B, N)."""
        d = self.model.dynamics
        engaged = np.where(active, 1.0, self.idle)  # PD gain: full when active, g_j when idle
        K = d.k + d.Kp * engaged
        C = d.c + d.Kd * engaged
        return K.astype(np.float64), C.astype(np.float64), active.astype(np.float64)

    def initial_state(self, batch: int) -> tuple[np.ndarray, np.ndarray]:
        """x_i(0) = -(i-1) L0, v = 0; each (B, M)."""
        x0 = -np.arange(self.model.n + 1) * self.model.dynamics.L0
        return np.tile(x0, (batch, 1)), np.zeros((batch, self.model.n + 1))

    def advance(
        self,
        x: np.ndarray,
        v: np.ndarray,
        active: np.ndarray,
        step0: int,
        n_steps: int,
        marks: np.ndarray | None = None,
        energy: np.ndarray | None = None,
        energy_from: int | None = None,
    ) -> np.ndarray:
        """Advance (B, M) states in place by ``n_steps`` from global step ``step0``.

        Returns the centroid [m] after each step count in ``marks`` (1..n_steps), (B, len(marks)).
        ``energy`` (B, kernels.N_ENERGY), if given, gains the energy sums [W * steps] of the global steps
        ``>= energy_from`` (columns kernels.E_POS, E_ABS, E_DAMP, E_FRIC; see :mod:`kernels`).
        Raises :class:`PhysicsError` if a segment collapses or the state stops being finite.
        """
        active = self.check(active)
        d, sim = self.model.dynamics, self.model.sim
        wave = self.wave(step0, n_steps)
        steps = step_params(sim.dt, step0, n_steps, marks, energy_from if energy is not None else None, wave)
        B = active.shape[0]
        out = kernels.BatchOut(np.zeros((B, steps.marks.size)), np.full(B, np.inf))
        K, C, G = self.gains(active)
        ranked = self.ranked_drive(active)
        x0, v0 = x.copy(), v.copy()
        cores = numba.config.NUMBA_NUM_THREADS  # set at import
        threads = cores if sim.threads is None else min(sim.threads, cores)
        numba.set_num_threads(threads)
        if B < SMALL_BATCH:
            self._advance_small(x, v, K, C, G, steps, out, ranked, energy, threads)
        else:
            kernels.advance_batch(x, v, K, C, G, self.chain, self.drive, steps, out, ranked, energy)
        xc, lmin = out.xc, out.lmin
        bad = (lmin <= kernels.COLLAPSE_FRACTION * d.L0) | ~np.isfinite(x).all(axis=1) | ~np.isfinite(v).all(axis=1)
        if bad.any():
            b = int(np.flatnonzero(bad)[0])
            self._explain_failure(x0[b], v0[b], active[b], step0, n_steps)
        return xc

    def _advance_small(self, x, v, K, C, G, steps, out, ranked, energy, threads: int) -> None:
        """:func:`body_kernel.advance_body` on (B, .) rows in place, one part per thread (the kernel frees the GIL)."""
        B = x.shape[0]
        # one compiled variant: the drive's rows per configuration, and energy sums that may sum nothing
        rows = ranked or (np.tile(self.drive.drive_sin, (B, 1)), np.tile(self.drive.drive_cos, (B, 1)))
        sums = np.zeros((B, kernels.N_ENERGY)) if energy is None else energy

        def part(lo: int, hi: int) -> None:  # rows lo..hi-1, through views
            o = kernels.BatchOut(out.xc[lo:hi], out.lmin[lo:hi])
            args = (x[lo:hi], v[lo:hi], K[lo:hi], C[lo:hi], G[lo:hi], self.chain, steps, o)
            body_kernel.advance_body(*args, rows[0][lo:hi], rows[1][lo:hi], sums[lo:hi])

        cuts = np.linspace(0, B, min(threads, B) + 1).astype(int)
        if cuts.size == 2:
            part(0, B)  # a lone configuration: no thread hand-off
            return
        pool = _pool(threads, os.getpid())
        for f in [pool.submit(part, lo, hi) for lo, hi in zip(cuts[:-1], cuts[1:])]:
            f.result()

    def _explain_failure(self, x, v, active, step0, n_steps) -> None:
        """Re-run one failed configuration with the reference kernel to say where and when it failed."""
        status, segment, step, _, _, _ = self.reference(x.copy(), v.copy(), active, step0, n_steps)
        self._raise(status, segment, step, active)

    def _raise(self, status: int, segment: int, step: int, active: np.ndarray) -> None:
        d, sim = self.model.dynamics, self.model.sim
        what = configuration.format(active)
        if status == kernels.COLLAPSED:
            raise PhysicsError(
                f"segment {segment} collapsed (length <= {kernels.COLLAPSE_FRACTION:g} L0) at t={step * sim.dt:.4f} s "
                f"in configuration {what}: L0={d.L0:g} k={d.k:g} Kp={d.Kp:g} Kd={d.Kd:g} mu={d.mu:g} "
                f"beta={d.beta:g} a={self.model.gait.a:g} f={self.model.gait.f:g}; use gentler gait or stiffer segments"
            )
        raise PhysicsError(
            f"the state diverged in configuration {what}: sim.dt={sim.dt:g} is too large for these gains"
        )

    def reference(self, x, v, active, step0, n_steps, marks=None, stride=1, n_rec=0, energy_from=None):
        """Run :func:`kernels.reference_run` on one state x, v (M,) in place.

        Returns (status, segment, step, centroid at marks (len(marks),), recordings dict, energy sums (N_ENERGY,)).
        """
        active = np.asarray(active, dtype=np.bool_)
        steps = step_params(self.model.sim.dt, step0, n_steps, marks, energy_from)
        xc = np.zeros(steps.marks.size)
        energy = np.zeros(kernels.N_ENERGY)
        rec = recording(self.model.n, n_rec, stride)
        phase = self.phase_index(active)[0].astype(np.int64)
        status, segment, step = kernels.reference_run(
            x, v, active, self.idle, phase, self.chain, self.drive, steps, xc, energy, rec
        )
        names = dict(
            x=rec.x,
            v=rec.v,
            length=rec.length,
            target=rec.target,
            S=rec.S,
            actuator=rec.fd,
            friction=rec.ff,
            stick=rec.stick,
            power=rec.power,
        )
        return status, segment, step, xc, names, energy

    # -- what users call -------------------------------------------------------------------
    def measurement_marks(self) -> tuple[int, int, int]:
        """Step counts of the measured window's start, middle and end (docs/model.md §4)."""
        sim = self.model.sim
        start = self.model.steps(sim.warmup_cycles)
        mid = self.model.steps(sim.warmup_cycles + sim.measure_cycles / 2)
        end = self.model.steps(sim.warmup_cycles + sim.measure_cycles)
        return start, mid, end

    def steady_state(self, active: np.ndarray) -> SteadyState:
        """Steady state of each configuration (B, N) -> :class:`SteadyState` of (B,) arrays.

        ``sim.steady=fixed`` (default): docs/model.md §4's fixed window; ``detect``: the per-configuration detector of
        :mod:`wormopt.simulator.steady`, which stops each configuration once its cycle velocity has settled.
        """
        active = self.check(active)
        if self.model.sim.steady == "detect":
            from wormopt.simulator.steady import detect_steady_state  # it builds on this class

            return detect_steady_state(self, active)
        x, v = self.initial_state(active.shape[0])
        start, _, end = self.measurement_marks()
        energy = np.zeros((active.shape[0], kernels.N_ENERGY))
        xc = self.advance(x, v, active, 0, end, self._marks(), energy=energy, energy_from=start)
        return self._window(xc, energy)

    def _marks(self) -> np.ndarray:
        # the kernel records after steps 1..n; a window starting at step 0 uses the initial centroid
        return np.array([max(s, 1) for s in self.measurement_marks()], dtype=np.int64)

    def _window(self, xc: np.ndarray, energy: np.ndarray) -> SteadyState:
        start, mid, end = self.measurement_marks()
        dt = self.model.sim.dt
        if start == 0:
            xc = xc.copy()
            xc[:, 0] = -self.model.n * self.model.dynamics.L0 / 2  # centroid of the initial state
        vel = (xc[:, 2] - xc[:, 0]) / ((end - start) * dt)
        first = (xc[:, 1] - xc[:, 0]) / ((mid - start) * dt)
        last = (xc[:, 2] - xc[:, 1]) / ((end - mid) * dt)
        cycles = np.full(vel.shape, float(sim_cycles(self.model)))
        return self.summarise(vel, np.abs(last - first), energy, np.full(vel.shape, end - start), cycles)

    def summarise(
        self, vel: np.ndarray, drift: np.ndarray, energy: np.ndarray, n_steps: np.ndarray, cycles: np.ndarray
    ) -> SteadyState:
        """SteadyState from (B,) velocity and drift [m/s], (B, N_ENERGY) energy sums over n_steps (B,) steps."""
        power = energy[:, kernels.E_POS] / n_steps
        d = self.model.dynamics
        cot = cost_of_transport(power, vel, (self.model.n + 1) * d.m, d.g)
        return SteadyState(
            vel,
            drift,
            power,
            energy[:, kernels.E_ABS] / n_steps,
            (energy[:, kernels.E_DAMP] + energy[:, kernels.E_FRIC]) / n_steps,
            cot,
            cycles,
        )

    def trajectory(self, active: np.ndarray) -> tuple[Trajectory, SteadyState]:
        """Record one configuration (N,) at ``sim.trajectory_hz`` with the reference kernel."""
        active = self.check(active)[0]
        sim = self.model.sim
        end = self.measurement_marks()[2]
        stride = max(1, int(round(1.0 / (sim.trajectory_hz * sim.dt))))
        n_rec = -(-end // stride)
        start = self.measurement_marks()[0]
        x, v = self.initial_state(1)
        status, segment, step, xc, rec, energy = self.reference(
            x[0], v[0], active, 0, end, self._marks(), stride, n_rec, energy_from=start
        )
        if status != kernels.OK or not np.isfinite(x).all():
            self._raise(status, segment, step, active)
        steady = self._window(xc[None, :], energy[None, :])
        traj = Trajectory(active=active, time=np.arange(n_rec) * stride * sim.dt, **rec)
        return traj, steady
