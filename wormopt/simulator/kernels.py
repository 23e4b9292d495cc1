"""Numba kernels for docs/model.md §2: semi-implicit Euler with a friction projection.

Two kernels integrate the same scheme:

* :func:`advance_batch` -- the fast path. Configurations run in parallel chunks (``prange``); inside
  a chunk the state is laid out ``(mass, configuration)`` so every inner loop runs over
  configurations and vectorises. Each segment's axial force is folded into
  ``T_j = -K_j (l_j - L0) - C_j l_j' + G_j D_j(t)`` with ``K_j = k + e_j Kp``, ``C_j = c + e_j Kd``
  (``e_j`` 1 if active, the idle gain otherwise) and the PD drive
  ``D_j(t) = Kp a L0 sin(w t - phi_j) + Kd a L0 w cos(w t - phi_j)`` computed once per step from
  ``sin(w t)`` and ``cos(w t)`` alone (read from ``Steps.wave_*``; the coefficients are shared by all
  configurations, or given per configuration for ``gait.phase=rank``).
* :func:`wormopt.simulator.body_kernel.advance_body` -- the same numbers, bitwise, for small batches: one
  configuration at a time, laid out along the body.
* :func:`reference_run` -- one configuration, the formulas exactly as docs/model.md writes them, with
  collapse detection at every step and optional trajectory recording. It is the reference that
  tests and the benchmark compare the fast path against.

Parameters come in named groups (namedtuples, built by ``wormopt.simulator.engine``): :data:`Chain`
(physical constants), :data:`Drive` (the gait), :data:`Steps` (which steps to run and what to mark) and
the buffers the kernels fill (:data:`BatchOut`, :data:`Recording`).

Energy (docs/model.md §9) is summed over the steps ``n >= Steps.energy_from``. The work-conjugate velocity is
the post-step one, the velocity that moves the positions (``x <- x + dt v``): ``P_j = Fd_j l_j'(n+1)``,
damper ``c l_j'(n+1)^2``, friction ``Ff_i v_i(n+1)`` with ``Ff_i = S_i^beta mu m g sgn(v_i(n+1))``.
Both kernels are deterministic: no reductions cross configurations, so results do not depend on the
number of threads or the chunking.
"""

from __future__ import annotations

from collections import namedtuple

import numba as nb
import numpy as np

CHUNK = 64  # configurations per parallel task: (mass, chunk) rows stay in L1/L2 (measured best of 16..128)

# Status codes of reference_run
OK, COLLAPSED = 0, 1
COLLAPSE_FRACTION = 0.05  # l_j <= 0.05 L0 is a collapsed segment (docs/model.md §2)

# dynamics.friction_segment as the kernels see it
FRICTION_OWN, FRICTION_PREV, FRICTION_MEAN = 0, 1, 2
# columns of the energy sums: sum_t sum_j max(P_j, 0), sum_t sum_j |P_j|, sum_t sum_j c l_j'^2, sum_t sum_i Ff_i x_i'
E_POS, E_ABS, E_DAMP, E_FRIC = 0, 1, 2, 3
N_ENERGY = 4

Chain = namedtuple("Chain", "L0 beta beta_int m g k c mu Kp Kd friction")
Chain.__doc__ = """Physical constants (SI).
beta_int: beta if it is an integer in 0..15, else -1 (then S**beta uses pow).
friction: FRICTION_OWN | FRICTION_PREV | FRICTION_MEAN (which segment sets a mass's radial factor)."""
Drive = namedtuple("Drive", "a w dphi drive_sin drive_cos")
Drive.__doc__ = """Gait: deformation a [-], w = 2 pi f [rad/s], phase step dphi [rad]; drive_sin, drive_cos (N,):
coefficients [N] of sin(w t) and cos(w t) in the drive D_j(t) with phi_j = (j-1) dphi."""
Steps = namedtuple("Steps", "dt step0 n_steps marks energy_from wave_sin wave_cos")
Steps.__doc__ = """Run n_steps steps of dt [s] from global step step0;
marks: sorted step counts in 1..n_steps after which
the centroid is stored; energy is summed over global steps n >= energy_from;
wave_sin, wave_cos (n_steps,): sin(w t_n), cos(w t_n) of each step, t_n = n dt (the fast kernels read the drive's
phase from them, :func:`drive_wave`; the reference kernel computes its own)."""


