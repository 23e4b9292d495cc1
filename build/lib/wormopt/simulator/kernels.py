"""Numba kernels for MODEL.md section 2: semi-implicit Euler with a friction projection.

Two kernels integrate the same scheme:

* :func:`advance_batch` -- the fast path. Configurations run in parallel chunks (``prange``); inside
  a chunk the state is laid out ``(mass, configuration)`` so every inner loop runs over
  configurations and vectorises. Each segment's axial force is folded into
  ``T_j = -K_j (l_j - L0) - C_j l_j' + G_j D_j(t)`` with ``K_j = k (+Kp)``, ``C_j = c (+Kd)`` and the
  PD drive ``D_j(t) = Kp a L0 sin(w t - phi_j) + Kd a L0 w cos(w t - phi_j)`` computed once per step
  for all configurations, from ``sin(w t)`` and ``cos(w t)`` alone.
* :func:`reference_run` -- one configuration, the formulas exactly as MODEL.md writes them, with
  collapse detection at every step and optional trajectory recording. It is the reference that
  tests and the benchmark compare the fast path against.

Both are deterministic: no reductions cross configurations, so results do not depend on the
number of threads or the chunking.
"""

from __future__ import annotations

import numba as nb
import numpy as np

CHUNK = 64  # configurations per parallel task: (mass, chunk) rows stay in L1/L2 (measured best of 16..128)

# Status codes of reference_run
OK, COLLAPSED = 0, 1
COLLAPSE_FRACTION = 0.05  # l_j <= 0.05 L0 is a collapsed segment (MODEL.md 2)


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


@nb.njit(cache=True, error_model="numpy")
def _advance_chunk(
    x, v, K, C, G, drive_sin, drive_cos, L0, dt, dt_m, pf, w, beta, beta_int, step0, n_steps, marks, xc_out, lmin_out
):
    nb_, M = x.shape
    N = M - 1
    X = np.ascontiguousarray(x.T)  # (M, nb)
    V = np.ascontiguousarray(v.T)
    Kt = np.ascontiguousarray(K.T)  # (N, nb)
    Ct = np.ascontiguousarray(C.T)
    Gt = np.ascontiguousarray(G.T)
    T = np.zeros((M + 1, nb_))  # row j+1 is segment j; rows 0 and M are the free ends (T = 0)
    P = np.ones((M, nb_))  # friction factor S_i**beta; the rigid tail's row stays 1
    power = beta_int if beta_int >= 0 else 1  # non-integer beta: P holds S, raised in a second pass
    lmin = np.full(nb_, np.inf)
    D = np.empty(N)
    mark = 0
    for s in range(n_steps):
        t = (step0 + s) * dt
        st, ct = np.sin(w * t), np.cos(w * t)
        for j in range(N):
            D[j] = st * drive_sin[j] + ct * drive_cos[j]
        for j in range(N):
            # row views keep the inner loop free of index arithmetic, so it vectorises
            Xa, Xb, Va, Vb, Tj, Pj = X[j], X[j + 1], V[j], V[j + 1], T[j + 1], P[j]
            Kj, Cj, Gj, Dj = Kt[j], Ct[j], Gt[j], D[j]
            for b in range(nb_):
                l = Xa[b] - Xb[b]
                Tj[b] = -Kj[b] * (l - L0) - Cj[b] * (Va[b] - Vb[b]) + Gj[b] * Dj
                Pj[b] = _int_power(L0 / l, power)
                lmin[b] = min(lmin[b], l)
        if beta_int < 0:
            for j in range(N):
                for b in range(nb_):
                    P[j, b] = P[j, b] ** beta
        for i in range(M):
            Ta, Tb, Vi, Xi, Pi = T[i + 1], T[i], V[i], X[i], P[i]
            for b in range(nb_):
                vn = _project(Vi[b] + dt_m * (Ta[b] - Tb[b]), pf * Pi[b])
                Vi[b] = vn
                Xi[b] += dt * vn
        if mark < marks.size and s + 1 == marks[mark]:
            for b in range(nb_):
                acc = 0.0
                for i in range(M):
                    acc += X[i, b]
                xc_out[b, mark] = acc / M
            mark += 1
    x[:, :] = X.T
    v[:, :] = V.T
    for b in range(nb_):
        lmin_out[b] = min(lmin_out[b], lmin[b])


