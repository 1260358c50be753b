"""Validation of the linear analysis against the nonlinear simulator (issue 6, section 5).

Three comparisons, each between the nonlinear closed loop of :mod:`hsea_analysis.simulate` and a
linear model of it:

* **Steady-state error** over a K_e sweep: the simulator's ``E = F_r - F_s`` at the end of the
  paper's ramp against Theorem 1's ``e_ss`` (34) in its corrected form
  ``e_ss = K_t/(K_t + K_es) (F_r - K_es x_r + K_es x_e)``, in a case where it is **not** zero
  (a frozen, wrong stiffness estimate, so ``x_r = x_e + F_r/K_es_hat`` with
  ``K_es_hat != K_es``), in the exact case, and with ``x_e != 0`` where the printed (34) and the
  corrected one differ.  Residuals are explained by switching off the disturbance d1 (39), the
  bulk-modulus mismatch (section 4.1.2) and sampling one at a time.
* **Small-signal step responses** about an operating point: the simulator against the ideal loop
  of Theorem 1 (Proposition 1's ``x_cyl = x_c``) and against a full-order linearisation.
* **Empirical frequency response**: the simulator driven by small sinusoids in ``F_r``; the
  magnitude and phase of ``F_s`` fitted by least squares over an integer number of periods after
  the transient, against the linear ``F_s/F_r``.  The frequency characterisation the paper
  leaves as future work (section 5).

The sinusoid and step runs need a reference the simulator's compiled loop does not offer (it
tracks the paper's ramp only), so this module has its own compiled time loop; it calls the
simulator's compiled plant and control laws (:mod:`hsea_analysis._sim_kernel`) unchanged and is
checked against :func:`hsea_analysis.simulate.simulate` on the paper's ramp.

The full-order linear model is :func:`hsea_analysis.linearize.full_order_loop` (analytic,
sympy-generated Jacobians) for continuous control where it applies (C1, C2).  For the sampled
loop this module linearises the same compiled plant and laws numerically
(:func:`full_order_model`: central differences with respect to the state **and** to the
reference ``(F_r, F_r', F_r'', F_r''')``, which the DRC uses through ``x_c'''``), and discretises
it as the simulator runs it (ZOH on ``w_p``, forward-Euler controller states); the two
linearisations are cross-checked in the tests.

Finding recorded by the amplitude check: under continuous control the C1 loop is *exactly*
linear from ``F_r`` to ``F_s``: ``alpha``, ``beta`` and ``phi`` all scale with ``beta_e`` and
share the volume dependence, so with ``r = beta_p/beta_c`` the plant gets
``F_1' = r (xdot_5eq - k z3)`` at any piston position, and ``z3' = (r - 1) xdot_5eq - r k z3``
with ``x_5eq`` linear in the states and the reference; its measured response does not depend
on the drive amplitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

from .sim import kernel as _k
from .checks import Check
from .model.layout import CTRL_STATE_NAMES, INTEG, K_S, KHAT, NC, VP, X_E, XP, idx
from .params import Params

__all__ = [
    "fit_sine",
    "ess_formula",
    "ess_formula_printed",
    "run_custom",
    "operating_point",
    "FullOrderModel",
    "full_order_model",
    "best_pid_displacement",
    "REF_SINE",
    "REF_STEP",
    "REF_PAPER",
    "EssSweep",
    "ess_sweep",
    "StepComparison",
    "step_comparison",
    "FrequencyResponse",
    "empirical_frequency_response",
    "ValidationAnalysis",
    "analyse",
]

REF_SINE, REF_STEP, REF_PAPER = 0, 1, 2
_LOG_CHANNELS = ("F_s", "x_cyl", "x_c")


# ============================================================================ least squares


def fit_sine(t, y, omega: float):
    """Least-squares fit ``y ~ c0 + a cos(omega t) + b sin(omega t)``.

    Parameters
    ----------
    t : array_like
        Sample times [s].
    y : array_like
        Samples (any unit).
    omega : float
        Known angular frequency [rad/s].

    Returns
    -------
    phasor : complex
        ``b + j a``: ``y ~ c0 + |phasor| sin(omega t + angle(phasor))``.
    offset : float
        ``c0``.
    rms_residual : float
        RMS of the fit residual (unit of ``y``).

    Notes
    -----
    Over an integer number of periods of uniformly spaced samples the three regressors are
    orthogonal, so the fit is the discrete Fourier coefficient at ``omega``; the least-squares
    form also holds on any window.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 2 * np.pi, 1001)
    >>> p, c0, _ = fit_sine(t, 1.5 + 2 * np.sin(t + 0.3), 1.0)
    >>> round(abs(p), 12), round(float(np.angle(p)), 12), round(c0, 12)
    (2.0, 0.3, 1.5)
    """
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    if t.shape != y.shape or t.ndim != 1 or t.size < 4:
        raise ValueError(f"t and y must be 1-D of the same length >= 4; got {t.shape}, {y.shape}")
    if not omega > 0:
        raise ValueError(f"omega must be > 0 rad/s; got {omega!r}")
    tc = t - t[0]
    ph = omega * tc
    X = np.stack([np.ones_like(t), np.cos(ph), np.sin(ph)], axis=1)
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    res = y - X @ coef
    # re-reference the phase from t[0] to t = 0
    p = (coef[2] + 1j * coef[1]) * np.exp(-1j * omega * t[0])
    return complex(p), float(coef[0]), float(np.sqrt(np.mean(res ** 2)))


# ============================================================================ formula (34)


def _series(K_e, K_s):
    return K_e * K_s / (K_e + K_s)


def ess_formula(params: Params, K_e, K_e_hat=None, F_r=None, x_e=None):
    """Steady-state force error of the ideal loop, Theorem 1's (34) in its corrected form [N].

    ``e_ss = K_t/(K_t + K_es) (F_r - K_es x_r + K_es x_e)`` with ``x_r = x_e + F_r/K_es_hat``
    (28), ``K_es = K_e K_s/(K_e + K_s)`` (29) and ``K_es_hat`` the same with ``K_e_hat``.

    Parameters
    ----------
    params : Params
        ``plant.K_s``, ``impedance.K_t``; defaults ``F_r = reference.F_max``, ``x_e =
        environment.x_e``.
    K_e : array_like
        True environment stiffness [N/m].
    K_e_hat : array_like, optional
        Stiffness the controller uses in (28) [N/m]; default ``K_e`` (exact, ``e_ss = 0``).
    F_r, x_e : float, optional
        Final reference force [N] and environment location [m].
    """
    K_e = np.asarray(K_e, float)
    K_e_hat = K_e if K_e_hat is None else np.asarray(K_e_hat, float)
    F_r = params.reference.F_max if F_r is None else float(F_r)
    x_e = params.environment.x_e if x_e is None else float(x_e)
    Ks, Kt = params.plant.K_s, params.impedance.K_t
    Kes = _series(K_e, Ks)
    x_r = x_e + F_r / _series(K_e_hat, Ks)
    return Kt / (Kt + Kes) * (F_r - Kes * x_r + Kes * x_e)


def ess_formula_printed(params: Params, K_e, K_e_hat=None, F_r=None, x_e=None):
    """The printed (34), ``K_t/(K_t + K_es) (F_r - K_es x_r - K_es x_e)`` [N] (same arguments)."""
    K_e = np.asarray(K_e, float)
    K_e_hat = K_e if K_e_hat is None else np.asarray(K_e_hat, float)
    F_r = params.reference.F_max if F_r is None else float(F_r)
    x_e = params.environment.x_e if x_e is None else float(x_e)
    Ks, Kt = params.plant.K_s, params.impedance.K_t
    Kes = _series(K_e, Ks)
    x_r = x_e + F_r / _series(K_e_hat, Ks)
    return Kt / (Kt + Kes) * (F_r - Kes * x_r - Kes * x_e)


# ============================================================================ compiled loop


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
        F0, dF, t0, T = rp[0], rp[1], rp[2], rp[3]
        tau = (t - t0) / T
        if tau <= 0.0:
            r[0] = F0
            r[1] = 0.0
            r[2] = 0.0
            r[3] = 0.0
        elif tau >= 1.0:
            r[0] = F0 + dF
            r[1] = 0.0
            r[2] = 0.0
            r[3] = 0.0
        else:
            t2 = tau * tau
            t3 = t2 * tau
            t4 = t3 * tau
            r[0] = F0 + dF * t4 * (35.0 - 84.0 * tau + 70.0 * t2 - 20.0 * t3)
            r[1] = dF / T * t3 * (140.0 - 420.0 * tau + 420.0 * t2 - 140.0 * t3)
            r[2] = dF / (T * T) * t2 * (420.0 - 1680.0 * tau + 2100.0 * t2 - 840.0 * t3)
            r[3] = dF / (T * T * T) * tau * (840.0 - 5040.0 * tau + 8400.0 * t2 - 4200.0 * t3)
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
    Kes = X[5 + KHAT] * P[K_S] / (X[5 + KHAT] + P[K_S])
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
    from .controllers import CONTROLLERS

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


# ============================================================================ operating point


def operating_point(params: Params, controller: str, F0: float, *, K_e: float | None = None,
                    B_e: float | None = None, **overrides):
    """Packed parameters and the equilibrium augmented state at contact force ``F0`` [N].

    The estimate is frozen at the true ``K_e``, ``B_e`` (scenario ``known``), d1 off unless
    ``d1_on=True`` is passed.  Equilibrium: velocities zero, ``F_1 = F_s = F_e = F0``,
    ``x_load = x_e + F0/K_e``, ``x_cyl = x_load + F0/K_s``, ``x_p = v_p = 0``; the pump supplies
    the leakage, ``w_p = -phi F0/alpha`` (through the PID integrator for C2/C4).

    Returns
    -------
    P : ndarray
    X0 : ndarray, shape (10,)
    """
    from .sim import scenario_setup

    overrides.setdefault("d1_on", False)
    env = params.environment
    K_e = env.K_e if K_e is None else float(K_e)
    B_e = env.B_e if B_e is None else float(B_e)
    P, X0 = scenario_setup(params, "known", K_e=K_e, B_e=B_e, **overrides)
    Ks = P[idx("K_s")]
    x1 = P[idx("x_e")] + F0 / K_e
    x2 = x1 + F0 / Ks
    if abs(x2) >= 0.9 * P[idx("x_lim1")]:
        raise ValueError(f"operating point F0 = {F0} N puts x_cyl = {x2:.4g} m beyond 90 % of "
                         f"the stroke x_lim1 = {P[idx('x_lim1')]:.4g} m; lower F0")
    X0[:5] = (x1, x2, 0.0, 0.0, F0)
    V1 = P[idx("V_A0")] + P[idx("A1")] * x2
    V2 = P[idx("V_B0")] - P[idx("A2")] * x2
    a = P[idx("D_p")] * (P[idx("A1")] / V1 + P[idx("A2")] / V2)
    f = -P[idx("L_p")] * (1.0 / V1 + 1.0 / V2)
    w_op = -f * F0 / a
    if controller in ("C2", "C4"):
        from .linear import pid_integral_state

        X0[5 + INTEG] = pid_integral_state(w_op, P[idx("ki2")], P[idx("sign2")])
    elif controller == "C3":
        raise ValueError("C3 (force PID) has no position inner loop to validate here")
    return P, X0


# ============================================================================ linearisation


@dataclass(frozen=True)
class FullOrderModel:
    """Linearised closed loop ``X' = A X + B r``, ``F_s = C X`` about an equilibrium.

    ``r = (F_r, F_r', F_r'', F_r''')`` (the DRC uses all four through ``x_c'''``).  Also the
    pieces for the sampled loop: plant ``(A_p, B_p)`` (5 states, input ``w_p``), law gradient
    ``K_x`` (state), ``K_r`` (reference), controller-state rates ``C_x``, ``C_r``.
    """

    controller: str
    states: tuple
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    A_p: np.ndarray
    B_p: np.ndarray
    K_x: np.ndarray
    K_r: np.ndarray
    C_x: np.ndarray
    C_r: np.ndarray
    op: dict

    def response(self, w) -> np.ndarray:
        """Continuous ``F_s/F_r`` at ``w`` [rad/s] with ``r = F_r (1, s, s^2, s^3)``."""
        w = np.atleast_1d(np.asarray(w, float))
        n = self.A.shape[0]
        out = np.empty(w.size, complex)
        for i, wi in enumerate(w):
            s = 1j * wi
            v = np.array([1.0, s, s * s, s ** 3])
            out[i] = (self.C @ np.linalg.solve(s * np.eye(n) - self.A, self.B @ v))[0]
        return out

    def discrete(self, dt: float):
        """``(M, N)`` of ``X_{k+1} = M X_k + N r_k`` with the law sampled at ``dt`` (ZOH, Euler).

        As the simulator: ``w_k = K_x X_k + K_r r_k`` held, plant discretised exactly, controller
        states ``c_{k+1} = c_k + dt (C_x X_k + C_r r_k)``.
        """
        from scipy.linalg import expm

        n = self.A.shape[0]
        aug = np.zeros((6, 6))
        aug[:5, :5] = self.A_p
        aug[:5, 5:] = self.B_p
        E = expm(aug * dt)
        Phi, Gam = E[:5, :5], E[:5, 5:]
        M = np.zeros((n, n))
        N = np.zeros((n, 4))
        M[:5, :5] = Phi
        M[:5] += Gam @ self.K_x
        N[:5] = Gam @ self.K_r
        M[5:] = dt * self.C_x
        M[5:, 5:] += np.eye(n - 5)
        N[5:] = dt * self.C_r
        return M, N

    def discrete_response(self, w, dt: float) -> np.ndarray:
        """Sampled ``F_s/F_r`` at ``w`` [rad/s] (samples of a sampled sinusoid)."""
        M, N = self.discrete(dt)
        w = np.atleast_1d(np.asarray(w, float))
        n = M.shape[0]
        out = np.empty(w.size, complex)
        for i, wi in enumerate(w):
            s = 1j * wi
            v = np.array([1.0, s, s * s, s ** 3])
            z = np.exp(s * dt)
            out[i] = (self.C @ np.linalg.solve(z * np.eye(n) - M, N @ v))[0]
        return out


def full_order_model(params: Params, controller: str, F0: float, *, K_e=None, B_e=None,
                     rel_step: float = 1e-6, **overrides) -> FullOrderModel:
    """Central-difference linearisation of the simulated closed loop about ``F0`` [N].

    Parameters
    ----------
    params : Params
    controller : {"C1", "C2", "C4"}
    F0 : float
        Contact force at the operating point [N] (:func:`operating_point`).
    K_e, B_e : float, optional
        Environment [N/m, N s/m]; default ``params.environment``.
    rel_step : float
        Difference step relative to each coordinate's scale.
    **overrides
        Passed to :func:`operating_point` (``D_p``, ``beta_p``, ``beta_c`` ...).

    Notes
    -----
    Differentiates ``_sim_kernel.plant_rhs`` (d1 off) and the compiled law (``w_p`` and the
    controller-state rates) with respect to the active states (plant; ``x_p``, ``v_p``; the
    integral for C2/C4) and to ``r``.  The equilibrium is checked by the residual of the rate.
    """
    ctrl = _check_ctrl(controller)
    P, X0 = operating_point(params, controller, F0, K_e=K_e, B_e=B_e, **overrides)
    active = [0, 1, 2, 3, 4, 5 + XP, 5 + VP] + ([5 + INTEG] if controller in ("C2", "C4") else [])
    if controller == "C4":
        active = [0, 1, 2, 3, 4, 5 + INTEG]
    n = len(active)
    r0 = np.array([F0, 0.0, 0.0, 0.0])
    fe = np.empty(2)
    cdot = np.zeros(NC)
    xd = np.empty(5)

    def law(X, r):
        _k.measure(0.0, X[:5], P, fe)
        w = _k.control(ctrl, 0.0, X[:5], X[5:], r, fe, P, cdot)
        return w, cdot.copy()

    def plant(x, w):
        _k.plant_rhs(0.0, x, w, P, xd)
        return xd.copy()

    w0, c0 = law(X0, r0)
    f0 = plant(X0[:5], w0)
    scale = np.array([1e-3, 1e-3, 1e-2, 1e-2, max(abs(F0), 1.0), 1e-3, 1e-2, 1e-3, 1.0, 1.0])
    resid = np.abs(np.r_[f0, c0[[XP, VP]]]) / np.r_[scale[:5], scale[5:7]]
    if np.max(resid) > 1e-6:
        raise ValueError(f"{controller}: F0 = {F0} N is not an equilibrium (rate {f0}, {c0})")
    A_p = np.zeros((5, 5))
    for j in range(5):
        h = rel_step * scale[j]
        d = np.zeros(5)
        d[j] = h
        A_p[:, j] = (plant(X0[:5] + d, w0) - plant(X0[:5] - d, w0)) / (2 * h)
    hw = rel_step * max(1.0, abs(w0))
    B_p = ((plant(X0[:5], w0 + hw) - plant(X0[:5], w0 - hw)) / (2 * hw))[:, None]
    cidx = [a - 5 for a in active if a >= 5]
    K_x = np.zeros((1, n))
    C_x = np.zeros((n - 5, n))
    for jj, j in enumerate(active):
        h = rel_step * scale[j]
        d = np.zeros(5 + NC)
        d[j] = h
        wp, cp = law(X0 + d, r0)
        wm, cm = law(X0 - d, r0)
        K_x[0, jj] = (wp - wm) / (2 * h)
        C_x[:, jj] = (cp[cidx] - cm[cidx]) / (2 * h)
    K_r = np.zeros((1, 4))
    C_r = np.zeros((n - 5, 4))
    rs = np.array([max(abs(F0), 1.0), 1.0, 1.0, 1.0])
    for j in range(4):
        h = rel_step * rs[j]
        d = np.zeros(4)
        d[j] = h
        wp, cp = law(X0, r0 + d)
        wm, cm = law(X0, r0 - d)
        K_r[0, j] = (wp - wm) / (2 * h)
        C_r[:, j] = (cp[cidx] - cm[cidx]) / (2 * h)
    A = np.zeros((n, n))
    A[:5, :5] = A_p
    A[:5] += B_p @ K_x
    A[5:] = C_x
    B = np.zeros((n, 4))
    B[:5] = B_p @ K_r
    B[5:] = C_r
    Ks = P[idx("K_s")]
    C = np.zeros((1, n))
    C[0, 0], C[0, 1] = -Ks, Ks
    names = tuple(("x_load", "x_cyl", "xdot_load", "xdot_cyl", "F_1") + CTRL_STATE_NAMES)
    op = {"F0_N": float(F0), "x_cyl_m": float(X0[1]), "x_load_m": float(X0[0]),
          "w_p_rad_s": float(w0), "K_e": float(P[idx("K_e")]), "B_e": float(P[idx("B_e")]),
          "P": P, "X0": X0}
    return FullOrderModel(controller, tuple(names[a] for a in active), A, B, C, A_p, B_p, K_x,
                          K_r, C_x, C_r, op)


# ============================================================================ e_ss sweep


def _wrap_deg(d):
    return (np.asarray(d, float) + 180.0) % 360.0 - 180.0


def _clean(v):
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, np.ndarray):
        return _clean(v.tolist())
    if isinstance(v, (np.floating, np.integer, np.bool_)):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


@dataclass(frozen=True)
class EssSweep:
    """Simulated against predicted steady-state force error over ``K_e`` for several configurations.

    Attributes
    ----------
    controller : str
    mode : str
        ``"continuous"`` or ``"sampled dt=..."``.
    K_e : ndarray
        Environment stiffness [N/m].
    cases : dict
        ``label -> dict(K_e_hat, x_e, formula, printed, sim_abs, status, description)``:
        ``formula`` the corrected (34), ``printed`` the printed (34), ``sim_abs`` the simulator's
        mean ``|E|`` over the last second [N] (``simulate_batch``), ``status`` per run.
    signs : list of dict
        Signed mean ``E`` of single runs (:func:`simulate`) at a few ``K_e`` against the formula.
    rel_floor : float
        ``|e_ss|`` [N] below which the relative difference is not formed.
    dense : dict
        The formulas on a fine K_e grid (for plots): ``K_e``, ``wrong_estimate``,
        ``x_e_offset_corrected``, ``x_e_offset_printed`` [N].
    """

    controller: str
    mode: str
    t_final: float
    K_e: np.ndarray
    cases: dict
    signs: list
    rel_floor: float
    dense: dict = field(default_factory=dict)
    overrides: dict = field(default_factory=dict)

    def rows(self, label: str) -> list:
        c = self.cases[label]
        out = []
        for i, K in enumerate(c.get("K_e", self.K_e)):
            f = float(c["formula"][i])
            s = float(c["sim_abs"][i])
            rel = (s - abs(f)) / abs(f) if abs(f) >= self.rel_floor and c["status"][i] == 0 \
                else math.nan
            out.append({"case": label, "K_e": float(K), "K_e_hat": float(c["K_e_hat"][i]),
                        "x_e_m": float(c["x_e"]), "e_ss_formula_N": f,
                        "e_ss_printed_N": float(c["printed"][i]), "e_ss_sim_N": s,
                        "abs_diff_N": abs(s - abs(f)) if c["status"][i] == 0 else math.nan,
                        "rel_diff": rel, "status": int(c["status"][i])})
        return out

    def worst(self, label: str) -> dict:
        """Largest relative and absolute differences of one case (failed runs excluded)."""
        rows = self.rows(label)
        rel = [abs(r["rel_diff"]) for r in rows if math.isfinite(r["rel_diff"])]
        ab = [r["abs_diff_N"] for r in rows if math.isfinite(r["abs_diff_N"])]
        return {"max_abs_rel_diff": max(rel) if rel else math.nan,
                "max_abs_diff_N": max(ab) if ab else math.nan,
                "n_ok": sum(r["status"] == 0 for r in rows), "n": len(rows)}


def _grid_in_stroke(params: Params, K_e_hat, x_e, n, lo=1e2, hi=None, frac=0.5):
    """``n`` log-spaced K_e on [lo, hi] keeping the predicted steady ``|x_c| < frac x_lim1``."""
    hi = 100.0 * params.environment.K_e if hi is None else hi
    cand = np.geomspace(lo, hi, 400)
    Kh = cand if K_e_hat is None else np.full_like(cand, K_e_hat)
    e = ess_formula(params, cand, Kh, x_e=x_e)
    xc = x_e + params.reference.F_max / _series(Kh, params.plant.K_s) + e / params.impedance.K_t
    ok = np.abs(xc) < frac * params.plant.x_lim1
    if not ok.any():
        raise ValueError("no K_e keeps the steady piston position inside half the stroke")
    return np.geomspace(cand[ok][0], hi, n)


def ess_sweep(params: Params, controller: str = "C1", *, continuous: bool = True,
              dt: float | None = None, substeps: int | None = None, n: int = 24,
              t_final: float = 15.0, K_e_hat: float | None = None, x_e_offset: float | None = None,
              residual_cases: bool = True, sign_points: int = 3, extra_modes: dict | None = None,
              stroke_fraction: float = 0.6, **overrides) -> EssSweep:
    """Steady-state error of the simulator against (34) over a ``K_e`` sweep.

    Parameters
    ----------
    controller : {"C1", "C2", "C4"}
    continuous, dt, substeps
        Control mode (C1 with the paper's gains needs continuous control or a short ``dt``).
    n : int
        Number of K_e values (log-spaced, chosen so the steady piston position stays inside half
        the stroke).
    t_final : float
        Run length [s]; the error is the mean ``|E|`` over the last second.
    K_e_hat : float, optional
        The frozen, wrong estimate used in (28) [N/m]; default ``adaptation.K_e_hat0``.
    x_e_offset : float, optional
        Environment location of the ``x_e != 0`` case [m]; default ``0.2 x_lim1``.
    residual_cases : bool
        Also run the wrong-estimate case with d1 off, and with d1 off and the controller's bulk
        modulus equal to the plant's.
    extra_modes : dict, optional
        ``label -> dict(continuous=, dt=, substeps=)``: the wrong-estimate case again in other
        control modes (e.g. sampled at 1 kHz, or at a shorter period), to show what sampling does.
    stroke_fraction : float
        The grid keeps the predicted steady ``|x_c|`` below this fraction of ``x_lim1``.
    **overrides
        Passed to every run (``D_p``, ``beta_p`` ...).

    Notes
    -----
    The wrong estimate is frozen by running the ``adaptive`` scenario with zero adaptation gains
    (``gain_K = gain_B = 0`` per run), so that ``simulate_batch`` does not reset the estimate to
    the true ``K_e``.
    """
    from .sim import simulate_batch

    Kh = params.adaptation.K_e_hat0 if K_e_hat is None else float(K_e_hat)
    x_e0 = params.environment.x_e
    K = _grid_in_stroke(params, Kh, x_e0, n, frac=stroke_fraction)
    kw = dict(continuous=continuous, dt=dt, substeps=substeps, t_final=t_final, **overrides)
    zeros = np.zeros(n)
    cases = {}

    def wrong(label, desc, **ov):
        kk = {**kw, **ov}
        b = simulate_batch(params, controller, "adaptive",
                           values={"K_e": K, "gain_K": zeros, "gain_B": zeros},
                           K_e_hat0=Kh, B_e_hat0=params.environment.B_e, **kk)
        cases[label] = dict(K_e_hat=np.full(n, Kh), x_e=x_e0,
                            formula=ess_formula(params, K, Kh),
                            printed=ess_formula_printed(params, K, Kh),
                            sim_abs=b.metrics["mean_abs_E_last_s"], status=b.status,
                            description=desc)

    wrong("wrong_estimate", f"K_e_hat frozen at {Kh:g} N/m; the paper's plant (d1 on, plant "
          f"beta_e {params.plant.beta_e:g} Pa, controller {params.controller.beta_e:g} Pa)")
    if residual_cases:
        wrong("wrong_estimate_no_d1", "as wrong_estimate with d1 (39) off", d1_on=False)
        wrong("wrong_estimate_no_d1_matched_beta", "as wrong_estimate_no_d1 with the "
              "controller's bulk modulus equal to the plant's", d1_on=False,
              beta_c=params.plant.beta_e)
    for lab, mode_kw in (extra_modes or {}).items():
        m = dict(mode_kw)
        desc = ("as wrong_estimate, " + ("continuous control" if m.get("continuous") else
                f"sampled at dt = {m.get('dt') or params.run.dt:g} s (ZOH), "
                f"{m.get('substeps') or params.run.substeps} RK4 steps per period"))
        wrong(lab, desc, **m)
    b = simulate_batch(params, controller, "known", values={"K_e": K}, **kw)
    cases["exact"] = dict(K_e_hat=K.copy(), x_e=x_e0, formula=ess_formula(params, K),
                          printed=ess_formula_printed(params, K),
                          sim_abs=b.metrics["mean_abs_E_last_s"], status=b.status,
                          description="K_e_hat = K_e (known environment): (34) predicts 0")
    xo = 0.2 * params.plant.x_lim1 if x_e_offset is None else float(x_e_offset)
    p_off = params.replace("environment", x_e=xo)
    K_off = _grid_in_stroke(p_off, None, xo, max(8, n // 3), hi=K[-1], frac=stroke_fraction)
    b = simulate_batch(p_off, controller, "known", values={"K_e": K_off}, d1_on=False,
                       x0=(xo, xo, 0.0, 0.0, 0.0), **kw)
    cases["x_e_offset"] = dict(K_e_hat=K_off.copy(), x_e=xo, K_e=K_off,
                               formula=ess_formula(p_off, K_off),
                               printed=ess_formula_printed(p_off, K_off),
                               sim_abs=b.metrics["mean_abs_E_last_s"], status=b.status,
                               description=f"x_e = {xo:g} m, K_e known, d1 off: the corrected (34) "
                                           "predicts 0, the printed one -2 K_es x_e K_t/(K_t+K_es)")
    signs = []
    from .model.reference import force_reference
    from .sim import scenario_setup

    for i in np.unique(np.linspace(0, n - 1, sign_points).round().astype(int)):
        # the same frozen-estimate run through this module's loop (identical to simulate()),
        # which logs the signed E that the batch metrics reduce to mean |E|
        P, X0 = scenario_setup(params, "adaptive", K_e=float(K[i]), K_e_hat0=Kh,
                               B_e_hat0=params.environment.B_e, **overrides)
        P[idx("gain_K")] = 0.0
        P[idx("gain_B")] = 0.0
        ts, logs, S = run_custom(params, controller, P, X0, kind=REF_PAPER, rp=np.zeros(4),
                                 t_final=t_final, continuous=continuous, dt=dt,
                                 substeps=substeps)
        t, Fs = ts[0], logs[0][:, 0]
        E = force_reference(t, params.reference, order=0)[0] - Fs
        last = t >= t[-1] - 1.0 - 1e-12
        signs.append({"K_e": float(K[i]),
                      "e_ss_formula_N": float(cases["wrong_estimate"]["formula"][i]),
                      "mean_E_sim_N": float(np.mean(E[last])) if S[0] == 0 else math.nan,
                      "mean_abs_E_sim_N": float(np.mean(np.abs(E[last]))) if S[0] == 0
                      else math.nan,
                      "batch_mean_abs_E_N": float(cases["wrong_estimate"]["sim_abs"][i]),
                      "max_abs_x_cyl_minus_x_c_m": float(np.max(np.abs(logs[0][:, 1]
                                                                       - logs[0][:, 2]))),
                      "max_abs_x_c_m": float(np.max(np.abs(logs[0][:, 2])))})
    mode = "continuous" if continuous else f"sampled dt={dt or params.run.dt:g} s"
    Kd = np.geomspace(min(K[0], K_off[0]), K[-1], 300)
    dense = {"K_e": Kd, "wrong_estimate": ess_formula(params, Kd, Kh),
             "x_e_offset_corrected": ess_formula(p_off, Kd),
             "x_e_offset_printed": ess_formula_printed(p_off, Kd)}
    return EssSweep(controller, mode, t_final, K, cases, signs, 1e-3 * params.reference.F_max,
                    dense, {k: float(v) for k, v in overrides.items()})


def _analytic_loop(params: Params, controller: str, F0: float, overrides: dict):
    """:func:`hsea_analysis.linearize.full_order_loop` for this case, or None when unavailable.

    ``linearize`` (analytic, sympy-generated Jacobians, continuous control) covers C1 and C2
    with the overrides ``beta_p``, ``beta_c``, ``D_p``; other cases use :func:`full_order_model`.
    """
    if controller not in ("C1", "C2") or set(overrides) - {"beta_p", "beta_c", "D_p", "d1_on",
                                                           "K_e", "B_e"}:
        return None
    if overrides.get("d1_on"):
        return None
    try:
        from . import linear as linearize
    except ImportError:
        return None
    ov = {k: v for k, v in overrides.items() if k != "d1_on"}
    return linearize.full_order_loop(params, controller, F_op=F0, **ov)


_SRC_ANALYTIC = "linearize.full_order_loop (analytic Jacobians, continuous control)"
_SRC_FD = "validate.full_order_model (central differences of the compiled plant and law)"


# ============================================================================ step responses


@dataclass(frozen=True)
class StepComparison:
    """Small force step about ``F0``: the simulator against the linear models.

    ``dF_s`` maps ``"simulator"``, ``"ideal"`` (Theorem 1's loop) and ``"full_order"`` to the
    response ``F_s - F0`` [N] at the samples ``t``; ``dx_err`` is ``x_cyl - x_c`` of the
    simulator [m] (Proposition 1).
    """

    controller: str
    mode: str
    F0: float
    dF: float
    t_rise: float
    t: np.ndarray
    dF_r: np.ndarray
    dF_s: dict
    dx_err: np.ndarray
    dx_c: np.ndarray
    overrides: dict = field(default_factory=dict)
    full_order_source: str = ""

    def metrics(self) -> dict:
        sim = self.dF_s["simulator"]
        out = {}
        for k, y in self.dF_s.items():
            if k != "simulator":
                out[f"max_diff_{k}_over_step"] = float(np.max(np.abs(sim - y)) / abs(self.dF))
        out["max_abs_x_cyl_minus_x_c_m"] = float(np.max(np.abs(self.dx_err)))
        out["max_abs_x_c_excursion_m"] = float(np.max(np.abs(self.dx_c)))
        out["prop1_ratio"] = out["max_abs_x_cyl_minus_x_c_m"] / out["max_abs_x_c_excursion_m"]
        out["final_dF_s_sim_N"] = float(sim[-1])
        return out

    def summary(self) -> dict:
        return _clean({"controller": self.controller, "mode": self.mode, "F0_N": self.F0,
                       "step_N": self.dF, "t_rise_s": self.t_rise, "overrides": self.overrides,
                       "full_order_source": self.full_order_source, **self.metrics()})


def _lsim_discrete(M, N, C, U):
    X = np.zeros(M.shape[0])
    y = np.empty(U.shape[0])
    for k in range(U.shape[0]):
        y[k] = (C @ X)[0]
        X = M @ X + N @ U[k]
    return y


def step_comparison(params: Params, controller: str = "C1", *, continuous: bool = True,
                    F0: float | None = None, dF: float | None = None, t_rise: float = 0.05,
                    t0: float = 0.1, t_final: float = 6.0, dt: float | None = None,
                    substeps: int | None = None, **overrides) -> StepComparison:
    """Small septic force step ``dF`` over ``t_rise`` s at ``t0`` about ``F0``.

    Defaults: ``F0 = F_max/2``, ``dF = F_max/100``.  Linear models: the ideal loop
    (:func:`hsea_analysis.frequency.ideal_loop`, ``F_s/F_r``) and the full-order linearisation
    (:func:`full_order_model`, driven by ``F_r`` and its three derivatives), continuous or
    sampled as the simulator.
    """
    import control as ct

    from .frequency import ideal_loop

    F_max = params.reference.F_max
    F0 = 0.5 * F_max if F0 is None else float(F0)
    dF = 0.01 * F_max if dF is None else float(dF)
    P, X0 = operating_point(params, controller, F0, **overrides)
    dt = params.run.dt if dt is None else float(dt)
    ts, logs, S = run_custom(params, controller, P, X0, kind=REF_STEP,
                             rp=[F0, dF, t0, t_rise], t_final=t_final, continuous=continuous,
                             dt=dt, substeps=substeps)
    if S[0] != 0:
        raise ValueError(f"{controller} step run failed: {_k.STATUS_MESSAGES[S[0]]}")
    t = ts[0]
    L = logs[0]
    U = np.zeros((t.size, 4))
    r = np.empty(4)
    rp = np.array([0.0, dF, t0, t_rise])
    for i, ti in enumerate(t):
        _ref(REF_STEP, ti, rp, P, r)
        U[i] = r
    K_e, B_e = P[idx("K_e")], P[idx("B_e")]
    il = ideal_loop(params, K_e, B_e)
    tf = il.Fs_Fr.to_control(0)
    y_ideal = ct.forced_response(tf, t, U[:, 0]).outputs
    fo = full_order_model(params, controller, F0, **overrides)
    lin = _analytic_loop(params, controller, F0, overrides) if continuous else None
    source = _SRC_FD + ("" if continuous else ", sampled (ZOH on w_p, Euler controller)")
    if lin is not None:
        sys = ct.ss(lin.A, lin.B, lin.C[:1], lin.D[:1])
        y_fo = ct.forced_response(sys, t, U[:, 0]).outputs
        source = _SRC_ANALYTIC
    elif continuous:
        sys = ct.ss(fo.A, fo.B, fo.C, np.zeros((1, 4)))
        y_fo = ct.forced_response(sys, t, U.T).outputs
    else:
        M, N = fo.discrete(dt)
        y_fo = _lsim_discrete(M, N, fo.C, U)
    mode = "continuous" if continuous else f"sampled dt={dt:g} s"
    return StepComparison(controller, mode, F0, dF, t_rise, t, U[:, 0],
                          {"simulator": L[:, 0] - F0, "ideal": np.asarray(y_ideal).ravel(),
                           "full_order": np.asarray(y_fo).ravel()},
                          L[:, 1] - L[:, 2], L[:, 2] - L[0, 2],
                          {k: float(v) for k, v in overrides.items()}, source)


# ============================================================================ frequency response


@dataclass(frozen=True)
class FrequencyResponse:
    """Empirical ``F_s/F_r`` of the simulator against the linear responses.

    Attributes
    ----------
    omega : ndarray
        Drive frequencies [rad/s].
    H_sim : ndarray of complex
        Fitted ``F_s`` phasor over the ``F_r`` amplitude.
    H_ideal, H_full : ndarray of complex
        Ideal loop and full-order linearisation (sampled when the run is).
    inner : ndarray of complex
        Fitted ``X_cyl/X_c`` (Proposition 1: 1 for a perfect inner loop).
    fit_rms : ndarray
        RMS fit residual over the amplitude of ``F_s`` (nonlinearity, leftover transient).
    t_transient, windows : float, ndarray
        Discarded transient [s] and fit windows [s] (integer numbers of periods).
    omega_dense, H_ideal_dense, H_full_dense : ndarray
        The linear responses on a fine grid over the same band (for Bode plots).
    full_order_source : str
        Which linearisation ``H_full`` is (analytic :mod:`hsea_analysis.linearize` when it
        applies, else :func:`full_order_model`); ``fd_vs_analytic_rel`` the largest relative
        difference between the two on ``omega`` (NaN when only one applies).
    """

    controller: str
    mode: str
    F0: float
    amplitude: float
    omega: np.ndarray
    H_sim: np.ndarray
    H_ideal: np.ndarray
    H_full: np.ndarray
    inner: np.ndarray
    fit_rms: np.ndarray
    t_transient: float
    windows: np.ndarray
    status: np.ndarray
    overrides: dict = field(default_factory=dict)
    omega_dense: np.ndarray | None = None
    H_ideal_dense: np.ndarray | None = None
    H_full_dense: np.ndarray | None = None
    full_order_source: str = ""
    fd_vs_analytic_rel: float = math.nan
    K_e: float = math.nan
    B_e: float = math.nan

    def rows(self) -> list:
        db = lambda h: 20.0 * np.log10(np.abs(h))  # noqa: E731
        deg = lambda h: np.degrees(np.angle(h))  # noqa: E731
        out = []
        for i, w in enumerate(self.omega):
            hs, hi, hf = self.H_sim[i], self.H_ideal[i], self.H_full[i]
            out.append({
                "omega_rad_s": float(w), "mag_db_sim": float(db(hs)),
                "mag_db_linear": float(db(hi)), "phase_deg_sim": float(deg(hs)),
                "phase_deg_linear": float(deg(hi)), "d_mag_db": float(db(hs) - db(hi)),
                "d_phase_deg": float(_wrap_deg(deg(hs) - deg(hi))),
                "mag_db_full_order": float(db(hf)), "phase_deg_full_order": float(deg(hf)),
                "d_mag_db_full_order": float(db(hs) - db(hf)),
                "d_phase_deg_full_order": float(_wrap_deg(deg(hs) - deg(hf))),
                "inner_loop_mag_db": float(db(self.inner[i])),
                "inner_loop_phase_deg": float(deg(self.inner[i])),
                "fit_rms_rel": float(self.fit_rms[i]), "window_s": float(self.windows[i]),
                "status": int(self.status[i])})
        return out

    def worst(self) -> dict:
        r = [x for x in self.rows() if x["status"] == 0]
        g = lambda k: max((abs(x[k]) for x in r), default=math.nan)  # noqa: E731
        return {"max_abs_d_mag_db": g("d_mag_db"), "max_abs_d_phase_deg": g("d_phase_deg"),
                "max_abs_d_mag_db_full_order": g("d_mag_db_full_order"),
                "max_abs_d_phase_deg_full_order": g("d_phase_deg_full_order"),
                "max_fit_rms_rel": g("fit_rms_rel"), "n_ok": len(r), "n": len(self.omega)}


def empirical_frequency_response(params: Params, controller: str = "C1", *,
                                 continuous: bool = True, omega=None, F0: float | None = None,
                                 amplitude: float | None = None, min_window: float = 2.0,
                                 settle_factor: float = 12.0, max_transient: float = 40.0,
                                 dt: float | None = None, substeps: int | None = None,
                                 **overrides) -> FrequencyResponse:
    """Drive the simulator with ``F_r = F0 + a sin(omega t)`` and fit ``F_s`` at ``omega``.

    Parameters
    ----------
    omega : array_like, optional
        Drive frequencies [rad/s]; default 20 log-spaced in 0.1-100 rad/s.
    F0, amplitude : float, optional
        Operating point and amplitude [N]; default ``F_max/2`` and ``F_max/100``.
    min_window : float
        Shortest fit window [s]; the window is the smallest integer number of periods
        (at least one) that covers it.
    settle_factor : float
        Transient discarded: ``settle_factor / sigma`` with ``sigma`` the smallest decay rate of
        the full-order linearisation (capped at ``max_transient`` s).
    dt, substeps : optional
        Control period [s] and RK4 steps per period of a sampled run; default ``params.run``.
    **overrides
        Passed to :func:`operating_point` (``D_p``, ``beta_c``, ``d1_on`` ...).

    Notes
    -----
    One run per frequency, all in parallel through the compiled loop; the fit is
    :func:`fit_sine` over the window.  The sampled-data linear response is the discrete
    full-order loop at the same ``dt``; the ideal loop is continuous in every case.
    """
    from .frequency import ideal_loop

    F_max = params.reference.F_max
    F0 = 0.5 * F_max if F0 is None else float(F0)
    a = 0.01 * F_max if amplitude is None else float(amplitude)
    w = np.geomspace(0.1, 100.0, 20) if omega is None else np.asarray(omega, float).ravel()
    if np.any(~(w > 0)):
        raise ValueError("omega must be > 0 rad/s")
    dt = params.run.dt if dt is None else float(dt)
    if not continuous and np.any(w >= math.pi / dt):
        raise ValueError(f"omega must stay below the Nyquist frequency {math.pi / dt:.4g} rad/s")
    P, X0 = operating_point(params, controller, F0, **overrides)
    fo = full_order_model(params, controller, F0, **overrides)
    lin = _analytic_loop(params, controller, F0, overrides) if continuous else None
    fd_vs_analytic = math.nan
    source = _SRC_FD + ("" if continuous else ", sampled (ZOH on w_p, Euler controller)")
    if continuous:
        lam = np.linalg.eigvals(fo.A)
        sigma = float(np.min(-lam.real))
        H_full = fo.response(w)
        if lin is not None:
            H_an = lin.frequency_response(w)[:, 0]
            fd_vs_analytic = float(np.max(np.abs(H_full - H_an) / np.abs(H_an)))
            H_full = H_an
            source = _SRC_ANALYTIC
    else:
        M, _ = fo.discrete(dt)
        lam = np.log(np.linalg.eigvals(M).astype(complex)) / dt
        sigma = float(np.min(-lam.real))
        H_full = fo.discrete_response(w, dt)
    if not sigma > 0:
        raise ValueError(f"{controller}: the linearised loop is not stable (slowest decay rate "
                         f"{sigma:.3g} 1/s); no steady sinusoidal response to measure")
    t_tr = min(settle_factor / sigma, max_transient)
    period = 2 * math.pi / w
    nper = np.maximum(1, np.ceil(min_window / period))
    win = nper * period
    t_final = t_tr + win + 2 * dt
    ts, logs, S = run_custom(params, controller, P, X0, kind=REF_SINE,
                             rp=np.stack([np.full(w.size, F0), np.full(w.size, a), w], 1),
                             t_final=t_final, continuous=continuous, dt=dt, substeps=substeps)
    H = np.full(w.size, np.nan + 0j)
    inner = np.full(w.size, np.nan + 0j)
    rms = np.full(w.size, np.nan)
    for i in range(w.size):
        if S[i] != 0:
            continue
        t, L = ts[i], logs[i]
        sel = (t >= t_tr - 1e-12) & (t < t_tr + win[i] - 1e-9)
        p, _, res = fit_sine(t[sel], L[sel, 0], w[i])
        H[i] = p / a
        rms[i] = res / abs(p)
        pc, _, _ = fit_sine(t[sel], L[sel, 1], w[i])
        pxc, _, _ = fit_sine(t[sel], L[sel, 2], w[i])
        inner[i] = pc / pxc
    il = ideal_loop(params, P[idx("K_e")], P[idx("B_e")])
    H_ideal = il.Fs_Fr.response(w[None, :])[0]
    wd = np.geomspace(w.min(), w.max(), 400)
    Hd_ideal = il.Fs_Fr.response(wd[None, :])[0]
    if lin is not None:
        Hd_full = lin.frequency_response(wd)[:, 0]
    else:
        Hd_full = fo.response(wd) if continuous else fo.discrete_response(wd, dt)
    mode = "continuous" if continuous else f"sampled dt={dt:g} s"
    return FrequencyResponse(controller, mode, F0, a, w, H, H_ideal, H_full, inner, rms, t_tr,
                             win, S, {k: float(v) for k, v in overrides.items()}, wd, Hd_ideal,
                             Hd_full, source, fd_vs_analytic, float(P[idx("K_e")]),
                             float(P[idx("B_e")]))


# ============================================================================ the analysis

ESS_REL_TOL = 1e-3
STEP_TOL = 1e-2
FREQ_TOL_DB = 0.1
FREQ_TOL_DEG = 1.0
PROP1_TOL = 1e-2


def best_pid_displacement(params: Params, controller: str = "C2", F0: float | None = None,
                          factors=None) -> tuple[float, float]:
    """Pump displacement [m^3/rad] at which the sampled PID loop decays fastest, and that rate.

    Scans ``factors * plant.D_p`` (default 25 log-spaced in 1e-3..1) with the sampled
    full-order linearisation (:meth:`FullOrderModel.discrete`) and returns the displacement
    with the largest slowest-decay rate ``sigma`` [1/s] (negative: unstable everywhere).
    """
    F0 = 0.5 * params.reference.F_max if F0 is None else float(F0)
    fac = np.geomspace(1e-3, 1.0, 25) if factors is None else np.asarray(factors, float)
    best = (math.nan, -math.inf)
    for f in fac:
        D = params.plant.D_p * f
        M, _ = full_order_model(params, controller, F0, D_p=D).discrete(params.run.dt)
        lam = np.log(np.linalg.eigvals(M).astype(complex)) / params.run.dt
        s = float(np.min(-lam.real))
        if s > best[1]:
            best = (float(D), s)
    return best


@dataclass(frozen=True)
class ValidationAnalysis:
    """Linear-against-nonlinear validation (issue 6, section 5).

    Attributes
    ----------
    ess : dict
        ``label -> EssSweep``; ``"C1 continuous"`` first (with the residual and sampling
        cases), then C2 sampled when it runs.
    steps : dict
        ``label -> StepComparison``.
    freq : dict
        ``label -> FrequencyResponse``; the first is the primary (C1, continuous).
    notes : list of str
        Why a mode was used (e.g. C1 diverges at 1 kHz, C2 unstable at the file's D_p).
    c1_sampled_rho : float
        Spectral radius of the 1 kHz sampled C1 linearisation (> 1: diverges).
    c2_paper_sigma : float
        Slowest decay rate of the 1 kHz C2 linearisation at the file's D_p [1/s].
    amplitude_dependence : dict
        C1 (continuous) driven at 80 % of F0 against the small-signal drive: magnitude and phase
        differences and the fit residual (harmonic distortion) per frequency.
    ess_F_r : float
        Final reference force of the e_ss sweeps [N]: ``reference.F_max``, or lower when the
        file's ``F_max`` would drive the piston out of the stroke (see ``notes``).
    F0 : float
        Operating point of the step and frequency comparisons [N]: ``F_max/2``, or lower so that
        the steady piston position stays within half the stroke (see ``notes``).
    """

    params: Params
    ess: dict
    steps: dict
    freq: dict
    notes: list
    c1_sampled_rho: float
    c2_paper_sigma: float
    amplitude_dependence: dict = field(default_factory=dict)
    ess_F_r: float | None = None
    F0: float | None = None

    @property
    def tolerances(self) -> dict:
        """The tolerances of the verdicts."""
        return {"e_ss_rel": ESS_REL_TOL, "step_over_step_size": STEP_TOL,
                "frequency_db": FREQ_TOL_DB, "frequency_deg": FREQ_TOL_DEG,
                "prop1_ratio": PROP1_TOL}

    def summary(self) -> dict:
        """``{"e_ss": [...], "step": {...}, "empirical_frequency_response": [...], ...}``."""
        ess_rows = []
        for run, sw in self.ess.items():
            for lab in sw.cases:
                ess_rows += [{"run": run, "controller": sw.controller, "mode": sw.mode, **r}
                             for r in sw.rows(lab)]
        fr_rows = []
        for lab, fr in self.freq.items():
            for r in fr.rows():
                fr_rows.append({"run": lab, "controller": fr.controller, "mode": fr.mode, **r})
        main = (self.ess["C1 continuous"].rows("wrong_estimate") if "C1 continuous" in self.ess
                else [])
        return _clean({
            "e_ss": [{k: r[k] for k in ("K_e", "K_e_hat", "e_ss_formula_N", "e_ss_sim_N",
                                        "rel_diff", "abs_diff_N")} for r in main],
            "e_ss_all_cases": ess_rows,
            "e_ss_cases": {run: {lab: {"description": c["description"], **sw.worst(lab)}
                                 for lab, c in sw.cases.items()}
                           for run, sw in self.ess.items()},
            "e_ss_signs": {run: sw.signs for run, sw in self.ess.items()},
            "e_ss_setup": {run: {"controller": sw.controller, "mode": sw.mode,
                                 "t_final_s": sw.t_final, "overrides": sw.overrides,
                                 "e_ss_sim_N": "mean |E| over the last second (simulate_batch)",
                                 "rel_diff": "(e_ss_sim - |e_ss_formula|)/|e_ss_formula|, where "
                                             f"|e_ss_formula| >= {sw.rel_floor:g} N"}
                           for run, sw in self.ess.items()},
            "step": {lab: s.summary() for lab, s in self.steps.items()},
            "empirical_frequency_response": fr_rows,
            "empirical_frequency_response_summary": {
                lab: {"controller": fr.controller, "mode": fr.mode, "F0_N": fr.F0,
                      "K_e": fr.K_e, "B_e": fr.B_e,
                      "amplitude_N": fr.amplitude, "t_transient_s": fr.t_transient,
                      "overrides": fr.overrides, "full_order_source": fr.full_order_source,
                      "finite_difference_vs_analytic_rel": fr.fd_vs_analytic_rel, **fr.worst()}
                for lab, fr in self.freq.items()},
            "tolerances": self.tolerances,
            "amplitude_dependence": self.amplitude_dependence,
            "c1_sampled_spectral_radius": self.c1_sampled_rho,
            "c2_paper_D_p_decay_rate_1_s": self.c2_paper_sigma,
            "e_ss_reference_force_N": self.ess_F_r,
            "operating_point_F0_N": self.F0,
            "notes": list(self.notes),
        })

    def checks(self) -> list[Check]:
        """Ledger verdicts (section ``validation``)."""
        if not all("C1 continuous" in d for d in (self.ess, self.steps, self.freq)):
            why = self.notes[-1] if self.notes else "the comparisons did not run"
            return [Check(id=i, equations=eqs, claim=claim, verdict="untestable",
                          evidence=f"Not run: {why}", consequence="No conclusion.",
                          section="validation") for i, (eqs, claim) in _CLAIMS.items()]
        return [_check_ess(self), _check_ess_printed(self), _check_prop1(self),
                _check_step(self), _check_freq(self)]


def _sampled_rho(params: Params, controller: str, F0: float, dt: float, **overrides) -> float:
    M, _ = full_order_model(params, controller, F0, **overrides).discrete(dt)
    return float(np.max(np.abs(np.linalg.eigvals(M))))


def _operating_force(params: Params, frac: float = 0.5) -> tuple[float, str | None]:
    """``F_max/2``, clamped so the steady piston position (file's K_e) is within ``frac x_lim1``.

    Returns the force [N] and a note when it was clamped (``None`` otherwise).
    """
    F0 = 0.5 * params.reference.F_max
    env, pl = params.environment, params.plant
    compliance = 1.0 / env.K_e + 1.0 / pl.K_s          # x_cyl = x_e + F0 * compliance
    room = frac * pl.x_lim1 - abs(env.x_e)
    if room <= 0.0:
        raise ValueError(f"the environment position x_e = {env.x_e:g} m leaves no room inside "
                         f"{frac:g} of the stroke x_lim1 = {pl.x_lim1:g} m")
    F_cap = room / compliance
    if abs(F0) <= F_cap:
        return F0, None
    F0c = math.copysign(F_cap, F0)
    return F0c, (f"F_max/2 = {F0:g} N would put the steady piston at x_cyl = "
                 f"{env.x_e + F0 * compliance:.4g} m (stroke x_lim1 = {pl.x_lim1:g} m); the step "
                 f"and frequency comparisons use F0 = {F0c:.4g} N instead, where x_cyl = "
                 f"{frac:g} x_lim1.")


def _ess_params(params: Params, frac: float) -> tuple[Params, str | None]:
    """``params`` with ``reference.F_max`` halved until the e_ss sweeps' K_e grids fit the stroke.

    Both grids of :func:`ess_sweep` (frozen estimate at ``x_e``, and known K_e at the offset
    ``0.2 x_lim1``) must keep the predicted steady ``|x_c| < frac x_lim1``.  Returns the
    parameters and a note when ``F_max`` was lowered.
    """
    p = params
    xo = 0.2 * params.plant.x_lim1
    for _ in range(40):
        try:
            _grid_in_stroke(p, p.adaptation.K_e_hat0, p.environment.x_e, 2, frac=frac)
            _grid_in_stroke(p.replace("environment", x_e=xo), None, xo, 2, frac=frac)
        except ValueError:
            p = p.replace("reference", F_max=0.5 * p.reference.F_max)
            continue
        if p is params:
            return p, None
        return p, (f"With F_max = {params.reference.F_max:g} N no K_e keeps the steady piston "
                   f"inside {frac:g} of the stroke (x_lim1 = {params.plant.x_lim1:g} m) with "
                   f"K_e_hat = {params.adaptation.K_e_hat0:g} N/m; the e_ss sweeps use "
                   f"F_r = {p.reference.F_max:.4g} N (F_max halved until they fit). (34) is "
                   "linear in F_r, so the comparison tests the same formula.")
    raise ValueError("no reference force keeps the e_ss sweeps inside the stroke")


def analyse(params: Params, *, n_K_e: int = 24, t_final_ess: float = 12.0, omega=None,
            with_c2: bool = True, K_e_extra=None) -> ValidationAnalysis:
    """Run the three comparisons (e_ss sweep, step, empirical frequency response).

    C1 with the paper's gains diverges under the 1 kHz zero-order hold (its fastest error mode
    ``k2/m_cyl`` times ``dt`` is far beyond the sampling), so C1 is compared under continuous
    control; the e_ss sweep is repeated sampled at 1 kHz (to show the divergence) and at the
    longest of ``dt/2, dt/5, dt/10, dt/20`` at which the sampled linearisation is stable (to show
    what sampling does to e_ss).  C2 is compared at 1 kHz; if its linearisation at the file's
    ``D_p`` is unstable (no steady sinusoid to measure), at the displacement where it decays
    fastest (:func:`best_pid_displacement`).  ``K_e_extra`` (default ``environment.K_e_rigid``)
    adds C1 frequency responses at other stiffnesses.
    """
    notes = []
    dt = params.run.dt
    try:
        F0, note = _operating_force(params)
        if note:
            notes.append(note)
        p_ess, note = _ess_params(params, 0.7)
        if note:
            notes.append(note)
    except ValueError as exc:
        # no operating point inside the stroke: every comparison is untestable (checks() says why)
        notes.append(f"The comparisons were not run: {exc}.")
        return ValidationAnalysis(params, {}, {}, {}, notes, math.nan, math.nan)
    dF = 0.02 * F0           # = F_max/100 at the default F0 = F_max/2
    rho1 = _sampled_rho(params, "C1", F0, dt)
    notes.append(f"C1 sampled at {dt:g} s (ZOH): spectral radius of the linearised loop "
                 f"{rho1:.4g} ({'diverges' if rho1 >= 1 else 'stable'}); C1 is compared under "
                 "continuous control.")
    extra = {f"wrong_estimate_sampled_dt={dt:g}": dict(continuous=False)}
    c1_fast = None
    for f in (0.5, 0.2, 0.1, 0.05):
        if _sampled_rho(params, "C1", F0, dt * f) < 1.0:
            sub = max(1, int(round(params.run.substeps * f)))
            c1_fast = (dt * f, sub)
            extra[f"wrong_estimate_sampled_dt={dt * f:g}"] = dict(continuous=False, dt=dt * f,
                                                                  substeps=sub)
            notes.append(f"C1 sampled at {dt * f:g} s is stable (linearised spectral radius "
                         f"{_sampled_rho(params, 'C1', F0, dt * f):.6g}); the e_ss sweep is "
                         "repeated there.")
            break
    ess = {"C1 continuous": ess_sweep(p_ess, "C1", continuous=True, n=n_K_e,
                                      t_final=t_final_ess, stroke_fraction=0.7,
                                      extra_modes=extra)}
    op = dict(F0=F0)
    steps = {"C1 continuous": step_comparison(params, "C1", continuous=True, dF=dF, **op)}
    freq = {"C1 continuous": empirical_frequency_response(params, "C1", continuous=True,
                                                          omega=omega, amplitude=dF, **op)}
    if c1_fast is not None:
        lab = f"C1 sampled dt={c1_fast[0]:g}"
        steps[lab] = step_comparison(params, "C1", continuous=False, dt=c1_fast[0],
                                     substeps=c1_fast[1], dF=dF, **op)
        freq[lab] = empirical_frequency_response(params, "C1", continuous=False, omega=omega,
                                                 dt=c1_fast[0], substeps=c1_fast[1],
                                                 amplitude=dF, **op)
    # amplitude dependence: the same drive at 80 % of F0 (large signal) at a few frequencies
    base = freq["C1 continuous"]
    pick = np.unique(np.linspace(0, base.omega.size - 1, 6).round().astype(int))
    big = empirical_frequency_response(params, "C1", continuous=True, omega=base.omega[pick],
                                       amplitude=0.8 * F0, **op)
    amp = {"amplitude_small_N": base.amplitude, "amplitude_large_N": big.amplitude,
           "omega_rad_s": big.omega.tolist(),
           "d_mag_db_large_vs_small": (20 * np.log10(np.abs(big.H_sim / base.H_sim[pick]))
                                       ).tolist(),
           "d_phase_deg_large_vs_small": _wrap_deg(np.degrees(np.angle(big.H_sim
                                                                       / base.H_sim[pick]))
                                                   ).tolist(),
           "fit_rms_rel_large": big.fit_rms.tolist()}
    Kx = (params.environment.K_e_rigid,) if K_e_extra is None else tuple(K_e_extra)
    for K in Kx:
        freq[f"C1 continuous K_e={K:.3g}"] = empirical_frequency_response(
            params, "C1", continuous=True, omega=omega, K_e=float(K), amplitude=dF, **op)
    try:
        M2, _ = full_order_model(params, "C2", F0).discrete(dt)
        sig2 = float(np.min(-(np.log(np.linalg.eigvals(M2).astype(complex)) / dt).real))
    except ValueError as exc:  # no C2 equilibrium (pid_position.ki = 0 with leakage)
        notes.append(f"C2 not compared: {exc}.")
        sig2 = math.nan
    if with_c2 and not math.isnan(sig2):
        ov = None
        if sig2 > 0:
            ov, s = {}, sig2
            notes.append(f"C2 at 1 kHz with the file's D_p: slowest decay {sig2:.3g} 1/s.")
        else:
            D, s = best_pid_displacement(params, "C2", F0)
            if s > 0:
                ov = {"D_p": D}
            notes.append(f"C2 at 1 kHz with the file's D_p = {params.plant.D_p:.3g} m^3/rad is "
                         f"linearly unstable (growth {-sig2:.3g} 1/s): no steady response. "
                         + (f"Compared at D_p = {D:.3g} m^3/rad, where the sampled loop decays "
                            f"fastest ({s:.3g} 1/s)." if s > 0 else
                            "No displacement in 1e-3..1 times D_p stabilises it; C2 skipped."))
        if ov is not None:
            lab = "C2 sampled" + (f" D_p={ov['D_p']:.3g}" if ov else "")
            t_settle = min(60.0, 12.0 / s)
            steps[lab] = step_comparison(params, "C2", continuous=False, t_final=t_settle,
                                         dF=dF, **op, **ov)
            freq[lab] = empirical_frequency_response(params, "C2", continuous=False,
                                                     omega=omega, amplitude=dF, **op, **ov)
            ref = p_ess.reference
            # the slowest decay over the sweep's K_e range sets the run length
            Kg = _grid_in_stroke(p_ess, params.adaptation.K_e_hat0, params.environment.x_e,
                                 5, frac=0.7)
            s_min = s
            for K in Kg:
                M, _ = full_order_model(params, "C2", F0, K_e=float(K), **ov).discrete(dt)
                s_min = min(s_min, float(np.min(-(np.log(np.linalg.eigvals(M).astype(complex))
                                                  / dt).real)))
            if s_min > 0:
                ess[lab] = ess_sweep(p_ess, "C2", continuous=False, n=n_K_e,
                                     t_final=ref.t_start + ref.t_rise + min(120.0, 12.0 / s_min)
                                     + 1.0, residual_cases=True, stroke_fraction=0.7, **ov)
    return ValidationAnalysis(params, ess, steps, freq, notes, rho1, sig2, amp,
                              p_ess.reference.F_max, F0)


#: id -> (equations, claim) of the validation checks (used when they cannot run)
_CLAIMS = {
    "val-ess-eq34": ((28, 29, 34), "Theorem 1: the steady-state force error is e_ss = "
                     "K_t/(K_t+K_es)(F_r - K_es x_r +/- K_es x_e), zero when x_r follows (28)."),
    "val-ess-eq34-printed-xe": ((31, 34), "The printed (34): e_ss = K_t/(K_t+K_es)(F_r - K_es x_r "
                                "- K_es x_e)."),
    "val-prop1-inner-loop": ((9, 13, 17), "Proposition 1: the DRC inner loop is 'almost "
                             "perfect', x_cyl ~ x_c."),
    "val-step-ideal-loop": ((26, 27, 31, 33), "Theorem 1's linear loop (x_cyl = x_c) describes "
                            "the closed loop's dynamics."),
    "val-frequency-response": ((31, 32, 33), "Section 5 leaves the frequency characteristics to "
                               "future work; the linear F_s/F_r of Theorem 1's loop is the "
                               "prediction to test."),
}


def _fmt(v, spec=".3g"):
    return "n/a" if v is None or not math.isfinite(v) else format(v, spec)


def _check_ess(a: ValidationAnalysis) -> Check:
    sw = a.ess["C1 continuous"]
    w = sw.worst("wrong_estimate")
    w0 = sw.worst("wrong_estimate_no_d1") if "wrong_estimate_no_d1" in sw.cases else w
    ex = sw.worst("exact")
    Fm = a.params.reference.F_max if a.ess_F_r is None else a.ess_F_r
    fail = (w["n_ok"] < w["n"]) or ex["n_ok"] < ex["n"]
    ok = (not fail and w["max_abs_rel_diff"] <= ESS_REL_TOL
          and w0["max_abs_rel_diff"] <= ESS_REL_TOL and ex["max_abs_diff_N"] <= ESS_REL_TOL * Fm)
    modes = []
    for lab in sw.cases:
        if lab.startswith("wrong_estimate_sampled"):
            ww = sw.worst(lab)
            modes.append(f"{lab.replace('wrong_estimate_', '')}: {ww['n_ok']}/{ww['n']} runs "
                         f"complete" + (f", max relative difference "
                                        f"{_fmt(ww['max_abs_rel_diff'])}" if ww["n_ok"] else ""))
    for run, s2 in a.ess.items():
        if run != "C1 continuous":
            ww = s2.worst("wrong_estimate")
            modes.append(f"{run}: {ww['n_ok']}/{ww['n']} complete, max relative difference "
                         f"{_fmt(ww['max_abs_rel_diff'])}")
    Kh = sw.cases["wrong_estimate"]["K_e_hat"][0]
    emax = float(np.max(np.abs(sw.cases["wrong_estimate"]["formula"])))
    return Check(
        id="val-ess-eq34", equations=(28, 29, 34),
        claim="Theorem 1: the steady-state force error is e_ss = K_t/(K_t+K_es)(F_r - K_es x_r "
              "+/- K_es x_e), zero when x_r follows (28).",
        verdict="confirmed" if ok else "not-reproduced",
        derived=r"e_{ss} = \frac{K_t}{K_t+K_{es}}\left(F_r - K_{es} x_r + K_{es} x_e\right)",
        evidence=(f"Nonlinear simulator ({sw.controller}, {sw.mode}, {sw.t_final:g} s runs) over "
                  f"{w['n']} K_e in [{sw.K_e[0]:.3g}, {sw.K_e[-1]:.3g}] N/m with K_e_hat frozen "
                  f"at {Kh:g} N/m (|e_ss| up to {emax:.3g} N): max relative difference "
                  f"{_fmt(w['max_abs_rel_diff'])} with d1 on, {_fmt(w0['max_abs_rel_diff'])} "
                  f"with d1 off; exact estimate: max |E_ss| {_fmt(ex['max_abs_diff_N'])} N "
                  f"(formula 0). Tolerance {ESS_REL_TOL:g} relative (x F_max absolute in the "
                  "exact case). " + "; ".join(modes)),
        consequence=("The corrected (34) predicts the simulator's steady state; the residual is "
                     "the disturbance d1 (it vanishes when d1 is off; the bulk-modulus mismatch "
                     "does not change it, since the DRC's alpha and phi scale together, and "
                     "sampling at a period where C1 is stable does not either)."
                     if ok else "The simulator's steady state departs from (34)."),
        section="validation",
        extra={"worst": {"paper": w, "no_d1": w0, "exact": ex}})


def _check_ess_printed(a: ValidationAnalysis) -> Check:
    c = a.ess["C1 continuous"].cases["x_e_offset"]
    ok_run = bool(np.all(c["status"] == 0))
    d_corr = float(np.max(np.abs(c["sim_abs"] - np.abs(c["formula"])))) if ok_run else math.nan
    d_pr = float(np.max(np.abs(c["sim_abs"] - np.abs(c["printed"])))) if ok_run else math.nan
    tol = ESS_REL_TOL * (a.params.reference.F_max if a.ess_F_r is None else a.ess_F_r)
    # how far apart the two forms are on this grid: if not beyond the tolerance, the simulator
    # cannot tell the signs apart
    sep = float(np.max(np.abs(np.abs(c["printed"]) - np.abs(c["formula"]))))
    if not ok_run or sep <= tol:
        verdict = "untestable"
    elif d_corr <= tol < d_pr:
        verdict = "erratum"
    elif d_pr <= tol:
        verdict = "confirmed"
    else:
        verdict = "not-reproduced"
    return Check(
        id="val-ess-eq34-printed-xe", equations=(31, 34),
        claim="The printed (34): e_ss = K_t/(K_t+K_es)(F_r - K_es x_r - K_es x_e).",
        verdict=verdict,
        printed=r"e_{ss} = \frac{K_t}{K_t+K_{es}}\left(F_r - K_{es} x_r - K_{es} x_e\right)",
        derived=r"e_{ss} = \frac{K_t}{K_t+K_{es}}\left(F_r - K_{es} x_r + K_{es} x_e\right)",
        evidence=(f"With the environment at x_e = {c['x_e']:g} m and K_e known, over "
                  f"{len(c['formula'])} K_e: the simulator's |E_ss| differs from the corrected "
                  f"form by at most {_fmt(d_corr)} N and from the printed one by up to "
                  f"{_fmt(d_pr)} N (tolerance {tol:g} N)."),
        consequence={
            "erratum": "The simulator follows the corrected sign: the printed sign of the x_e "
                       "term (from the sign of X_e in (31)) is wrong; with x_e = 0, as in the "
                       "paper's simulations, the two forms coincide.",
            "confirmed": "The simulator follows the printed sign of the x_e term.",
            "not-reproduced": "The simulator's steady state follows neither form of (34).",
            "untestable": (f"Not decided: the two forms differ by at most {_fmt(sep)} N on this "
                           f"grid (tolerance {tol:g} N)" if ok_run else
                           "Not decided: some of the x_e-offset runs did not complete") + ".",
        }[verdict],
        section="validation")


def _check_prop1(a: ValidationAnalysis) -> Check:
    s = a.steps["C1 continuous"].metrics()
    fr = a.freq["C1 continuous"]
    ok_f = fr.status == 0
    inner_db = float(np.max(np.abs(20 * np.log10(np.abs(fr.inner[ok_f]))))) if ok_f.any() \
        else math.nan
    inner_deg = float(np.max(np.abs(np.degrees(np.angle(fr.inner[ok_f]))))) if ok_f.any() \
        else math.nan
    ok = s["prop1_ratio"] <= PROP1_TOL and inner_db <= FREQ_TOL_DB and inner_deg <= FREQ_TOL_DEG
    others = []
    sg = [x for x in a.ess["C1 continuous"].signs if math.isfinite(x["max_abs_x_c_m"])]
    if sg:
        rmax = max(x["max_abs_x_cyl_minus_x_c_m"] / x["max_abs_x_c_m"] for x in sg)
        F_r = a.params.reference.F_max if a.ess_F_r is None else a.ess_F_r
        others.append(f"the {F_r:g} N ramp (C1 continuous, "
                      f"{len(sg)} K_e): max |x_cyl - x_c| / max |x_c| = {_fmt(rmax)}")
    for lab, st in a.steps.items():
        if lab != "C1 continuous":
            others.append(f"{lab}: step ratio {_fmt(st.metrics()['prop1_ratio'])}")
    for lab, f in a.freq.items():
        if lab != "C1 continuous" and (f.status == 0).any():
            g = f.status == 0
            others.append(f"{lab}: |X_cyl/X_c| within "
                          f"{_fmt(float(np.max(np.abs(20 * np.log10(np.abs(f.inner[g]))))))} dB, "
                          f"{_fmt(float(np.max(np.abs(np.degrees(np.angle(f.inner[g]))))))} deg")
    return Check(
        id="val-prop1-inner-loop", equations=(9, 13, 17),
        claim="Proposition 1: the DRC inner loop is 'almost perfect', x_cyl ~ x_c.",
        verdict="confirmed" if ok else "not-reproduced",
        evidence=(f"C1 (continuous control), small step about F0 = {a.steps['C1 continuous'].F0:g}"
                  f" N: max |x_cyl - x_c| / max |x_c excursion| = {_fmt(s['prop1_ratio'])}; "
                  f"sine drive {fr.omega[0]:g}-{fr.omega[-1]:g} rad/s: |X_cyl/X_c| within "
                  f"{_fmt(inner_db)} dB and {_fmt(inner_deg)} deg. Tolerances {PROP1_TOL:g}, "
                  f"{FREQ_TOL_DB:g} dB, {FREQ_TOL_DEG:g} deg. At 1 kHz ZOH the C1 "
                  f"linearisation has spectral radius {a.c1_sampled_rho:.4g}. "
                  + "; ".join(others)),
        consequence=(("Under continuous control the DRC makes x_cyl = x_c to the stated accuracy "
                      "over the band of the impedance loop; "
                      + (f"with the {a.params.run.dt:g} s zero-order hold of section 4.1 it "
                         f"diverges (spectral radius {a.c1_sampled_rho:.4g}), so the proposition "
                         "holds for the continuous law only."
                         if a.c1_sampled_rho >= 1.0 else
                         f"the {a.params.run.dt:g} s zero-order hold of section 4.1 keeps it "
                         f"stable (spectral radius {a.c1_sampled_rho:.4g})."))
                     if ok else "The inner loop does not make x_cyl ~ x_c."),
        section="validation")


def _check_step(a: ValidationAnalysis) -> Check:
    m = a.steps["C1 continuous"].metrics()
    ok = m["max_diff_ideal_over_step"] <= STEP_TOL
    more = "; ".join(f"{lab}: ideal {_fmt(s.metrics()['max_diff_ideal_over_step'])}, "
                     f"full-order {_fmt(s.metrics()['max_diff_full_order_over_step'])}"
                     for lab, s in a.steps.items() if lab != "C1 continuous")
    return Check(
        id="val-step-ideal-loop", equations=(26, 27, 31, 33),
        claim="Theorem 1's linear loop (x_cyl = x_c) describes the closed loop's dynamics.",
        verdict="confirmed" if ok else "not-reproduced",
        evidence=(f"Step of {a.steps['C1 continuous'].dF:g} N about "
                  f"{a.steps['C1 continuous'].F0:g} N, C1 continuous: max |F_s,sim - F_s,lin| / "
                  f"step = {_fmt(m['max_diff_ideal_over_step'])} (ideal loop), "
                  f"{_fmt(m['max_diff_full_order_over_step'])} (full-order linearisation); "
                  f"tolerance {STEP_TOL:g}. " + more),
        consequence=("The ideal loop's transfer functions (31)-(33) are a faithful small-signal "
                     "model of C1 under continuous control." if ok else
                     "The ideal loop misses the small-signal dynamics."),
        section="validation")


def _amp_text(a: ValidationAnalysis) -> str:
    d = a.amplitude_dependence
    if not d:
        return ""
    m = max(abs(x) for x in d["d_mag_db_large_vs_small"])
    ph = max(abs(x) for x in d["d_phase_deg_large_vs_small"])
    return (f"Driven at {d['amplitude_large_N']:g} N instead of {d['amplitude_small_N']:g} N the "
            f"response changes by at most {_fmt(m)} dB and {_fmt(ph)} deg (fit residual up to "
            f"{_fmt(max(d['fit_rms_rel_large']))} of the amplitude). ")


def _check_freq(a: ValidationAnalysis) -> Check:
    fr = a.freq["C1 continuous"]
    w = fr.worst()
    ok = (w["n_ok"] == w["n"] and w["max_abs_d_mag_db"] <= FREQ_TOL_DB
          and w["max_abs_d_phase_deg"] <= FREQ_TOL_DEG)
    rows = fr.rows()
    pk = max(rows, key=lambda r: r["mag_db_sim"]) if rows else None
    lo = min(rows, key=lambda r: r["omega_rad_s"]) if rows else None
    # resonance: the measured |F_s/F_r| rises above its lowest-frequency value by > 1 dB
    rise = (pk["mag_db_sim"] - lo["mag_db_sim"]) if rows else math.nan
    resonant = bool(rows) and math.isfinite(rise) and rise > 1.0
    more = []
    for lab, f in a.freq.items():
        if lab == "C1 continuous":
            continue
        ww = f.worst()
        more.append(f"{lab}: vs ideal {_fmt(ww['max_abs_d_mag_db'])} dB / "
                    f"{_fmt(ww['max_abs_d_phase_deg'])} deg, vs full-order ({f.mode}) "
                    f"{_fmt(ww['max_abs_d_mag_db_full_order'])} dB / "
                    f"{_fmt(ww['max_abs_d_phase_deg_full_order'])} deg")
    return Check(
        id="val-frequency-response", equations=(31, 32, 33),
        claim="Section 5 leaves the frequency characteristics to future work; the linear "
              "F_s/F_r of Theorem 1's loop is the prediction to test.",
        verdict="confirmed" if ok else "not-reproduced",
        evidence=(f"Empirical F_s/F_r of the nonlinear simulator (C1 continuous, {w['n']} sines "
                  f"of {fr.amplitude:g} N about {fr.F0:g} N, {fr.omega[0]:g}-{fr.omega[-1]:g} "
                  f"rad/s): max |difference| to the ideal loop {_fmt(w['max_abs_d_mag_db'])} dB, "
                  f"{_fmt(w['max_abs_d_phase_deg'])} deg; to the full-order linearisation "
                  f"{_fmt(w['max_abs_d_mag_db_full_order'])} dB, "
                  f"{_fmt(w['max_abs_d_phase_deg_full_order'])} deg. Resonance peak "
                  f"{_fmt(pk['mag_db_sim'] if pk else None)} dB near "
                  f"{_fmt(pk['omega_rad_s'] if pk else None)} rad/s. Tolerances "
                  f"{FREQ_TOL_DB:g} dB, {FREQ_TOL_DEG:g} deg. " + _amp_text(a) + "; ".join(more)),
        consequence=(("The linear Bode plot of the ideal loop is the measured frequency response "
                      "of C1 (continuous control) to within the tolerances; "
                      + (f"it has a resonance peak of F_s over F_r ({_fmt(rise)} dB above the "
                         f"lowest frequency, near {_fmt(pk['omega_rad_s'])} rad/s) that the "
                         "paper's time responses do not show." if resonant else
                         f"|F_s/F_r| has no resonance peak (at most {_fmt(rise)} dB above its "
                         "lowest-frequency value)."))
                     if ok else "The linear Bode plot does not match the simulator."),
        section="validation")
