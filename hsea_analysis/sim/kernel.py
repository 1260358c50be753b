"""The compiled time loop of one closed-loop run (sampled-data or continuous RK4) and its parallel batch.

Kept apart from :mod:`hsea_analysis.sim.run` (the labelled, user-facing layer) so that only the
kernels are compiled.  Every function takes the packed parameter vector ``P``
(:mod:`hsea_analysis.model.layout`); the plant is :mod:`hsea_analysis.model.plant`, and the
environment's stiffness at each RK4 stage is its ``stiffness(t, P)`` (a step at ``t_switch``,
or the linear ramp over ``K_e_ramp`` seconds of ``reading.stiffness_change = "ramp"``).

numba's cache alone is keyed on each file's own source; :mod:`hsea_analysis._jitcache` adds the
sources this module imports (transitively), so an edit of an inlined function of
:mod:`hsea_analysis.model.plant` (such as ``stiffness``) recompiles the loop too.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..controllers import drc, force_pid, pid_impedance, pid_position
from ..model.layout import BHAT, F_DIV, FORM_P, K_S, KHAT, NC, X_LIM1, X_LIM2, XP
from ..model.plant import (
    _f5,
    d1,
    d1_table,
    derived_consts,
    measure,
    plant_rhs,
    plant_rhs_d,
    rk4_plant,
    stiffness,
)
from ..model.reference import reference

__all__ = ["STATUS_MESSAGES", "METRIC_NAMES", "N_METRICS", "control", "run", "batch", "batch_log",
           # re-exported from the model, the names this kernel has always offered
           "stiffness", "d1", "d1_table", "plant_rhs", "plant_rhs_d", "measure", "reference"]

STATUS_MESSAGES = ("ok", "piston end-stop |x_cyl| >= x_lim1 (6)-(7)",
                   "load end-stop |x_load| >= x_lim2 (6)", "non-finite state (NaN/inf)",
                   "divergence |F_1| > F_div")

METRIC_NAMES = ("rms_E", "max_E", "mean_abs_E_last_s", "K_e_hat_final", "B_e_hat_final",
                "xp_min", "xp_max", "max_abs_w", "rms_E_contact", "max_E_contact",
                "mean_abs_E_contact_last_s")
"""Metrics of a run: ``E = F_r - F_s`` (25) in the first three, the contact-force error
``E_contact = F_r - F_e`` (``F_e = K_e(t) (x_load - x_e) + B_e xdot_load``, the force measured by
:func:`measure`) in the last three; same sample set (every control instant up to the end or the
failure; the last second for the mean)."""
N_METRICS = len(METRIC_NAMES)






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




@njit(cache=True, inline="always")
def _aug_rhs2(ctrl, t, x, c, dist, P, pc, out, r, fe, cdot, xd, rates):
    """The law at ``(t, x, c)``, and with ``rates`` the rates of the augmented state ``(x, c)``
    (views) into ``out``; returns ``w_p``.  ``r`` and ``fe`` are left holding the reference
    and the measured force at ``t``.  ``dist`` is the tabulated d1; the derived hydraulics use
    the scalar plant."""
    reference(t, P, r)
    measure(t, x, P, fe)
    w = control(ctrl, t, x, c, r, fe, P, cdot)
    if not rates:
        return w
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
    pc = derived_consts(P)  # read only with the derived hydraulics (form_p == 0)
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
    sum_c2 = 0.0
    max_c = 0.0
    sum_last_c = 0.0
    status = 0
    k_end = n
    done = False
    for k in range(n + 1):
        t = k * dt
        for i in range(nx):
            Xs[i] = X[i]
        # the law's one call site (numba inlines it, and every law, where it is called): the
        # sample (stage 0 of the first substep, Xs = X) and, under continuous control, the
        # four RK4 stages of every substep of the period [t_k, t_k + dt)
        j = 0
        st = 0
        while True:
            ts = t + j * h
            base = 2 * (k * substeps + j)
            if st == 0:
                tt, dd, kk = ts, dtab[base], k1
            elif st == 1:
                tt, dd, kk = ts + 0.5 * h, dtab[base + 1], k2
            elif st == 2:
                tt, dd, kk = ts + 0.5 * h, dtab[base + 1], k3
            else:
                tt, dd, kk = ts + h, dtab[base + 2], k4
            w_st = _aug_rhs2(ctrl, tt, Xsv, Csv, dd, P, pc, kk, r, fe, cdot, xd, continuous)
            if j == 0 and st == 0:
                # sample: the law's w_p, logging, metrics (r and fe are those at t_k)
                w = w_st
                Ec = r[0] - fe[0]  # contact-force error
                E = r[0] - P[K_S] * (X[1] - X[0])
                ae = abs(E)
                sum_e2 += E * E
                if ae > max_e:
                    max_e = ae
                ac = abs(Ec)
                sum_c2 += Ec * Ec
                if ac > max_c:
                    max_c = ac
                if t >= t_last - 1e-12:
                    sum_last += ae
                    sum_last_c += ac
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
                    done = True
                    break
                if not continuous:
                    break
            a = h if st == 2 else 0.5 * h
            if st < 3:
                for i in range(nx):
                    Xs[i] = X[i] + a * kk[i]
                st += 1
                continue
            for i in range(nx):
                X[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            status = _status(X, P)
            j += 1
            if status != 0 or j == substeps:
                break
            for i in range(nx):
                Xs[i] = X[i]
            st = 0
        if done:
            break
        if not continuous:
            # period [t_k, t_k + dt): w_p held, the plant by RK4 substeps, c by forward Euler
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
    M[8] = math.sqrt(sum_c2 / cnt)
    M[9] = max_c
    M[10] = sum_last_c / n_last if n_last > 0 else np.nan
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


@njit(cache=True, parallel=True)
def batch_log(ctrl, Ps, X0s, dt, ns, substeps, continuous, T, XL, WL, M, S, FAIL):
    """Run ``Ps.shape[0]`` parameter sets (each its own reference and disturbance, packed in
    ``Ps[j]``) for ``ns[j]`` periods in parallel, logging run ``j`` into ``T[j, :ns[j] + 1]``,
    ``XL[j, :ns[j] + 1]``, ``WL[j, :ns[j] + 1]``; metrics into ``M``, statuses into ``S``."""
    for j in prange(Ps.shape[0]):
        m = ns[j] + 1
        st, _ = run(ctrl, Ps[j], X0s[j], dt, ns[j], substeps, continuous, T[j, :m], XL[j, :m],
                    WL[j, :m], M[j], FAIL[j])
        S[j] = st