def drive_wave(w: float, dt: float, step0: int, n_steps: int) -> tuple[np.ndarray, np.ndarray]:
    """sin(w t_n) and cos(w t_n) at t_n = n dt for the global steps n = step0 .. step0 + n_steps - 1.

    Computed once for every configuration and call that runs these steps: for a lone configuration the two
    transcendental calls of every step cost about as much as the step's arithmetic at N = 11."""
    t = np.arange(step0, step0 + n_steps, dtype=np.int64) * dt
    return np.sin(w * t), np.cos(w * t)


BatchOut = namedtuple("BatchOut", "xc lmin")
BatchOut.__doc__ = (
    """xc (B, len(marks)) centroid [m]; lmin (B,) running minimum segment length [m], updated in place."""
)
Recording = namedtuple("Recording", "stride x v length target S fd ff stick power")
Recording.__doc__ = """Every stride steps the state before the step and the forces of that step:
x, v, ff, stick (R, N+1);
length, target, S, fd, power (R, N). Zero-row arrays record nothing."""


@nb.njit(cache=True, inline="always")
def _int_power(S: float, n: int) -> float:
    """S**n for n in 0..15 by squaring; the bit tests are loop-invariant, so the loop still vectorises."""
    s2 = S * S
    s4 = s2 * s2
    p = 1.0
    if n & 1:
        p *= S
    if n & 2:
        p *= s2
    if n & 4:
        p *= s4
    if n & 8:
        p *= s4 * s4
    return p


@nb.njit(cache=True, inline="always")
def _project(vs: float, p: float) -> float:
    """Friction projection: 0 if |v*| <= p (stick), else v* - sgn(v*) p (slide)."""
    return np.sign(vs) * max(abs(vs) - p, 0.0)


Chunk = namedtuple("Chunk", "X V K C G T P off D Dr Fd lmin")
Chunk.__doc__ = """One chunk's working state, laid out (row, configuration): X, V (M, nb); K, C, G, Fd (N, nb);
T (M+1, nb); P (M, nb) friction factors, row j + off receiving S_j**beta; D (N,) shared drive;
Dr (nb,) a drive row;
lmin (nb,) running minimum length."""