@nb.njit(cache=True, parallel=True, error_model="numpy")
def advance_batch(
    x, v, K, C, G, drive_sin, drive_cos, L0, dt, dt_m, pf, w, beta, beta_int, step0, n_steps, marks, xc_out, lmin_out
):
    """Advance B configurations by ``n_steps`` steps from global step ``step0``, in place.

    x, v: (B, N+1) positions [m] and velocities [m/s], head first.
    K, C, G: (B, N) per-segment stiffness [N/m], damping [N s/m] and drive gain (0 or 1).
    drive_sin, drive_cos: (N,) coefficients of sin(w t), cos(w t) in the drive D_j(t) [N].
    dt_m = dt/m [s/kg]; pf = dt mu g [m/s]; w = 2 pi f [rad/s].
    beta_int: beta if it is an integer in 0..15, else -1 (then S**beta uses pow).
    marks: sorted step counts in 1..n_steps after which the centroid is stored in xc_out (B, len(marks)).
    lmin_out: (B,) running minimum segment length [m], updated.
    """
    B = x.shape[0]
    n_chunks = (B + CHUNK - 1) // CHUNK
    for ci in nb.prange(n_chunks):
        lo = ci * CHUNK
        hi = min(B, lo + CHUNK)
        _advance_chunk(
            x[lo:hi],
            v[lo:hi],
            K[lo:hi],
            C[lo:hi],
            G[lo:hi],
            drive_sin,
            drive_cos,
            L0,
            dt,
            dt_m,
            pf,
            w,
            beta,
            beta_int,
            step0,
            n_steps,
            marks,
            xc_out[lo:hi],
            lmin_out[lo:hi],
        )


@nb.njit(cache=True)
def reference_run(
    x,
    v,
    active,
    passive,
    L0,
    beta,
    m,
    g,
    k,
    c,
    mu,
    Kp,
    Kd,
    a,
    w,
    dphi,
    dt,
    step0,
    n_steps,
    marks,
    xc_out,
    stride,
    rec_x,
    rec_v,
    rec_len,
    rec_target,
    rec_S,
    rec_fd,
    rec_ff,
    rec_stick,
):
    """One configuration, MODEL.md's formulas to the letter, in place on x, v (N+1,).

    active, passive: (N,) booleans; a passive segment has no actuator force (Fd = 0), an inactive
    non-passive one is locked at L0. Every ``stride`` steps the state before the step and the forces
    of that step go to row ``r`` of the rec_* arrays (rows = ceil(n_steps/stride); pass zero-row
    arrays to record nothing). Returns (status, segment, step): status COLLAPSED names the 1-based
    segment and the global step at which l_j <= 0.05 L0.
    """
    M = x.size
    N = M - 1
    T = np.zeros(N)
    fd = np.zeros(N)
    target = np.zeros(N)
    lens = np.zeros(N)
    S = np.ones(M)
    mark = 0
    for s in range(n_steps):
        n = step0 + s
        t = n * dt
        for j in range(N):
            l = x[j] - x[j + 1]
            if l <= COLLAPSE_FRACTION * L0:
                return COLLAPSED, j + 1, n
            lens[j] = l
            ld = v[j] - v[j + 1]
            d = l - L0
            if active[j]:
                phase = w * t - j * dphi
                target[j] = L0 + a * L0 * np.sin(phase)
                fd[j] = Kp * (target[j] - l) + Kd * (a * L0 * w * np.cos(phase) - ld)
            elif passive[j]:
                target[j] = L0
                fd[j] = 0.0
            else:
                target[j] = L0
                fd[j] = Kp * (L0 - l) - Kd * ld
            T[j] = -k * d - c * ld + fd[j]
            S[j] = L0 / l
        rec = s % stride == 0 and s // stride < rec_x.shape[0]
        r = s // stride
        for i in range(M):
            Ti = T[i] if i < N else 0.0
            Tp = T[i - 1] if i > 0 else 0.0
            vs = v[i] + dt * (Ti - Tp) / m
            p = dt * S[i] ** beta * mu * g
            if rec:
                rec_x[r, i] = x[i]
                rec_v[r, i] = v[i]
            if abs(vs) <= p:
                v[i] = 0.0
            else:
                v[i] = vs - np.sign(vs) * p
            x[i] += dt * v[i]
            if rec:
                rec_ff[r, i] = m * (vs - v[i]) / dt
                rec_stick[r, i] = v[i] == 0.0
        if rec:
            for j in range(N):
                rec_len[r, j] = lens[j]
                rec_target[r, j] = target[j]
                rec_S[r, j] = S[j]
                rec_fd[r, j] = fd[j]
        if mark < marks.size and s + 1 == marks[mark]:
            xc_out[mark] = x.mean()
            mark += 1
    return OK, 0, step0 + n_steps
