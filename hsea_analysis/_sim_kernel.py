"""Compiled core of the simulator: plant rhs, law dispatch, sampled-data RK4 loop and batch runs.

Kept apart from :mod:`hsea_analysis.simulate` (the labelled, user-facing layer) so that only this
module is compiled.  Every function takes the packed parameter vector ``P``
(:mod:`hsea_analysis.controllers._layout`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .controllers import drc, force_pid, pid_impedance, pid_position
from .controllers._common import hydraulics, reference
from .controllers._layout import (A1, A2, B_CYL, B_E, BETA_P, D_P, FORM_P, L_P, V_A0, V_B0, BHAT, D1_A, D1_B, D1_C, D1_OM, D1_ON,
                                  D1_T0, F_DIV, K_E, K_E_FINAL, K_S, KHAT, M_CYL, M_LOAD, NC,
                                  T_SWITCH, X_E, X_LIM1, X_LIM2, XP)

__all__ = ["STATUS_MESSAGES", "METRIC_NAMES", "N_METRICS", "stiffness", "d1", "d1_table",
           "plant_rhs", "plant_rhs_d", "measure", "control", "reference", "run", "batch",
           "batch_soa"]

STATUS_MESSAGES = ("ok", "piston end-stop |x_cyl| >= x_lim1 (6)-(7)",
                   "load end-stop |x_load| >= x_lim2 (6)", "non-finite state (NaN/inf)",
                   "divergence |F_1| > F_div")

METRIC_NAMES = ("rms_E", "max_E", "mean_abs_E_last_s", "K_e_hat_final", "B_e_hat_final",
                "xp_min", "xp_max", "max_abs_w")
N_METRICS = len(METRIC_NAMES)


@njit(cache=True, inline="always")
def stiffness(t, P):
    """Environment stiffness at ``t`` [N/m]: ``K_e``, or ``K_e_final`` from ``t_switch`` on."""
    return P[K_E_FINAL] if t >= P[T_SWITCH] else P[K_E]


@njit(cache=True)
def d1(t, P):
    """Disturbance (39) [N/s]."""
    if P[D1_ON] == 0.0:
        return 0.0
    return (P[D1_A] + P[D1_B] * math.exp(-P[D1_C] * (t - P[D1_T0]))) * math.sin(P[D1_OM] * t)


@njit(cache=True)
def plant_rhs(t, x, w, P, out):
    """Eq. (8) with the plant's bulk modulus; same model as :func:`hsea_analysis.plant.rhs`."""
    plant_rhs_d(t, x, w, d1(t, P), P, out)


@njit(cache=True)
def plant_rhs_d(t, x, w, dist, P, out):
    """:func:`plant_rhs` with the disturbance value ``dist`` [N/s] given (tabulated by the caller)."""
    Ke = stiffness(t, P)
    a, b, f = hydraulics(x[1], P[BETA_P], P)
    out[0] = x[2]
    out[1] = x[3]
    out[2] = (-P[B_E] * x[2] - Ke * (x[0] - P[X_E]) + P[K_S] * (x[1] - x[0])) / P[M_LOAD]
    out[3] = (-P[B_CYL] * x[3] - P[K_S] * (x[1] - x[0]) + x[4]) / P[M_CYL]
    out[4] = a * w + b * x[3] + f * x[4] + dist


@njit(cache=True)
def plant_consts(P):
    """Scalars of the plant rhs as a tuple (passed by value into the hot loops)."""
    b = P[BETA_P]
    if P[FORM_P] != 0.0:
        raise ValueError("the scalar RK4 path implements the derived hydraulics only")
    return (1.0 / P[M_LOAD], 1.0 / P[M_CYL], P[B_CYL], P[K_S], P[B_E], P[X_E], P[V_A0], P[A1],
            P[V_B0], P[A2], b * P[D_P] * P[A1], b * P[D_P] * P[A2], b * P[A1] * P[A1],
            b * P[A2] * P[A2], b * P[L_P])