@nb.njit(cache=True, error_model="numpy", inline="always")
def _run_steps(ch, chain, drive, steps, s_from, s_to, mark, xc, ranked, energy):
    """Steps s_from..s_to-1 of one chunk; returns the next mark index. ranked, energy: None or arrays.

    Inlined into the chunk. ``None`` arguments are pruned when numba compiles, so the plain path (shared drive,
    no energy) is the bare loop and the others are separate specialisations: a runtime branch between loop
    variants halved the kernel's speed. Left to LLVM's inlining instead it compiled in a fifth less CPU but ran
    6-10 % slower (``bench/bench_kernel_ab.py``; docs/simulator-speed.md).
    energy (N_ENERGY, nb), summed over these steps: the power of step n uses the rate after it, which is the rate
    the next step's segment loop reads anyway, so it is summed there, and the last step's after the loop.
    """
    X, V, T, P, off, D, Dr, Fd, lmin = ch.X, ch.V, ch.T, ch.P, ch.off, ch.D, ch.Dr, ch.Fd, ch.lmin
    M, nb_ = X.shape
    N = M - 1
    L0, beta, beta_int, friction, k, c = chain.L0, chain.beta, chain.beta_int, chain.friction, chain.k, chain.c
    dt = steps.dt
    dt_m = dt / chain.m
    pf = dt * chain.mu * chain.g
    power = beta_int if beta_int >= 0 else 1  # non-integer beta: P holds S, raised in a second pass
    for s in range(s_from, s_to):
        st, ct = steps.wave_sin[s], steps.wave_cos[s]
        for j in range(N):
            D[j] = st * drive.drive_sin[j] + ct * drive.drive_cos[j]
        for j in range(N):
            # row views keep the inner loop free of index arithmetic, so it vectorises
            Xa, Xb, Va, Vb, Tj, Qj = X[j], X[j + 1], V[j], V[j + 1], T[j + 1], P[j + off]
            Kj, Cj, Gj = ch.K[j], ch.C[j], ch.G[j]
            if ranked is None and energy is None:
                Dj = D[j]
                for b in range(nb_):
                    l = Xa[b] - Xb[b]
                    Tj[b] = -Kj[b] * (l - L0) - Cj[b] * (Va[b] - Vb[b]) + Gj[b] * Dj
                    Qj[b] = _int_power(L0 / l, power)
                    lmin[b] = min(lmin[b], l)
                continue
            # the drive: the same numbers the plain path multiplies by G, so T is bitwise the same
            if ranked is not None:
                RSj, RCj = ranked[0][j], ranked[1][j]
                for b in range(nb_):
                    Dr[b] = st * RSj[b] + ct * RCj[b]
            if energy is None:  # then ranked is not None
                for b in range(nb_):
                    l = Xa[b] - Xb[b]
                    Tj[b] = -Kj[b] * (l - L0) - Cj[b] * (Va[b] - Vb[b]) + Gj[b] * Dr[b]
                    Qj[b] = _int_power(L0 / l, power)
                    lmin[b] = min(lmin[b], l)
            else:
                Ep, Ea, Ed, Fj = energy[E_POS], energy[E_ABS], energy[E_DAMP], Fd[j]
                prev = 1.0 if s > s_from else 0.0  # the first step has no earlier step of this window to close
                Dj = D[j]
                for b in range(nb_):
                    l = Xa[b] - Xb[b]
                    ld = Va[b] - Vb[b]
                    if ranked is None:
                        tj = -Kj[b] * (l - L0) - Cj[b] * ld + Gj[b] * Dj
                    else:
                        tj = -Kj[b] * (l - L0) - Cj[b] * ld + Gj[b] * Dr[b]
                    Tj[b] = tj
                    Qj[b] = _int_power(L0 / l, power)
                    lmin[b] = min(lmin[b], l)
                    pj = Fj[b] * ld  # the previous step's force at its post-step rate (0 before the window)
                    Ep[b] += max(pj, 0.0)
                    Ea[b] += abs(pj)
                    Ed[b] += prev * ld * ld  # times c at the end
                    Fj[b] = tj + k * (l - L0) + c * ld  # Fd: T without the segment's own spring and damper
        if beta_int < 0:
            for j in range(N):
                Qj = P[j + off]
                for b in range(nb_):
                    Qj[b] = Qj[b] ** beta
        if friction == FRICTION_MEAN:
            # P holds S_j**beta in rows 0..N-1; average in place from the tail, so row i-1 is still S_{i-1}**beta
            PN, PL = P[N], P[N - 1]
            for b in range(nb_):
                PN[b] = PL[b]
            for i in range(N - 1, 0, -1):
                Pi, Pp = P[i], P[i - 1]
                for b in range(nb_):
                    Pi[b] = 0.5 * (Pp[b] + Pi[b])
        for i in range(M):
            Ta, Tb, Vi, Xi, Pi = T[i + 1], T[i], V[i], X[i], P[i]
            if energy is None:
                for b in range(nb_):
                    vn = _project(Vi[b] + dt_m * (Ta[b] - Tb[b]), pf * Pi[b])
                    Vi[b] = vn
                    Xi[b] += dt * vn
            else:
                Ef = energy[E_FRIC]
                for b in range(nb_):
                    vn = _project(Vi[b] + dt_m * (Ta[b] - Tb[b]), pf * Pi[b])
                    Vi[b] = vn
                    Xi[b] += dt * vn
                    Ef[b] += Pi[b] * abs(vn)  # times mu m g at the end
        if mark < steps.marks.size and s + 1 == steps.marks[mark]:
            for b in range(nb_):
                acc = 0.0
                for i in range(M):
                    acc += X[i, b]
                xc[b, mark] = acc / M
            mark += 1
    if energy is not None and s_to > s_from:
        # close the last step: its force at the final rate
        for j in range(N):
            Va, Vb, Fj = V[j], V[j + 1], Fd[j]
            Ep, Ea, Ed = energy[E_POS], energy[E_ABS], energy[E_DAMP]
            for b in range(nb_):
                ld = Va[b] - Vb[b]
                pj = Fj[b] * ld
                Ep[b] += max(pj, 0.0)
                Ea[b] += abs(pj)
                Ed[b] += ld * ld
    return mark


