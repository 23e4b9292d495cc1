"""The small-batch kernel: docs/model.md §2's scheme laid out along the body, one configuration at a time.

:func:`kernels.advance_batch` lays a chunk out ``(mass, configuration)`` and vectorises over configurations; with
one configuration its inner loops are one element wide and every row view costs more than the arithmetic. Here
each configuration's state is a row ``(mass,)`` and the inner loops run over segments and masses, so they vectorise
at any batch size; configurations run one after another (``Simulator`` splits a batch over threads, as the
kernel frees the GIL: no ``prange``, whose compile costs several times this kernel's).

Every number is computed by the same floating-point operations in the same order as in
:func:`kernels.advance_batch` (the step's drive ``st s_j + ct c_j``, the folded axial force
``T_j = -K_j (l_j - L0) - C_j l_j' + G_j D_j``, the friction projection, the energy sums added step by step,
segment by segment), so the two kernels agree bitwise; only the sums are taken in separate scalar loops so the
segment and mass loops stay free of reductions. Arguments and units: as :func:`kernels.advance_batch`.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from wormopt.simulator.kernels import E_ABS, E_DAMP, E_FRIC, E_POS, FRICTION_MEAN, FRICTION_PREV, _int_power, _project


@nb.njit(cache=True, error_model="numpy", inline="always")
def _run_steps(X, V, K, C, G, ds, dc, work, chain, steps, s_from, s_to, mark, xc, sums):
    """Steps s_from..s_to-1 of one configuration (X, V (M,) in place); returns the next mark index.

    ds, dc (N,): its drive coefficients. work: (T, P, Q, D, Fd, LD, PW, lmin) scratch rows. sums: None or
    (N_ENERGY,) energy sums before the constant factors (c, mu m g), as :func:`kernels._run_steps` keeps them.
    """
    T, P, Q, D, Fd, LD, PW, lmin = work
    M = X.size
    N = M - 1
    L0, beta, beta_int, friction, k, c = chain.L0, chain.beta, chain.beta_int, chain.friction, chain.k, chain.c
    dt = steps.dt
    dt_m = dt / chain.m
    pf = dt * chain.mu * chain.g
    power = beta_int if beta_int >= 0 else 1  # non-integer beta: Q holds S, raised in a second pass
    for s in range(s_from, s_to):
        st, ct = steps.wave_sin[s], steps.wave_cos[s]
        for j in range(N):
            D[j] = st * ds[j] + ct * dc[j]
        if sums is None:
            for j in range(N):
                l = X[j] - X[j + 1]
                T[j + 1] = -K[j] * (l - L0) - C[j] * (V[j] - V[j + 1]) + G[j] * D[j]
                Q[j] = _int_power(L0 / l, power)
                lmin[j] = min(lmin[j], l)
        else:
            for j in range(N):
                l = X[j] - X[j + 1]
                ld = V[j] - V[j + 1]
                tj = -K[j] * (l - L0) - C[j] * ld + G[j] * D[j]
                T[j + 1] = tj
                Q[j] = _int_power(L0 / l, power)
                lmin[j] = min(lmin[j], l)
                PW[j] = Fd[j] * ld  # the previous step's force at its post-step rate (0 before the window)
                LD[j] = ld
                Fd[j] = tj + k * (l - L0) + c * ld  # Fd: T without the segment's own spring and damper
        if beta_int < 0:
            for j in range(N):
                Q[j] = Q[j] ** beta
        if friction == FRICTION_MEAN:  # own and prev: Q is a view of P's rows, nothing to do
            P[0] = Q[0]
            for i in range(1, N):
                P[i] = 0.5 * (Q[i - 1] + Q[i])
            P[N] = Q[N - 1]
        for i in range(M):
            vn = _project(V[i] + dt_m * (T[i + 1] - T[i]), pf * P[i])
            V[i] = vn
            X[i] += dt * vn
        if sums is not None:
            # four sequential sums in one loop: each keeps the batched kernel's order (segment by segment) while
            # the four dependency chains overlap
            prev = 1.0 if s > s_from else 0.0  # the first step has no earlier step of this window to close
            e_pos, e_abs, e_damp, e_fric = sums[E_POS], sums[E_ABS], sums[E_DAMP], sums[E_FRIC]
            for j in range(N):
                e_pos += max(PW[j], 0.0)
                e_abs += abs(PW[j])
                e_damp += prev * LD[j] * LD[j]
                e_fric += P[j] * abs(V[j])
            sums[E_POS], sums[E_ABS], sums[E_DAMP], sums[E_FRIC] = e_pos, e_abs, e_damp, e_fric + P[N] * abs(V[N])
        if mark < steps.marks.size and s + 1 == steps.marks[mark]:
            acc = 0.0
            for i in range(M):
                acc += X[i]
            xc[mark] = acc / M
            mark += 1
    if sums is not None and s_to > s_from:
        for j in range(N):  # close the last step: its force at the final rate
            ld = V[j] - V[j + 1]
            pj = Fd[j] * ld
            sums[E_POS] += max(pj, 0.0)
            sums[E_ABS] += abs(pj)
            sums[E_DAMP] += ld * ld
    return mark


@nb.njit(cache=True, error_model="numpy", nogil=True)
def advance_body(x, v, K, C, G, chain, steps, out, drive_sin, drive_cos, energy):
    """:func:`kernels.advance_batch`'s contract and numbers, one configuration after another, laid out along the body.

    drive_sin, drive_cos (B, N): each configuration's drive coefficients (``Drive``'s rows, or the ranked ones);
    energy (B, N_ENERGY) is always given (``steps.energy_from`` past the last step sums nothing), so the kernel is
    one compiled variant.
    """
    B, M = x.shape
    N = M - 1
    T = np.zeros(M + 1)  # T[j + 1] is segment j; T[0] and T[M] are the free ends (T = 0)
    P = np.ones(M)  # friction factor per mass; an end no segment sets stays 1
    if chain.friction == FRICTION_MEAN:
        Q = np.ones(N)
    elif chain.friction == FRICTION_PREV:
        Q = P[1:]
    else:
        Q = P[:N]
    lmin = np.empty(N)
    work = (T, P, Q, np.empty(N), np.empty(N), np.empty(N), np.empty(N), lmin)
    split = min(max(steps.energy_from - steps.step0, 0), steps.n_steps)  # steps before it sum no energy
    sums = np.empty(energy.shape[1])
    for b in range(B):
        X, V, ds, dc = x[b], v[b], drive_sin[b], drive_cos[b]
        lmin[:] = np.inf
        work[4][:] = 0.0  # Fd: no force before the energy window
        mark = _run_steps(X, V, K[b], C[b], G[b], ds, dc, work, chain, steps, 0, split, 0, out.xc[b], None)
        sums[:] = 0.0
        _run_steps(X, V, K[b], C[b], G[b], ds, dc, work, chain, steps, split, steps.n_steps, mark, out.xc[b], sums)
        energy[b, E_POS] += sums[E_POS]
        energy[b, E_ABS] += sums[E_ABS]
        energy[b, E_DAMP] += chain.c * sums[E_DAMP]
        energy[b, E_FRIC] += chain.mu * chain.m * chain.g * sums[E_FRIC]
        out.lmin[b] = min(out.lmin[b], lmin.min())
