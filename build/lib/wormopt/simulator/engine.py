"""The simulator's Python face: gains per configuration, batched runs, steady state, trajectories.

Shapes: B configurations, N segments, M = N + 1 masses. Configurations are boolean (B, N), head first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from wormopt.errors import PhysicsError, WormoptError
from wormopt.model import configuration
from wormopt.model.params import WormModel
from wormopt.simulator import kernels


@dataclass(frozen=True)
class SteadyState:
    """Steady-state velocity [m/s] and drift [m/s] (MODEL.md 4), each (B,)."""

    velocity: np.ndarray
    drift: np.ndarray


@dataclass(frozen=True)
class Trajectory:
    """Samples of one run every ``1/rate`` seconds; row r is the state at ``time[r]``.

    time (R,) [s]; x, v (R, M) [m], [m/s]; length, target (R, N) [m]; S (R, N) radial factor [-];
    actuator (R, N) actuator force Fd [N]; friction (R, M) applied friction Ff [N] (positive opposes +x
    motion, including static friction while stuck); stick (R, M) whether the mass is at rest after the step.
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


class Simulator:
    """Runs MODEL.md's worm for many configurations at once.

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
        phi = np.arange(n) * self.dphi
        amp_p, amp_d = d.Kp * gait.a * d.L0, d.Kd * gait.a * d.L0 * self.w
        # D_j = amp_p sin(wt - phi_j) + amp_d cos(wt - phi_j) = sin(wt) drive_sin_j + cos(wt) drive_cos_j
        self.drive_sin = amp_p * np.cos(phi) + amp_d * np.sin(phi)
        self.drive_cos = amp_d * np.cos(phi) - amp_p * np.sin(phi)
        self.beta_int = int(d.beta) if float(d.beta).is_integer() and 0 <= d.beta <= 15 else -1
        # segments with no actuator force when not active
        self.passive = np.zeros(n, dtype=bool) if d.inactive == "locked" else np.ones(n, dtype=bool)
        if d.masked_as == "passive":
            self.passive = self.passive | self.masked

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
        engaged = active | ~self.passive  # actuator holds its target or L0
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
    ) -> np.ndarray:
        """Advance (B, M) states in place by ``n_steps`` from global step ``step0``.

        Returns the centroid [m] after each step count in ``marks`` (1..n_steps), (B, len(marks)).
        Raises :class:`PhysicsError` if a segment collapses or the state stops being finite.
        """
        active = self.check(active)
        d, sim = self.model.dynamics, self.model.sim
        marks = np.zeros(0, dtype=np.int64) if marks is None else np.asarray(marks, dtype=np.int64)
        xc = np.zeros((active.shape[0], marks.size))
        lmin = np.full(active.shape[0], np.inf)
        K, C, G = self.gains(active)
        x0, v0 = x.copy(), v.copy()
        threads = (
            numba.config.NUMBA_NUM_THREADS if sim.threads is None else min(sim.threads, numba.config.NUMBA_NUM_THREADS)
        )
        numba.set_num_threads(threads)
        kernels.advance_batch(
            x,
            v,
            K,
            C,
            G,
            self.drive_sin,
            self.drive_cos,
            d.L0,
            sim.dt,
            sim.dt / d.m,
            sim.dt * d.mu * d.g,
            self.w,
            float(d.beta),
            self.beta_int,
            int(step0),
            int(n_steps),
            marks,
            xc,
            lmin,
        )
        bad = (lmin <= kernels.COLLAPSE_FRACTION * d.L0) | ~np.isfinite(x).all(axis=1) | ~np.isfinite(v).all(axis=1)
        if bad.any():
            b = int(np.flatnonzero(bad)[0])
            self._explain_failure(x0[b], v0[b], active[b], step0, n_steps)
        return xc

    def _explain_failure(self, x, v, active, step0, n_steps) -> None:
        """Re-run one failed configuration with the reference kernel to say where and when it failed."""
        status, segment, step, _, _ = self.reference(x.copy(), v.copy(), active, step0, n_steps)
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

    def reference(self, x, v, active, step0, n_steps, marks=None, stride=1, n_rec=0):
        """Run :func:`kernels.reference_run`; returns (status, segment, step, centroid at marks, recordings)."""
        d, g, sim = self.model.dynamics, self.model.gait, self.model.sim
        n, M = self.model.n, self.model.n + 1
        marks = np.zeros(0, dtype=np.int64) if marks is None else np.asarray(marks, dtype=np.int64)
        xc = np.zeros(marks.size)
        rec = dict(
            x=np.zeros((n_rec, M)),
            v=np.zeros((n_rec, M)),
            length=np.zeros((n_rec, n)),
            target=np.zeros((n_rec, n)),
            S=np.zeros((n_rec, n)),
            actuator=np.zeros((n_rec, n)),
            friction=np.zeros((n_rec, M)),
            stick=np.zeros((n_rec, M), dtype=np.bool_),
        )
        status, segment, step = kernels.reference_run(
            x,
            v,
            np.asarray(active, dtype=np.bool_),
            self.passive,
            d.L0,
            float(d.beta),
            d.m,
            d.g,
            d.k,
            d.c,
            d.mu,
            d.Kp,
            d.Kd,
            g.a,
            self.w,
            self.dphi,
            sim.dt,
            int(step0),
            int(n_steps),
            marks,
            xc,
            int(stride),
            rec["x"],
            rec["v"],
            rec["length"],
            rec["target"],
            rec["S"],
            rec["actuator"],
            rec["friction"],
            rec["stick"],
        )
        return status, segment, step, xc, rec

    # -- what users call -------------------------------------------------------------------
    def measurement_marks(self) -> tuple[int, int, int]:
        """Step counts of the measured window's start, middle and end (MODEL.md 4)."""
        sim = self.model.sim
        start = self.model.steps(sim.warmup_cycles)
        mid = self.model.steps(sim.warmup_cycles + sim.measure_cycles / 2)
        end = self.model.steps(sim.warmup_cycles + sim.measure_cycles)
        return start, mid, end

    def steady_state(self, active: np.ndarray) -> SteadyState:
        """Steady-state velocity and drift of each configuration (B, N) -> (B,), (B,)."""
        active = self.check(active)
        x, v = self.initial_state(active.shape[0])
        return self._window(self.advance(x, v, active, 0, self.measurement_marks()[2], self._marks()))

    def _marks(self) -> np.ndarray:
        # the kernel records after steps 1..n; a window starting at step 0 uses the initial centroid
        return np.array([max(s, 1) for s in self.measurement_marks()], dtype=np.int64)

    def _window(self, xc: np.ndarray) -> SteadyState:
        start, mid, end = self.measurement_marks()
        dt = self.model.sim.dt
        if start == 0:
            xc = xc.copy()
            xc[:, 0] = -self.model.n * self.model.dynamics.L0 / 2  # centroid of the initial state
        vel = (xc[:, 2] - xc[:, 0]) / ((end - start) * dt)
        first = (xc[:, 1] - xc[:, 0]) / ((mid - start) * dt)
        last = (xc[:, 2] - xc[:, 1]) / ((end - mid) * dt)
        return SteadyState(vel, np.abs(last - first))

    def trajectory(self, active: np.ndarray) -> tuple[Trajectory, SteadyState]:
        """Record one configuration (N,) at ``sim.trajectory_hz`` with the reference kernel."""
        active = self.check(active)[0]
        sim = self.model.sim
        end = self.measurement_marks()[2]
        stride = max(1, int(round(1.0 / (sim.trajectory_hz * sim.dt))))
        n_rec = -(-end // stride)
        x, v = self.initial_state(1)
        status, segment, step, xc, rec = self.reference(x[0], v[0], active, 0, end, self._marks(), stride, n_rec)
        if status != kernels.OK or not np.isfinite(x).all():
            self._raise(status, segment, step, active)
        steady = self._window(xc[None, :])
        traj = Trajectory(active=active, time=np.arange(n_rec) * stride * sim.dt, **rec)
        return traj, steady