@nb.njit(cache=True, error_model="numpy")
def _advance_chunk(x, v, K, C, G, chain, drive, steps, out, ranked, energy):
    nb_, M = x.shape
    N = M - 1
    # P: friction factor per mass. Segment j writes S_j**beta to row j + off (own and mean: 0, prev: 1); an end row
    # no segment writes stays 1 (mean overwrites the tail row each step). Whole rows keep the loops vectorised.
    ch = Chunk(
        np.ascontiguousarray(x.T),
        np.ascontiguousarray(v.T),
        np.ascontiguousarray(K.T),
        np.ascontiguousarray(C.T),
        np.ascontiguousarray(G.T),
        np.zeros((M + 1, nb_)),  # T: row j+1 is segment j; rows 0 and M are the free ends (T = 0)
        np.ones((M, nb_)),
        1 if chain.friction == FRICTION_PREV else 0,
        np.empty(N),
        np.empty(nb_),
        np.zeros((N, nb_)),
        np.full(nb_, np.inf),
    )
    if energy is None:  # pruned: the plain chunk holds one copy of the step loop
        _run_steps(ch, chain, drive, steps, 0, steps.n_steps, 0, out.xc, ranked, None)
    else:
        # steps before energy_from run without energy sums, the rest with them
        split = min(max(steps.energy_from - steps.step0, 0), steps.n_steps)
        mark = _run_steps(ch, chain, drive, steps, 0, split, 0, out.xc, ranked, None)
        E = np.zeros((N_ENERGY, nb_))
        _run_steps(ch, chain, drive, steps, split, steps.n_steps, mark, out.xc, ranked, E)
        for b in range(nb_):
            energy[b, E_POS] += E[E_POS, b]
            energy[b, E_ABS] += E[E_ABS, b]
            energy[b, E_DAMP] += chain.c * E[E_DAMP, b]
            energy[b, E_FRIC] += chain.mu * chain.m * chain.g * E[E_FRIC, b]
    x[:, :] = ch.X.T
    v[:, :] = ch.V.T
    for b in range(nb_):
        out.lmin[b] = min(out.lmin[b], ch.lmin[b])


@nb.njit(cache=True, parallel=True, error_model="numpy")
def advance_batch(x, v, K, C, G, chain, drive, steps, out, ranked, energy):
    """Advance B configurations by ``steps.n_steps`` steps from global step ``steps.step0``, in place.

    x, v: (B, N+1) positions [m] and velocities [m/s], head first.
    K, C, G: (B, N) per-segment stiffness [N/m], damping [N s/m] and drive gain (0 or 1).
    chain: :data:`Chain`; drive: :data:`Drive`; steps: :data:`Steps`; out: :data:`BatchOut`, updated.
    ranked: None (every configuration uses drive's rows) or a pair (drive_sin, drive_cos), each (B, N), of
    per-configuration drive coefficients (gait.phase=rank).
    energy: None or (B, N_ENERGY) energy sums over the steps n >= steps.energy_from, updated.
    """
    B = x.shape[0]
    n_chunks = (B + CHUNK - 1) // CHUNK
    for ci in nb.prange(n_chunks):
        lo = ci * CHUNK
        hi = min(B, lo + CHUNK)
        o = BatchOut(out.xc[lo:hi], out.lmin[lo:hi])
        xs, vs, Ks, Cs, Gs = x[lo:hi], v[lo:hi], K[lo:hi], C[lo:hi], G[lo:hi]
        # one call per combination: each None stays a compile-time constant
        if ranked is None:
            if energy is None:
                _advance_chunk(xs, vs, Ks, Cs, Gs, chain, drive, steps, o, None, None)
            else:
                _advance_chunk(xs, vs, Ks, Cs, Gs, chain, drive, steps, o, None, energy[lo:hi])
        else:
            rk = (np.ascontiguousarray(ranked[0][lo:hi].T), np.ascontiguousarray(ranked[1][lo:hi].T))
            if energy is None:
                _advance_chunk(xs, vs, Ks, Cs, Gs, chain, drive, steps, o, rk, None)
            else:
                _advance_chunk(xs, vs, Ks, Cs, Gs, chain, drive, steps, o, rk, energy[lo:hi])