@njit(cache=True)
def plant_consts_dummy():
    return (1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@njit(cache=True)
def _f5(x1, x2, x3, x4, x5, w, Ke, dist, pc):
    """Scalar eq. (8), derived hydraulics; ``pc`` from :func:`plant_consts`."""
    iml, imc, Bc, Ks, Be, xe, VA0, a1, VB0, a2, ca1, ca2, cb1, cb2, cf = pc
    iv1 = 1.0 / (VA0 + a1 * x2)
    iv2 = 1.0 / (VB0 - a2 * x2)
    fs = Ks * (x2 - x1)
    return (x3, x4, (-Be * x3 - Ke * (x1 - xe) + fs) * iml, (-Bc * x4 - fs + x5) * imc,
            (ca1 * iv1 + ca2 * iv2) * w - (cb1 * iv1 + cb2 * iv2) * x4 - cf * (iv1 + iv2) * x5
            + dist)


@njit(cache=True)
def rk4_plant(x, w, Ke, h, da, dm, de, pc):
    """One classical RK4 step of the plant with ``w_p`` held and tabulated d1 (start, mid, end)."""
    x1, x2, x3, x4, x5 = x[0], x[1], x[2], x[3], x[4]
    a1, a2, a3, a4, a5 = _f5(x1, x2, x3, x4, x5, w, Ke, da, pc)
    hh = 0.5 * h
    b1, b2, b3, b4, b5 = _f5(x1 + hh * a1, x2 + hh * a2, x3 + hh * a3, x4 + hh * a4,
                             x5 + hh * a5, w, Ke, dm, pc)
    c1, c2, c3, c4, c5 = _f5(x1 + hh * b1, x2 + hh * b2, x3 + hh * b3, x4 + hh * b4,
                             x5 + hh * b5, w, Ke, dm, pc)
    d1_, d2, d3, d4, d5 = _f5(x1 + h * c1, x2 + h * c2, x3 + h * c3, x4 + h * c4, x5 + h * c5,
                              w, Ke, de, pc)
    h6 = h / 6.0
    x[0] = x1 + h6 * (a1 + 2.0 * (b1 + c1) + d1_)
    x[1] = x2 + h6 * (a2 + 2.0 * (b2 + c2) + d2)
    x[2] = x3 + h6 * (a3 + 2.0 * (b3 + c3) + d3)
    x[3] = x4 + h6 * (a4 + 2.0 * (b4 + c4) + d4)
    x[4] = x5 + h6 * (a5 + 2.0 * (b5 + c5) + d5)


@njit(cache=True, inline="always")
def measure(t, x, P, fe):
    """Measured contact force ``F_e = K_e (x_load - x_e) + B_e xdot_load`` [N] and its rate [N/s]."""
    Ke = stiffness(t, P)
    acc = (-P[B_E] * x[2] - Ke * (x[0] - P[X_E]) + P[K_S] * (x[1] - x[0])) / P[M_LOAD]
    fe[0] = Ke * (x[0] - P[X_E]) + P[B_E] * x[2]
    fe[1] = Ke * x[2] + P[B_E] * acc
    return fe


@njit(cache=True, inline="always")
def control(ctrl, t, x, c, r, fe, P, cdot):
    """Dispatch to the law of controller ``ctrl`` (1-4 for C1-C4); returns ``w_p`` [rad/s]."""
    if ctrl == 1:
        return drc.law(t, x, c, r, fe, P, cdot)
    if ctrl == 2:
        return pid_impedance.law(t, x, c, r, fe, P, cdot)
    if ctrl == 3:
        return force_pid.law(t, x, c, r, fe, P, cdot)
    return pid_position.law(t, x, c, r, fe, P, cdot)


@njit(cache=True)
def d1_table(P, dt, n, substeps):
    """d1 (39) at the RK4 stage times ``t_i = i h / 2``, ``h = dt / substeps`` [N/s].

    Entry ``2 (k substeps + j) + s`` is the start (s=0), middle (1) or end (2) of substep ``j``
    of period ``k``.  The exponential and the sine are advanced by exact geometric/rotation
    recurrences, re-anchored with ``exp``/``sin`` every 256 entries (relative error ~1e-14).
    """
    m = 2 * n * substeps + 1
    out = np.zeros(m)
    if P[D1_ON] == 0.0:
        return out
    hh = 0.5 * dt / substeps
    q = math.exp(-P[D1_C] * hh)
    cw = math.cos(P[D1_OM] * hh)
    sw = math.sin(P[D1_OM] * hh)
    e = 0.0
    sn = 0.0
    cs = 1.0
    for i in range(m):
        if i % 256 == 0:
            t = i * hh
            e = math.exp(-P[D1_C] * (t - P[D1_T0]))
            sn = math.sin(P[D1_OM] * t)
            cs = math.cos(P[D1_OM] * t)
        out[i] = (P[D1_A] + P[D1_B] * e) * sn
        e *= q
        sn, cs = sn * cw + cs * sw, cs * cw - sn * sw
    return out


@njit(cache=True, inline="always")
def _aug_rhs2(ctrl, t, x, c, dist, P, pc, out, r, fe, cdot, xd):
    """Continuous control: rates of the augmented state ``(x, c)`` (views) into ``out``; returns
    ``w_p``.  ``dist`` is the tabulated d1; the derived hydraulics use the scalar plant."""
    reference(t, P, r)
    measure(t, x, P, fe)
    w = control(ctrl, t, x, c, r, fe, P, cdot)
    if P[FORM_P] == 0.0:
        f1, f2, f3, f4, f5 = _f5(x[0], x[1], x[2], x[3], x[4], w, stiffness(t, P), dist, pc)
        out[0] = f1
        out[1] = f2
        out[2] = f3
        out[3] = f4
        out[4] = f5
    else:
        plant_rhs_d(t, x, w, dist, P, xd)
        for i in range(5):
            out[i] = xd[i]
    for i in range(NC):
        out[5 + i] = cdot[i]
    return w


@njit(cache=True, inline="always")
def _status(X, P):
    for i in range(X.shape[0]):
        if not math.isfinite(X[i]):
            return 3
    if abs(X[1]) >= P[X_LIM1]:
        return 1
    if abs(X[0]) >= P[X_LIM2]:
        return 2
    if abs(X[4]) > P[F_DIV]:
        return 4
    return 0


@njit(cache=True)
def run(ctrl, P, X0, dt, n, substeps, continuous, T, XL, WL, M, fail):
    """Integrate ``n`` control periods from the augmented state ``X0 = (x, c)``.

    Sampled data (``continuous == False``): at ``t_k = k dt`` the law reads ``x(t_k)``, ``c_k``
    and ``F_r(t_k)``; ``w_p`` is held (zero-order hold) while the plant is integrated with
    ``substeps`` classical RK4 steps; the controller state advances by forward Euler,
    ``c_{k+1} = c_k + dt c'_k``.  Continuous control (``continuous == True``): the augmented
    state is integrated by RK4 with the law evaluated at every stage.

    Logs (when ``T.shape[0] == n + 1``) times, augmented states and ``w_p`` at the samples;
    always fills the metrics ``M`` (:data:`METRIC_NAMES`).  On failure writes
    ``(t, X...)`` into ``fail`` and returns the status code (index into
    :data:`STATUS_MESSAGES`) and the sample index; ``(0, n)`` on success.
    """
    nx = 5 + NC
    X = X0.copy()
    k1 = np.empty(nx)
    k2 = np.empty(nx)
    k3 = np.empty(nx)
    k4 = np.empty(nx)
    Xs = np.empty(nx)
    r = np.empty(4)
    fe = np.empty(2)
    cdot = np.zeros(NC)
    xd = np.empty(5)
    dtab = d1_table(P, dt, n, substeps)
    pc = plant_consts(P) if P[FORM_P] == 0.0 else plant_consts_dummy()
    return _run_loop(ctrl, P, X, dt, n, substeps, continuous, T, XL, WL, M, fail, k1, k2, k3,
                     k4, Xs, r, fe, cdot, xd, dtab, pc)


@njit(cache=True, _nrt=False)
def _run_loop(ctrl, P, X, dt, n, substeps, continuous, T, XL, WL, M, fail, k1, k2, k3, k4, Xs,
              r, fe, cdot, xd, dtab, pc):
    """The time loop of :func:`run` on its preallocated work arrays.

    Compiled without numba's reference counting (``_nrt=False``): nothing is allocated here,
    and with it every array view handed to the inlined laws cost two atomic updates of a shared
    counter (about half of the run time).
    """
    nx = 5 + NC
    log = T.shape[0] == n + 1
    h = dt / substeps
    Xv = X[:5]
    Cv = X[5:]
    Xsv = Xs[:5]
    Csv = Xs[5:]
    t_last = n * dt - 1.0
    sum_e2 = 0.0
    max_e = 0.0
    sum_last = 0.0
    n_last = 0
    xp_min = np.inf
    xp_max = -np.inf
    max_w = 0.0
    status = 0
    k_end = n
    for k in range(n + 1):
        t = k * dt
        # sample: law, logging, metrics
        reference(t, P, r)
        measure(t, X[:5], P, fe)
        w = control(ctrl, t, X[:5], X[5:], r, fe, P, cdot)
        E = r[0] - P[K_S] * (X[1] - X[0])
        ae = abs(E)
        sum_e2 += E * E
        if ae > max_e:
            max_e = ae
        if t >= t_last - 1e-12:
            sum_last += ae
            n_last += 1
        if X[5 + XP] < xp_min:
            xp_min = X[5 + XP]
        if X[5 + XP] > xp_max:
            xp_max = X[5 + XP]
        if not math.isfinite(w):
            status = 3
        elif abs(w) > max_w:
            max_w = abs(w)
        if log:
            T[k] = t
            WL[k] = w
            for i in range(nx):
                XL[k, i] = X[i]
        if status != 0 or k == n:
            k_end = k
            break
        # period [t_k, t_k + dt)
        if continuous:
            for j in range(substeps):
                ts = t + j * h
                base = 2 * (k * substeps + j)
                for i in range(nx):
                    Xs[i] = X[i]
                # one call site for the (inlined) law: the four RK4 stages in a loop
                for st in range(4):
                    if st == 0:
                        tt, dd, kk = ts, dtab[base], k1
                    elif st == 1:
                        tt, dd, kk = ts + 0.5 * h, dtab[base + 1], k2
                    elif st == 2:
                        tt, dd, kk = ts + 0.5 * h, dtab[base + 1], k3
                    else:
                        tt, dd, kk = ts + h, dtab[base + 2], k4
                    _aug_rhs2(ctrl, tt, Xsv, Csv, dd, P, pc, kk, r, fe, cdot, xd)
                    a = h if st == 2 else 0.5 * h
                    if st < 3:
                        for i in range(nx):
                            Xs[i] = X[i] + a * kk[i]
                for i in range(nx):
                    X[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                status = _status(X, P)
                if status != 0:
                    break
        else:
            for i in range(NC):
                X[5 + i] += dt * cdot[i]
            x = X[:5]
            scalar = P[FORM_P] == 0.0
            for j in range(substeps):
                ts = t + j * h
                base = 2 * (k * substeps + j)
                da, dm, de = dtab[base], dtab[base + 1], dtab[base + 2]
                if scalar:
                    rk4_plant(x, w, stiffness(ts, P), h, da, dm, de, pc)
                else:
                    xs = Xs[:5]
                    plant_rhs_d(ts, x, w, da, P, k1)
                    for i in range(5):
                        xs[i] = x[i] + 0.5 * h * k1[i]
                    plant_rhs_d(ts + 0.5 * h, xs, w, dm, P, k2)
                    for i in range(5):
                        xs[i] = x[i] + 0.5 * h * k2[i]
                    plant_rhs_d(ts + 0.5 * h, xs, w, dm, P, k3)
                    for i in range(5):
                        xs[i] = x[i] + h * k3[i]
                    plant_rhs_d(ts + h, xs, w, de, P, k4)
                    for i in range(5):
                        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                status = _status(X, P)
                if status != 0:
                    break
        if status != 0:
            k_end = k
            fail[0] = t + dt
            for i in range(nx):
                fail[1 + i] = X[i]
            break
    if status != 0 and fail[0] != fail[0]:
        fail[0] = k_end * dt
        for i in range(nx):
            fail[1 + i] = X[i]
    cnt = k_end + 1
    M[0] = math.sqrt(sum_e2 / cnt)
    M[1] = max_e
    M[2] = sum_last / n_last if n_last > 0 else np.nan
    M[3] = X[5 + KHAT]
    M[4] = X[5 + BHAT]
    M[5] = xp_min
    M[6] = xp_max
    M[7] = max_w
    return status, k_end


@njit(cache=True, parallel=True)
def batch(ctrl, Ps, X0s, dt, n, substeps, continuous, M, S, FAIL):
    """Run ``Ps.shape[0]`` parameter sets in parallel; metrics into ``M``, statuses into ``S``."""
    nrun = Ps.shape[0]
    for j in prange(nrun):
        T = np.empty(0)
        XL = np.empty((0, 5 + NC))
        WL = np.empty(0)
        st, _ = run(ctrl, Ps[j], X0s[j], dt, n, substeps, continuous, T, XL, WL, M[j], FAIL[j])
        S[j] = st



@njit(cache=True, error_model="numpy", boundscheck=False)
def _soa_rk4(xs, w, ke, da, dm, de, c, h):
    """One classical RK4 step of the plant (8), derived hydraulics, for all runs at once.

    Scalar eq. (8) as in :func:`_f5` with the four stages fused in one loop over the runs (the
    stage values stay in registers; the loop vectorises across runs).

    Compiled without ``fastmath``: with it, the rounding depended on how LLVM had optimised the
    inlined copy, which differs between a kernel compiled in this process and one loaded from
    numba's disk cache (the first run after installing gave other results, up to 1e-4
    relative, than every later run).  IEEE arithmetic gives the same bits on either path.
    """
    iml, imc, Bc, Ks, Be, xe, VA0, a1, VB0, a2, ca1, ca2, cb1, cb2, cf = (
        c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9], c[10], c[11], c[12], c[13],
        c[14])
    hh = 0.5 * h
    h6 = h / 6.0
    x1a, x2a, x3a, x4a, x5a = xs[0], xs[1], xs[2], xs[3], xs[4]
    for j in range(xs.shape[1]):
        x1, x2, x3, x4, x5 = x1a[j], x2a[j], x3a[j], x4a[j], x5a[j]
        wj, kj = w[j], ke[j]
        iml_j, imc_j, Bc_j, Ks_j, Be_j, xe_j = iml[j], imc[j], Bc[j], Ks[j], Be[j], xe[j]
        VA0_j, a1_j, VB0_j, a2_j = VA0[j], a1[j], VB0[j], a2[j]
        ca1_j, ca2_j, cb1_j, cb2_j, cf_j = ca1[j], ca2[j], cb1[j], cb2[j], cf[j]
        # stage 1
        iv1 = 1.0 / (VA0_j + a1_j * x2)
        iv2 = 1.0 / (VB0_j - a2_j * x2)
        fs = Ks_j * (x2 - x1)
        p1 = x3
        p2 = x4
        p3 = (-Be_j * x3 - kj * (x1 - xe_j) + fs) * iml_j
        p4 = (-Bc_j * x4 - fs + x5) * imc_j
        p5 = ((ca1_j * iv1 + ca2_j * iv2) * wj - (cb1_j * iv1 + cb2_j * iv2) * x4
              - cf_j * (iv1 + iv2) * x5 + da)
        s1, s2, s3, s4, s5 = p1, p2, p3, p4, p5
        # stage 2
        y1 = x1 + hh * p1
        y2 = x2 + hh * p2
        y3 = x3 + hh * p3
        y4 = x4 + hh * p4
        y5 = x5 + hh * p5
        iv1 = 1.0 / (VA0_j + a1_j * y2)
        iv2 = 1.0 / (VB0_j - a2_j * y2)
        fs = Ks_j * (y2 - y1)
        p1 = y3
        p2 = y4
        p3 = (-Be_j * y3 - kj * (y1 - xe_j) + fs) * iml_j
        p4 = (-Bc_j * y4 - fs + y5) * imc_j
        p5 = ((ca1_j * iv1 + ca2_j * iv2) * wj - (cb1_j * iv1 + cb2_j * iv2) * y4
              - cf_j * (iv1 + iv2) * y5 + dm)
        s1 += 2.0 * p1
        s2 += 2.0 * p2
        s3 += 2.0 * p3
        s4 += 2.0 * p4
        s5 += 2.0 * p5
        # stage 3
        y1 = x1 + hh * p1
        y2 = x2 + hh * p2
        y3 = x3 + hh * p3
        y4 = x4 + hh * p4
        y5 = x5 + hh * p5
        iv1 = 1.0 / (VA0_j + a1_j * y2)
        iv2 = 1.0 / (VB0_j - a2_j * y2)
        fs = Ks_j * (y2 - y1)
        p1 = y3
        p2 = y4
        p3 = (-Be_j * y3 - kj * (y1 - xe_j) + fs) * iml_j
        p4 = (-Bc_j * y4 - fs + y5) * imc_j
        p5 = ((ca1_j * iv1 + ca2_j * iv2) * wj - (cb1_j * iv1 + cb2_j * iv2) * y4
              - cf_j * (iv1 + iv2) * y5 + dm)
        s1 += 2.0 * p1
        s2 += 2.0 * p2
        s3 += 2.0 * p3
        s4 += 2.0 * p4
        s5 += 2.0 * p5
        # stage 4
        y1 = x1 + h * p1
        y2 = x2 + h * p2
        y3 = x3 + h * p3
        y4 = x4 + h * p4
        y5 = x5 + h * p5
        iv1 = 1.0 / (VA0_j + a1_j * y2)
        iv2 = 1.0 / (VB0_j - a2_j * y2)
        fs = Ks_j * (y2 - y1)
        p1 = y3
        p2 = y4
        p3 = (-Be_j * y3 - kj * (y1 - xe_j) + fs) * iml_j
        p4 = (-Bc_j * y4 - fs + y5) * imc_j
        p5 = ((ca1_j * iv1 + ca2_j * iv2) * wj - (cb1_j * iv1 + cb2_j * iv2) * y4
              - cf_j * (iv1 + iv2) * y5 + de)
        x1a[j] = x1 + h6 * (s1 + p1)
        x2a[j] = x2 + h6 * (s2 + p2)
        x3a[j] = x3 + h6 * (s3 + p3)
        x4a[j] = x4 + h6 * (s4 + p4)
        x5a[j] = x5 + h6 * (s5 + p5)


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
    c = np.empty((15, m))
    for j in range(m):
        pc = plant_consts(Ps[j])
        for i in range(15):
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
    kend = np.full(m, n)
    r = np.empty(4)
    fe = np.empty(2)
    cdot = np.zeros(NC)
    xj = np.empty(5)
    # per-run scalars read at every substep, contiguous over runs (rows of Ps are far apart)
    lim = np.empty((6, m))
    for j in range(m):
        lim[0, j] = Ps[j, K_E]
        lim[1, j] = Ps[j, K_E_FINAL]
        lim[2, j] = Ps[j, T_SWITCH]
        lim[3, j] = Ps[j, X_LIM1]
        lim[4, j] = Ps[j, X_LIM2]
        lim[5, j] = Ps[j, F_DIV]
    _soa_loop(ctrl, Ps, dt, n, substeps, dtab, M, S, FAIL, c, xs, C, w, ke, active, sum_e2,
              max_e, sum_last, xp_min, xp_max, max_w, kend, r, fe, cdot, xj, lim)


@njit(cache=True, _nrt=False)
def _soa_loop(ctrl, Ps, dt, n, substeps, dtab, M, S, FAIL, c, xs, C, w, ke, active, sum_e2,
              max_e, sum_last, xp_min, xp_max, max_w, kend, r, fe, cdot, xj, lim):
    """The time loop of :func:`_soa_block` on its preallocated work arrays, compiled without
    reference counting like :func:`_run_loop` (the per-run rows ``Ps[j]``, ``C[j]`` are views;
    with counting, two threads updating the counter of the shared ``Ps`` serialise)."""
    m = Ps.shape[0]
    n_last = 0
    Ke0, Kef, tsw, lim1, lim2, fdiv = lim[0], lim[1], lim[2], lim[3], lim[4], lim[5]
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
            cj = C[j]
            wj = control(ctrl, t, xj, cj, r, fe, P, cdot)
            E = r[0] - P[K_S] * (xj[1] - xj[0])
            ae = abs(E)
            sum_e2[j] += E * E
            if ae > max_e[j]:
                max_e[j] = ae
            if last:
                sum_last[j] += ae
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
                ke[j] = Kef[j] if ts >= tsw[j] else Ke0[j]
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
