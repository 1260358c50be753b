"""Validation's own compiled closed-loop time loop (sine, septic step or the paper's ramp).

To be replaced (issue 11, round 2): validation owns no time loop; this duplicates the RK4
loops of :mod:`hsea_analysis._sim_kernel` (``_run_loop``) and the septic of
:mod:`hsea_analysis.controllers._common` / :mod:`hsea_analysis.reference`, which ``sim/``
and ``model/reference`` will provide.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..model.hydraulics import series_stiffness
from ..model.layout import K_S, KHAT, NC, X_E, XP
from ..model.reference import septic
from ..params import Params
from ..sim import kernel as _k

__all__ = ["REF_PAPER", "REF_SINE", "REF_STEP", "run_custom"]


REF_SINE, REF_STEP, REF_PAPER = 0, 1, 2
_LOG_CHANNELS = ("F_s", "x_cyl", "x_c")


@njit(cache=True)
def _ref(kind, t, rp, P, r):
    """Reference ``(F_r, F_r', F_r'', F_r''')`` of kind ``kind`` at ``t`` into ``r``.

    0: ``rp[0] + rp[1] sin(rp[2] t)``; 1: ``rp[0] +`` septic step of ``rp[1]`` N from ``rp[2]``
    s over ``rp[3]`` s; 2: the simulator's own ramp (from ``P``).
    """
    if kind == 0:
        F0, a, w = rp[0], rp[1], rp[2]
        s = math.sin(w * t)
        c = math.cos(w * t)
        r[0] = F0 + a * s
        r[1] = a * w * c
        r[2] = -a * w * w * s
        r[3] = -a * w * w * w * c
    elif kind == 1:
        septic((t - rp[2]) / rp[3], rp[0], rp[1], rp[3], r)
    else:
        _k.reference(t, P, r)


@njit(cache=True)
def _aug(ctrl, t, X, kind, rp, P, out, r, fe, cdot, xd):
    """Continuous control: rate of the augmented state under reference ``kind``."""
    x = X[:5]
    c = X[5:]
    _ref(kind, t, rp, P, r)
    _k.measure(t, x, P, fe)
    w = _k.control(ctrl, t, x, c, r, fe, P, cdot)
    _k.plant_rhs(t, x, w, P, xd)
    for i in range(5):
        out[i] = xd[i]
    for i in range(NC):
        out[5 + i] = cdot[i]
    return w


@njit(cache=True)
def _log(k, t, X, kind, rp, P, r, L):
    Kes = series_stiffness(X[5 + KHAT], P[K_S])
    _ref(kind, t, rp, P, r)
    L[k, 0] = P[K_S] * (X[1] - X[0])
    L[k, 1] = X[1]
    L[k, 2] = P[X_E] + r[0] / Kes + X[5 + XP]


@njit(cache=True)
def _run(ctrl, P, X0, dt, n, substeps, continuous, kind, rp, L):
    """``n`` control periods from ``X0`` (as :func:`_sim_kernel.run`, general reference).

    Logs ``(F_s, x_cyl, x_c)`` at the samples into ``L[:n + 1]``; returns ``(status, k_end)``.
    Sampled data: law at ``t_k`` with ``r(t_k)``, ``w_p`` held over the period, controller state
    by forward Euler, plant by ``substeps`` RK4 steps; continuous: RK4 on the augmented state.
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
    p1 = np.empty(5)
    p2 = np.empty(5)
    p3 = np.empty(5)
    p4 = np.empty(5)
    ps = np.empty(5)
    h = dt / substeps
    status = 0
    for k in range(n + 1):
        t = k * dt
        _log(k, t, X, kind, rp, P, r, L)
        if k == n:
            return 0, n
        if continuous:
            for j in range(substeps):
                ts = t + j * h
                _aug(ctrl, ts, X, kind, rp, P, k1, r, fe, cdot, xd)
                for i in range(nx):
                    Xs[i] = X[i] + 0.5 * h * k1[i]
                _aug(ctrl, ts + 0.5 * h, Xs, kind, rp, P, k2, r, fe, cdot, xd)
                for i in range(nx):
                    Xs[i] = X[i] + 0.5 * h * k2[i]
                _aug(ctrl, ts + 0.5 * h, Xs, kind, rp, P, k3, r, fe, cdot, xd)
                for i in range(nx):
                    Xs[i] = X[i] + h * k3[i]
                _aug(ctrl, ts + h, Xs, kind, rp, P, k4, r, fe, cdot, xd)
                for i in range(nx):
                    X[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        else:
            _ref(kind, t, rp, P, r)
            _k.measure(t, X[:5], P, fe)
            w = _k.control(ctrl, t, X[:5], X[5:], r, fe, P, cdot)
            for i in range(NC):
                X[5 + i] += dt * cdot[i]
            x = X[:5]
            for j in range(substeps):
                ts = t + j * h
                _k.plant_rhs(ts, x, w, P, p1)
                for i in range(5):
                    ps[i] = x[i] + 0.5 * h * p1[i]
                _k.plant_rhs(ts + 0.5 * h, ps, w, P, p2)
                for i in range(5):
                    ps[i] = x[i] + 0.5 * h * p2[i]
                _k.plant_rhs(ts + 0.5 * h, ps, w, P, p3)
                for i in range(5):
                    ps[i] = x[i] + h * p3[i]
                _k.plant_rhs(ts + h, ps, w, P, p4)
                for i in range(5):
                    x[i] += h / 6.0 * (p1[i] + 2.0 * p2[i] + 2.0 * p3[i] + p4[i])
        status = _k._status(X, P)
        if status != 0:
            return status, k
    return status, n


@njit(cache=True, parallel=True)
def _batch(ctrl, P, X0, dt, ns, substeps, continuous, kind, RP, L, S):
    for j in prange(ns.shape[0]):
        st, _ = _run(ctrl, P, X0, dt, ns[j], substeps, continuous, kind, RP[j], L[j])
        S[j] = st


def _check_ctrl(controller: str) -> int:
    from ..controllers import CONTROLLERS

    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {CONTROLLERS}; got {controller!r}")
    return CONTROLLERS.index(controller) + 1


def run_custom(params: Params, controller: str, P: np.ndarray, X0: np.ndarray, *, kind: int,
               rp, t_final, continuous: bool, dt: float | None = None,
               substeps: int | None = None):
    """Closed-loop runs under a sine, step or the paper's reference (one or many).

    Parameters
    ----------
    params : Params
        Supplies the default ``run.dt`` and ``run.substeps``.
    controller : {"C1", "C2", "C3", "C4"}
    P, X0 : ndarray
        Packed parameters and initial augmented state (:func:`operating_point` or
        :func:`hsea_analysis.simulate.scenario_setup`).
    kind : int
        ``REF_SINE`` (``rp = (F0, amplitude, omega)``), ``REF_STEP`` (``rp = (F0, dF, t0,
        t_rise)``, septic) or ``REF_PAPER`` (the ramp in ``P``).
    rp : array_like, shape (m, 4) or (4,)
        Reference parameters per run.
    t_final : float or array_like, shape (m,)
        Run lengths [s].
    continuous : bool
        Continuous control instead of the zero-order hold at ``dt``.

    Returns
    -------
    t : list of ndarray
        Sample times per run [s].
    logs : list of ndarray, shape (n_j + 1, 3)
        ``(F_s [N], x_cyl [m], x_c [m])`` at the samples (NaN after a failure).
    status : ndarray of int
        0 for success, else an index into ``_sim_kernel.STATUS_MESSAGES``.
    """
    ctrl = _check_ctrl(controller)
    dt = params.run.dt if dt is None else float(dt)
    substeps = params.run.substeps if substeps is None else int(substeps)
    RP = np.atleast_2d(np.asarray(rp, float))
    if RP.shape[1] < 4:
        RP = np.hstack([RP, np.zeros((RP.shape[0], 4 - RP.shape[1]))])
    tf = np.broadcast_to(np.asarray(t_final, float), (RP.shape[0],))
    if not dt > 0 or substeps < 1 or np.any(~(tf > 0)):
        raise ValueError(f"need dt > 0, substeps >= 1 and t_final > 0; got dt={dt}, "
                         f"substeps={substeps}, t_final={tf}")
    ns = np.round(tf / dt).astype(np.int64)
    L = np.full((RP.shape[0], int(ns.max()) + 1, len(_LOG_CHANNELS)), np.nan)
    S = np.zeros(RP.shape[0], np.int64)
    _batch(ctrl, np.asarray(P, float), np.asarray(X0, float), dt, ns, substeps,
           bool(continuous), int(kind), RP, L, S)
    ts = [np.arange(n + 1) * dt for n in ns]
    logs = [L[j, :n + 1] for j, n in enumerate(ns)]
    return ts, logs, S
