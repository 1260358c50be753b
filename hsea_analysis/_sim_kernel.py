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
from .controllers._layout import (B_CYL, B_E, BETA_P, BHAT, D1_A, D1_B, D1_C, D1_OM, D1_ON,
                                  D1_T0, F_DIV, K_E, K_E_FINAL, K_S, KHAT, M_CYL, M_LOAD, NC,
                                  T_SWITCH, X_E, X_LIM1, X_LIM2, XP)

__all__ = ["STATUS_MESSAGES", "plant_rhs", "control", "run", "batch", "N_METRICS", "METRIC_NAMES"]

STATUS_MESSAGES = ("ok", "piston end-stop |x_cyl| >= x_lim1 (6)-(7)",
                   "load end-stop |x_load| >= x_lim2 (6)", "non-finite state (NaN/inf)",
                   "divergence |F_1| > F_div")

METRIC_NAMES = ("rms_E", "max_E", "mean_abs_E_last_s", "K_e_hat_final", "B_e_hat_final",
                "xp_min", "xp_max", "max_abs_w")
N_METRICS = len(METRIC_NAMES)


@njit(cache=True)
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
    Ke = stiffness(t, P)
    a, b, f = hydraulics(x[1], P[BETA_P], P)
    out[0] = x[2]
    out[1] = x[3]
    out[2] = (-P[B_E] * x[2] - Ke * (x[0] - P[X_E]) + P[K_S] * (x[1] - x[0])) / P[M_LOAD]
    out[3] = (-P[B_CYL] * x[3] - P[K_S] * (x[1] - x[0]) + x[4]) / P[M_CYL]
    out[4] = a * w + b * x[3] + f * x[4] + d1(t, P)


@njit(cache=True)
def measure(t, x, P, fe):
    """Measured contact force ``F_e = K_e (x_load - x_e) + B_e xdot_load`` [N] and its rate [N/s]."""
    Ke = stiffness(t, P)
    acc = (-P[B_E] * x[2] - Ke * (x[0] - P[X_E]) + P[K_S] * (x[1] - x[0])) / P[M_LOAD]
    fe[0] = Ke * (x[0] - P[X_E]) + P[B_E] * x[2]
    fe[1] = Ke * x[2] + P[B_E] * acc
    return fe


@njit(cache=True)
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
def _aug_rhs(ctrl, t, X, P, out, r, fe, cdot, xd):
    """Continuous control: derivative of the augmented state ``(x, c)``; returns ``w_p``."""
    x = X[:5]
    c = X[5:]
    reference(t, P, r)
    measure(t, x, P, fe)
    w = control(ctrl, t, x, c, r, fe, P, cdot)
    plant_rhs(t, x, w, P, xd)
    for i in range(5):
        out[i] = xd[i]
    for i in range(NC):
        out[5 + i] = cdot[i]
    return w


@njit(cache=True)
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
    log = T.shape[0] == n + 1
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
    h = dt / substeps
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
                _aug_rhs(ctrl, ts, X, P, k1, r, fe, cdot, xd)
                for i in range(nx):
                    Xs[i] = X[i] + 0.5 * h * k1[i]
                _aug_rhs(ctrl, ts + 0.5 * h, Xs, P, k2, r, fe, cdot, xd)
                for i in range(nx):
                    Xs[i] = X[i] + 0.5 * h * k2[i]
                _aug_rhs(ctrl, ts + 0.5 * h, Xs, P, k3, r, fe, cdot, xd)
                for i in range(nx):
                    Xs[i] = X[i] + h * k3[i]
                _aug_rhs(ctrl, ts + h, Xs, P, k4, r, fe, cdot, xd)
                for i in range(nx):
                    X[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                status = _status(X, P)
                if status != 0:
                    break
        else:
            for i in range(NC):
                X[5 + i] += dt * cdot[i]
            x = X[:5]
            xs = Xs[:5]
            for j in range(substeps):
                ts = t + j * h
                plant_rhs(ts, x, w, P, k1)
                for i in range(5):
                    xs[i] = x[i] + 0.5 * h * k1[i]
                plant_rhs(ts + 0.5 * h, xs, w, P, k2)
                for i in range(5):
                    xs[i] = x[i] + 0.5 * h * k2[i]
                plant_rhs(ts + 0.5 * h, xs, w, P, k3)
                for i in range(5):
                    xs[i] = x[i] + h * k3[i]
                plant_rhs(ts + h, xs, w, P, k4)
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