@nb.njit(cache=True)
def reference_run(x, v, active, idle, phase_index, chain, drive, steps, xc_out, energy_out, rec):
    """One configuration, docs/model.md's formulas to the letter, in place on x, v (N+1,).

    active: (N,) booleans. idle: (N,) gain g_j of a non-activated actuator, ``Fd = g_j (Kp (L0 - l) - Kd l')``
    (0: passive, 1: locked). phase_index: (N,) integer k_j with ``phi_j = k_j dphi``.
    chain: :data:`Chain`; drive: :data:`Drive` (its drive_* rows are not used); steps: :data:`Steps`;
    xc_out (len(marks),) centroid [m] after each mark; energy_out (N_ENERGY,) energy sums, updated;
    rec: :data:`Recording`
    (rows = ceil(n_steps/stride); zero-row arrays record nothing). Returns (status, segment, step): status
    COLLAPSED names the 1-based segment and the global step at which l_j <= 0.05 L0.
    """
    M = x.size
    N = M - 1
    L0, beta, m, g, k, c, mu, Kp, Kd = (
        chain.L0,
        chain.beta,
        chain.m,
        chain.g,
        chain.k,
        chain.c,
        chain.mu,
        chain.Kp,
        chain.Kd,
    )
    a, w, dphi, dt = drive.a, drive.w, drive.dphi, steps.dt
    T = np.zeros(N)
    fd = np.zeros(N)
    target = np.zeros(N)
    lens = np.zeros(N)
    S = np.ones(M)
    Sb = np.ones(N)  # S_j**beta of segment j
    mark = 0
    for s in range(steps.n_steps):
        n = steps.step0 + s
        t = n * dt
        for j in range(N):
            l = x[j] - x[j + 1]
            if l <= COLLAPSE_FRACTION * L0:
                return COLLAPSED, j + 1, n
            lens[j] = l
            ld = v[j] - v[j + 1]
            d = l - L0
            if active[j]:
                phase = w * t - phase_index[j] * dphi
                target[j] = L0 + a * L0 * np.sin(phase)
                fd[j] = Kp * (target[j] - l) + Kd * (a * L0 * w * np.cos(phase) - ld)
            elif idle[j] == 0.0:
                target[j] = L0
                fd[j] = 0.0
            else:
                target[j] = L0
                fd[j] = idle[j] * (Kp * (L0 - l) - Kd * ld)
            T[j] = -k * d - c * ld + fd[j]
            S[j] = L0 / l
            Sb[j] = S[j] ** beta
        rec_row = s % rec.stride == 0 and s // rec.stride < rec.x.shape[0]
        r = s // rec.stride
        for i in range(M):
            Ti = T[i] if i < N else 0.0
            Tp = T[i - 1] if i > 0 else 0.0
            vs = v[i] + dt * (Ti - Tp) / m
            if chain.friction == FRICTION_PREV:
                factor = Sb[i - 1] if i > 0 else 1.0
            elif chain.friction == FRICTION_MEAN:
                factor = Sb[0] if i == 0 else (Sb[N - 1] if i == N else 0.5 * (Sb[i - 1] + Sb[i]))
            else:
                factor = Sb[i] if i < N else 1.0
            p = dt * factor * mu * g
            if rec_row:
                rec.x[r, i] = x[i]
                rec.v[r, i] = v[i]
            if abs(vs) <= p:
                v[i] = 0.0
            else:
                v[i] = vs - np.sign(vs) * p
            x[i] += dt * v[i]
            if n >= steps.energy_from:
                energy_out[E_FRIC] += factor * mu * m * g * abs(v[i])
            if rec_row:
                rec.ff[r, i] = m * (vs - v[i]) / dt
                rec.stick[r, i] = v[i] == 0.0
        for j in range(N):
            ld_new = v[j] - v[j + 1]
            pj = fd[j] * ld_new
            if n >= steps.energy_from:
                energy_out[E_POS] += max(pj, 0.0)
                energy_out[E_ABS] += abs(pj)
                energy_out[E_DAMP] += c * ld_new * ld_new
            if rec_row:
                rec.length[r, j] = lens[j]
                rec.target[r, j] = target[j]
                rec.S[r, j] = S[j]
                rec.fd[r, j] = fd[j]
                rec.power[r, j] = pj
        if mark < steps.marks.size and s + 1 == steps.marks[mark]:
            xc_out[mark] = x.mean()
            mark += 1
    return OK, 0, steps.step0 + steps.n_steps
