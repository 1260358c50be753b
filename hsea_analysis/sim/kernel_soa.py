"""The sampled-data batch with the plant vectorised over runs (structure of arrays), compiled.

Same plant (the one derived-hydraulics rate :func:`hsea_analysis.model.plant._f5`, inlined),
law dispatch and metrics as :func:`hsea_analysis.sim.kernel.batch`, for all runs of a block at once.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..model.layout import (
    BHAT, F_DIV, K_E, K_E_FINAL, K_E_RAMP, K_S, KHAT, NC, T_SWITCH, X_LIM1, X_LIM2, XP)
from ..model.plant import NPC, _f5, consts_at, d1_table, measure, plant_consts, ramp_stiffness
from ..model.reference import reference
from .kernel import control

__all__ = ["batch_soa"]


@njit(cache=True, error_model="numpy", boundscheck=False)
def _soa_rk4(xs, w, ke, da, dm, de, c, h):
    """One classical RK4 step of the plant (8), derived hydraulics, for all runs at once.

    The four stages of the one compiled rate :func:`hsea_analysis.model.plant._f5` (inlined) in
    one loop over the runs (the stage values stay in registers; the loop vectorises across runs).

    Compiled without ``fastmath``: with it, the rounding depended on how LLVM had optimised the
    inlined copy, which differs between a kernel compiled in this process and one loaded from
    numba's disk cache (the first run after installing gave other results, up to 1e-4
    relative, than every later run).  IEEE arithmetic gives the same bits on either path.
    """
    hh = 0.5 * h
    h6 = h / 6.0
    x1a, x2a, x3a, x4a, x5a = xs[0], xs[1], xs[2], xs[3], xs[4]
    for j in range(xs.shape[1]):
        x1, x2, x3, x4, x5 = x1a[j], x2a[j], x3a[j], x4a[j], x5a[j]
        wj, kj = w[j], ke[j]
        pc = consts_at(c, j)
        a1, a2, a3, a4, a5 = _f5(x1, x2, x3, x4, x5, wj, kj, da, pc)
        b1, b2, b3, b4, b5 = _f5(x1 + hh * a1, x2 + hh * a2, x3 + hh * a3, x4 + hh * a4,
                                 x5 + hh * a5, wj, kj, dm, pc)
        c1, c2, c3, c4, c5 = _f5(x1 + hh * b1, x2 + hh * b2, x3 + hh * b3, x4 + hh * b4,
                                 x5 + hh * b5, wj, kj, dm, pc)
        d1, d2, d3, d4, d5 = _f5(x1 + h * c1, x2 + h * c2, x3 + h * c3, x4 + h * c4,
                                 x5 + h * c5, wj, kj, de, pc)
        x1a[j] = x1 + h6 * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
        x2a[j] = x2 + h6 * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
        x3a[j] = x3 + h6 * (a3 + 2.0 * b3 + 2.0 * c3 + d3)
        x4a[j] = x4 + h6 * (a4 + 2.0 * b4 + 2.0 * c4 + d4)
        x5a[j] = x5 + h6 * (a5 + 2.0 * b5 + 2.0 * c5 + d5)


@njit(cache=True, boundscheck=False)
def _soa_suspect(xs, lim1, lim2, fdiv):
    """``True`` if any run may have a status other than ok (:func:`_status` on the plant state):
    a limit reached or a non-finite component (``v - v != 0`` for NaN and inf).  No fastmath:
    the NaN tests must survive.  One branch-free pass over the runs (vectorised)."""
    x1a, x2a, x3a, x4a, x5a = xs[0], xs[1], xs[2], xs[3], xs[4]
    bad = False
    for j in range(xs.shape[1]):
        ok = ((abs(x2a[j]) < lim1[j]) & (abs(x1a[j]) < lim2[j]) & (abs(x5a[j]) <= fdiv[j])
              & (x3a[j] - x3a[j] == 0.0) & (x4a[j] - x4a[j] == 0.0)
              & (x5a[j] - x5a[j] == 0.0))
        bad |= not ok
    return bad


@njit(cache=True)
def _soa_block(ctrl, Ps, X0s, dt, n, substeps, dtab, M, S, FAIL):
    """Sampled-data runs of a block of parameter sets, the plant advanced for all runs at once."""
    m = Ps.shape[0]
    c = np.empty((NPC, m))
    for j in range(m):
        pc = plant_consts(Ps[j])
        for i in range(NPC):
            c[i, j] = pc[i]
    xs = np.empty((5, m))
    for j in range(m):
        for i in range(5):
            xs[i, j] = X0s[j, i]
    C = X0s[:, 5:].copy()
    w = np.zeros(m)
    ke = np.empty(m)
    active = np.ones(m, np.bool_)
    sum_e2 = np.zeros(m)
    max_e = np.zeros(m)
    sum_last = np.zeros(m)
    xp_min = np.full(m, np.inf)
    xp_max = np.full(m, -np.inf)
    max_w = np.zeros(m)
    acc_c = np.zeros((3, m))  # contact-force error: sum of squares, max |.|, sum |.| last second
    kend = np.full(m, n)
    r = np.empty(4)
    fe = np.empty(2)
    cdot = np.zeros(NC)
    xj = np.empty(5)
    # per-run scalars read at every substep, contiguous over runs (rows of Ps are far apart)
    lim = np.empty((7, m))
    for j in range(m):
        lim[0, j] = Ps[j, K_E]
        lim[1, j] = Ps[j, K_E_FINAL]
        lim[2, j] = Ps[j, T_SWITCH]
        lim[3, j] = Ps[j, X_LIM1]
        lim[4, j] = Ps[j, X_LIM2]
        lim[5, j] = Ps[j, F_DIV]
        lim[6, j] = Ps[j, K_E_RAMP]
    _soa_loop(ctrl, Ps, dt, n, substeps, dtab, M, S, FAIL, c, xs, C, w, ke, active, sum_e2,
              max_e, sum_last, xp_min, xp_max, max_w, kend, r, fe, cdot, xj, lim, acc_c)


@njit(cache=True, _nrt=False)
def _soa_loop(ctrl, Ps, dt, n, substeps, dtab, M, S, FAIL, c, xs, C, w, ke, active, sum_e2,
              max_e, sum_last, xp_min, xp_max, max_w, kend, r, fe, cdot, xj, lim, acc_c):
    """The time loop of :func:`_soa_block` on its preallocated work arrays, compiled without
    reference counting like :func:`_run_loop` (the per-run rows ``Ps[j]``, ``C[j]`` are views;
    with counting, two threads updating the counter of the shared ``Ps`` serialise)."""
    m = Ps.shape[0]
    n_last = 0
    Ke0, Kef, tsw, lim1, lim2, fdiv, kramp = (lim[0], lim[1], lim[2], lim[3], lim[4], lim[5],
                                              lim[6])
    h = dt / substeps
    t_last = n * dt - 1.0
    for k in range(n + 1):
        t = k * dt
        last = t >= t_last - 1e-12
        if last:
            n_last += 1
        reference(t, Ps[0], r)  # the same F_r for all runs (checked by the caller)
        for j in range(m):
            if not active[j]:
                continue
            P = Ps[j]
            for i in range(5):
                xj[i] = xs[i, j]
            measure(t, xj, P, fe)
            Ec = r[0] - fe[0]  # contact-force error, before the law reads fe
            cj = C[j]
            wj = control(ctrl, t, xj, cj, r, fe, P, cdot)
            E = r[0] - P[K_S] * (xj[1] - xj[0])
            ae = abs(E)
            sum_e2[j] += E * E
            if ae > max_e[j]:
                max_e[j] = ae
            if last:
                sum_last[j] += ae
            ac = abs(Ec)
            acc_c[0, j] += Ec * Ec
            if ac > acc_c[1, j]:
                acc_c[1, j] = ac
            if last:
                acc_c[2, j] += ac
            if cj[XP] < xp_min[j]:
                xp_min[j] = cj[XP]
            if cj[XP] > xp_max[j]:
                xp_max[j] = cj[XP]
            if not math.isfinite(wj):
                active[j] = False
                S[j] = 3
                kend[j] = k
                FAIL[j, 0] = t
                wj = 0.0
            elif abs(wj) > max_w[j]:
                max_w[j] = abs(wj)
            w[j] = wj
            for i in range(NC):
                cj[i] += dt * cdot[i]
        if k == n:
            break
        for sub in range(substeps):
            ts = t + sub * h
            base = 2 * (k * substeps + sub)
            for j in range(m):
                ke[j] = ramp_stiffness(ts, Ke0[j], Kef[j], tsw[j], kramp[j])
            _soa_rk4(xs, w, ke, dtab[base], dtab[base + 1], dtab[base + 2], c, h)
            # the controller states change only at the samples, so after the first substep
            # (checked in full) one cheap pass over the plant states decides whether to check
            if sub > 0 and not _soa_suspect(xs, lim1, lim2, fdiv):
                continue
            for j in range(m):
                if not active[j]:
                    continue
                st = 0
                for i in range(5):
                    if not math.isfinite(xs[i, j]):
                        st = 3
                if st == 0:
                    for i in range(NC):
                        if not math.isfinite(C[j, i]):
                            st = 3
                if st == 0 and abs(xs[1, j]) >= lim1[j]:
                    st = 1
                if st == 0 and abs(xs[0, j]) >= lim2[j]:
                    st = 2
                if st == 0 and abs(xs[4, j]) > fdiv[j]:
                    st = 4
                if st != 0:
                    S[j] = st
                    active[j] = False
                    kend[j] = k
                    FAIL[j, 0] = t + dt
                    for i in range(5):
                        FAIL[j, 1 + i] = xs[i, j]
                    for i in range(NC):
                        FAIL[j, 6 + i] = C[j, i]
                    for i in range(5):
                        xs[i, j] = 0.0
                    w[j] = 0.0
    for j in range(m):
        cnt = kend[j] + 1
        M[j, 0] = math.sqrt(sum_e2[j] / cnt)
        M[j, 1] = max_e[j]
        M[j, 2] = sum_last[j] / n_last if (S[j] == 0 and n_last > 0) else np.nan
        M[j, 3] = C[j, KHAT]
        M[j, 4] = C[j, BHAT]
        M[j, 5] = xp_min[j]
        M[j, 6] = xp_max[j]
        M[j, 7] = max_w[j]
        M[j, 8] = math.sqrt(acc_c[0, j] / cnt)
        M[j, 9] = acc_c[1, j]
        M[j, 10] = acc_c[2, j] / n_last if (S[j] == 0 and n_last > 0) else np.nan


@njit(cache=True, parallel=True)
def batch_soa(ctrl, Ps, X0s, dt, n, substeps, nblocks, M, S, FAIL):
    """:func:`batch` for the sampled-data mode with the plant vectorised over runs.

    Requires the derived hydraulics and the same disturbance (39) and reference for all runs
    (checked by the caller); ``nblocks`` blocks run in parallel.
    """
    dtab = d1_table(Ps[0], dt, n, substeps)
    nrun = Ps.shape[0]
    size = (nrun + nblocks - 1) // nblocks
    for b in prange(nblocks):
        a = b * size
        e = min(nrun, a + size)
        if a < e:
            _soa_block(ctrl, Ps[a:e], X0s[a:e], dt, n, substeps, dtab, M[a:e], S[a:e],
                       FAIL[a:e])
