"""Test oracles: frequency's own linearisations of the full-order loop, moved out of the package.

``pid_full_order`` is the hand-written analytic C2 Jacobian; ``numeric_full_order`` the
central differences of :func:`oracles.plant_python.rhs` and the compiled law;
``sample_full_order`` their sampled loop.  The package uses
:func:`hsea_analysis.linear.full_order_loop` (sympy-generated Jacobians) instead; the tests
compare it against these independent forms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hsea_analysis.linear.sampled import sample_loop
from hsea_analysis.linear.systems import StateSpaceBatch
from hsea_analysis.model.hydraulics import series_stiffness
from hsea_analysis.params import Params

__all__ = ["FULL_STATE_NAMES", "FullOrderLoop", "numeric_full_order", "pid_full_order",
           "sample_full_order"]

FULL_STATE_NAMES = ("x_load", "x_cyl", "xdot_load", "xdot_cyl", "F_1", "x_p", "v_p", "integral")


@dataclass(frozen=True)
class FullOrderLoop:
    """Linearised 5-state actuator + impedance filter + position PID (C2), batched.

    States :data:`FULL_STATE_NAMES`.  All matrices have a leading batch axis.

    Attributes
    ----------
    A_cl : ndarray, shape (n, 8, 8)
        Closed-loop state matrix (environment attached, all loops closed).
    L_wp : StateSpaceBatch
        Loop gain broken at the pump speed ``w_p`` (the inner loop's actuator input).
    L_E : StateSpaceBatch
        Loop gain broken at the force error ``E``, the full-order counterpart of the ideal
        loop's ``G/Z_t`` (the inner loop closed, the impedance loop cut).
    Y_port : StateSpaceBatch
        Driving-point admittance ``V_load/F_env`` with the environment removed.
    op : dict of ndarray
        Operating point: ``F_op`` [N], ``x_cyl`` [m], ``x_e`` [m], ``w_p`` [rad/s], and the
        hydraulic coefficients ``alpha`` [N/rad], ``beta`` [N/m], ``phi`` [1/s] there.
    """

    K_e: np.ndarray
    B_e: np.ndarray
    A_cl: np.ndarray
    L_wp: StateSpaceBatch
    L_E: StateSpaceBatch
    Y_port: StateSpaceBatch
    op: dict


def _hydraulics_and_slopes(x, b, pl, D_p):
    """``(alpha, beta, phi)`` of the derived eqs. (3)-(5) and their x_cyl-derivatives."""
    V1 = pl.V_A0 + pl.A1 * x
    V2 = pl.V_B0 - pl.A2 * x
    A1, A2, L = pl.A1, pl.A2, pl.L_p
    alpha = b * D_p * (A1 / V1 + A2 / V2)
    beta = -b * (A1**2 / V1 + A2**2 / V2)
    phi = -b * L * (1 / V1 + 1 / V2)
    d_alpha = b * D_p * (-A1**2 / V1**2 + A2**2 / V2**2)
    d_beta = -b * (-A1**3 / V1**2 + A2**3 / V2**2)
    d_phi = -b * L * (-A1 / V1**2 + A2 / V2**2)
    return alpha, beta, phi, d_alpha, d_beta, d_phi


def pid_full_order(params: Params, K_e, B_e, F_op=0.0, x_cyl=0.0, *, beta_p=None, D_p=None,
                   m_load=None) -> FullOrderLoop:
    """Analytic linearisation of the plant (8) with C2 (impedance filter + position PID (37)).

    Parameters
    ----------
    params : Params
        Plant (derived hydraulics), impedance, ``pid_position`` (its ``sign`` is used).
    K_e, B_e : array_like
        Environment stiffness [N/m] and damping [N s/m] (broadcast with ``F_op``, ``x_cyl``).
    F_op : array_like
        Contact force at the operating point, N (= F_s = F_1 = F_e in equilibrium).
    x_cyl : array_like
        Piston position at the operating point, m (|x_cyl| < x_lim1); the environment
        location ``x_e = x_cyl - F_op/K_es`` is chosen to put the equilibrium there.
    beta_p, D_p, m_load : float, optional
        Override the plant's bulk modulus [Pa], pump displacement [m^3/rad], load mass [kg].

    Returns
    -------
    FullOrderLoop

    Notes
    -----
    Equilibrium: ``x_p = 0``, ``E = 0``, ``F_1 = F_s = F_op``, velocities zero, and the pump
    supplies the leakage, ``w_p = -phi F_op/alpha``, through the PID integrator.  Jacobian of
    ``F_1' = alpha(x) w_p + beta(x) x4 + phi(x) F_1``: ``d/dx_cyl = alpha' w_p + phi' F_op``,
    ``d/dx4 = beta``, ``d/dF_1 = phi``, ``d/dw_p = alpha``.  The PID acts on
    ``e = x_cyl - x_c``, ``x_c = x_r + x_p`` (27) with ``x_r`` fixed; ``w_p = sign (kp e +
    ki int e + kd e')``.  The estimator is frozen at the true environment (``scenario="known"``).
    """
    K_e, B_e, F_op, x_op = (np.asarray(a, float) for a in np.broadcast_arrays(
        np.asarray(K_e, float).ravel(), np.asarray(B_e, float).ravel(),
        np.asarray(F_op, float).ravel(), np.asarray(x_cyl, float).ravel()))
    pl, imp, pid = params.plant, params.impedance, params.pid_position
    if np.any(np.abs(x_op) >= pl.x_lim1):
        raise ValueError(f"x_cyl must lie inside the stroke |x_cyl| < x_lim1 = {pl.x_lim1:g} m; "
                         f"got max |x_cyl| = {np.max(np.abs(x_op)):g} m")
    if np.any(K_e < 0) or np.any(B_e < 0):
        raise ValueError("K_e and B_e must be >= 0")
    b = pl.beta_e if beta_p is None else float(beta_p)
    Dp = pl.D_p if D_p is None else float(D_p)
    ml = pl.m_load if m_load is None else float(m_load)
    mc, Ks, Bc = pl.m_cyl, pl.K_s, pl.B_cyl
    n = K_e.size
    alpha, beta, phi, da, db, dphi = _hydraulics_and_slopes(x_op, b, pl, Dp)
    w_op = -phi * F_op / alpha
    with np.errstate(divide="ignore", invalid="ignore"):
        K_es = np.where(K_e > 0, K_e * Ks / (K_e + Ks), 0.0)
        x_e = np.where(K_e > 0, x_op - F_op / np.where(K_es > 0, K_es, 1.0), np.nan)

    def build(Ke, Be):
        A = np.zeros((n, 8, 8))
        A[:, 0, 2] = 1.0
        A[:, 1, 3] = 1.0
        A[:, 2, 0] = -(Ke + Ks) / ml
        A[:, 2, 1] = Ks / ml
        A[:, 2, 2] = -Be / ml
        A[:, 3, 0] = Ks / mc
        A[:, 3, 1] = -Ks / mc
        A[:, 3, 3] = -Bc / mc
        A[:, 3, 4] = 1.0 / mc
        A[:, 4, 1] = da * w_op + phi * 0 + dphi * F_op
        A[:, 4, 3] = beta
        A[:, 4, 4] = phi
        A[:, 5, 6] = 1.0
        A[:, 6, 0] = Ks / imp.M_t
        A[:, 6, 1] = -Ks / imp.M_t
        A[:, 6, 5] = -imp.K_t / imp.M_t
        A[:, 6, 6] = -imp.B_t / imp.M_t
        A[:, 7, 1] = 1.0
        A[:, 7, 5] = -1.0
        return A

    del db  # beta' multiplies x4 = 0 at the equilibrium
    A = build(K_e, B_e)
    Bw = np.zeros((n, 8, 1))
    Bw[:, 4, 0] = alpha
    sg = pid.sign
    Kx = np.zeros((n, 1, 8))
    Kx[:, 0, 1] = sg * pid.kp
    Kx[:, 0, 3] = sg * pid.kd
    Kx[:, 0, 5] = -sg * pid.kp
    Kx[:, 0, 6] = -sg * pid.kd
    Kx[:, 0, 7] = sg * pid.ki
    zero = np.zeros((n, 1, 1))
    A_cl = A + Bw @ Kx
    # broken at w_p: w_in drives the pump, the loop returns w_out = Kx X; L = -w_out/w_in
    L_wp = StateSpaceBatch(A, Bw, -Kx, zero)
    # broken at E: remove the spring force from the filter input, inject E_in there instead
    A_E = A_cl.copy()
    A_E[:, 6, 0] = 0.0
    A_E[:, 6, 1] = 0.0
    BE = np.zeros((n, 8, 1))
    BE[:, 6, 0] = 1.0 / imp.M_t
    CF = np.zeros((n, 1, 8))
    CF[:, 0, 0] = -Ks
    CF[:, 0, 1] = Ks
    L_E = StateSpaceBatch(A_E, BE, CF, zero)
    # port admittance: environment removed, force on the load in, load velocity out
    A0 = build(np.zeros(n), np.zeros(n)) + Bw @ Kx
    Bf = np.zeros((n, 8, 1))
    Bf[:, 2, 0] = 1.0 / ml
    Cv = np.zeros((n, 1, 8))
    Cv[:, 0, 2] = 1.0
    Y = StateSpaceBatch(A0, Bf, Cv, zero)
    op = {"F_op": F_op, "x_cyl": x_op, "x_e": x_e, "w_p": w_op, "alpha": alpha, "beta": beta,
          "phi": phi}
    return FullOrderLoop(K_e, B_e, A_cl, L_wp, L_E, Y, op)


def numeric_full_order(params: Params, controller: str, K_e: float, B_e: float,
                       F_op: float = 0.0, x_cyl: float = 0.0, rel_step: float = 1e-6
                       ) -> FullOrderLoop:
    """Finite-difference linearisation of the simulated closed loop (plant.rhs + compiled law).

    Parameters
    ----------
    params : Params
        Parameter set (plant bulk modulus, ``controller.beta_e``, ``D_p``, ``m_load`` ... as in
        the file; sweep them with ``params.replace``).
    controller : {"C1", "C2"}
        C1: DRC (9)-(13) with the simulator's defaults; C2: position PID (37).
    K_e, B_e : float
        Environment, N/m and N s/m.
    F_op, x_cyl : float
        Operating point: contact force [N] and piston position [m] (``x_e`` is placed so that
        the equilibrium is there).
    rel_step : float
        Central-difference step relative to each state's scale.

    Returns
    -------
    FullOrderLoop
        One row; ``L_E`` is the loop broken at the force error for C2 and ``None`` for C1
        (the DRC also uses the derivative of E, so the cut is not a proper loop gain).

    Notes
    -----
    The plant is :func:`hsea_analysis.plant.rhs` (d1 off) and the law is the compiled one the
    simulator runs (:mod:`hsea_analysis.controllers`), estimator frozen at the true
    environment.  The equilibrium is ``x_p = v_p = 0``, ``F_1 = F_s = F_op``, velocities zero,
    ``w_p = -phi F_op/alpha`` (leakage; the DRC's model gives the same ratio phi/alpha for any
    bulk modulus, so it is an equilibrium of C1 too); it is checked by the residual of the
    closed-loop rate, which must vanish.
    """
    from hsea_analysis.controllers import drc, pid_impedance
    from hsea_analysis.model.layout import NC
    from oracles.plant_python import plant_model, rhs
    from hsea_analysis.sim import scenario_setup

    if controller not in ("C1", "C2"):
        raise ValueError(f"controller must be 'C1' or 'C2'; got {controller!r}")
    if not K_e > 0:
        raise ValueError(f"K_e must be > 0 N/m; got {K_e!r}")
    pl = params.plant
    if abs(x_cyl) >= pl.x_lim1:
        raise ValueError(f"x_cyl must lie inside the stroke |x_cyl| < {pl.x_lim1:g} m; got {x_cyl}")
    Ks = pl.K_s
    K_es = series_stiffness(K_e, Ks)
    x_e = x_cyl - F_op / K_es
    p = params.replace("environment", x_e=x_e) if abs(x_e) < pl.x_lim2 else None
    if p is None:
        raise ValueError(f"operating point needs x_e = {x_e:g} m outside |x_e| < x_lim2")
    P, _ = scenario_setup(p, "known", K_e=K_e, B_e=B_e, d1_on=False)
    m = plant_model(p, K_e=K_e, B_e=B_e, d1_on=False)
    law = drc.law if controller == "C1" else pid_impedance.law
    alpha, _, phi = _hydraulics_and_slopes(np.array(x_cyl), pl.beta_e, pl, pl.D_p)[:3]
    w_op = float(-phi * F_op / alpha)
    x1 = x_e + F_op / K_e
    X = np.zeros(5 + NC)
    X[:5] = (x1, x1 + F_op / Ks, 0.0, 0.0, F_op)
    if controller == "C2":
        from hsea_analysis.linear import pid_integral_state

        X[5 + 2] = pid_integral_state(w_op, params.pid_position.ki,
                                      params.pid_position.sign)
    X[5 + 3], X[5 + 4] = K_e, B_e
    r = np.array([F_op, 0.0, 0.0, 0.0])
    fe = np.empty(2)
    cd = np.zeros(NC)
    active = [0, 1, 2, 3, 4, 5, 6] + ([7] if controller == "C2" else [])
    k = len(active)

    def parts(Xv, w_in=None):
        x, c = Xv[:5], Xv[5:]
        fe[0] = K_e * (x[0] - x_e) + B_e * x[2]
        fe[1] = K_e * x[2]
        w = law(0.0, x, c, r, fe, P, cd)
        u = w if w_in is None else w_in
        return np.concatenate([rhs(0.0, x, u, m), cd])[active], w

    f0, w0 = parts(X)
    scale0 = np.array([1e-3, 1e-3, 1e-2, 1e-2, 1e2, 1e-3, 1e-2, 1e-3])[:k]
    resid = np.abs(f0) / (np.abs(scale0) * 1e3)
    if np.max(resid) > 1e-6 or abs(w0 - w_op) > 1e-6 * max(1.0, abs(w_op)):
        raise ValueError(f"{controller}: no equilibrium at F_op = {F_op} N, x_cyl = {x_cyl} m "
                         f"(rate residual {f0}, w_p = {w0} vs {w_op})")
    A_open = np.zeros((k, k))
    Kx = np.zeros((1, k))
    for jj, j in enumerate(active):
        h = rel_step * scale0[jj]
        d = np.zeros_like(X)
        d[5 + j - 5 if j >= 5 else j] = h
        fp, wpl = parts(X + d, w_in=w_op)
        fm, wmi = parts(X - d, w_in=w_op)
        A_open[:, jj] = (fp - fm) / (2 * h)
        Kx[0, jj] = (wpl - wmi) / (2 * h)
    hw = 1e-6 * max(1.0, abs(w_op))
    Bw = ((parts(X, w_in=w_op + hw)[0] - parts(X, w_in=w_op - hw)[0]) / (2 * hw))[:, None]
    A_cl = A_open + Bw @ Kx
    zero = np.zeros((1, 1, 1))
    L_wp = StateSpaceBatch(A_open[None], Bw[None], -Kx[None], zero)
    L_E = None
    if controller == "C2":
        A_E = A_cl.copy()
        A_E[6, 0] = 0.0
        A_E[6, 1] = 0.0
        BE = np.zeros((k, 1))
        BE[6, 0] = 1.0 / params.impedance.M_t
        CF = np.zeros((1, k))
        CF[0, 0], CF[0, 1] = -Ks, Ks
        L_E = StateSpaceBatch(A_E[None], BE[None], CF[None], zero)
    A0 = A_cl.copy()
    A0[2, 0] += K_e / m.m_load
    A0[2, 2] += B_e / m.m_load
    Bf = np.zeros((k, 1))
    Bf[2, 0] = 1.0 / m.m_load
    Cv = np.zeros((1, k))
    Cv[0, 2] = 1.0
    Y = StateSpaceBatch(A0[None], Bf[None], Cv[None], zero)
    op = {"F_op": np.array([F_op]), "x_cyl": np.array([x_cyl]), "x_e": np.array([x_e]),
          "w_p": np.array([w_op]), "alpha": np.array([float(alpha)]),
          "phi": np.array([float(phi)]), "controller": controller}
    return FullOrderLoop(np.array([K_e]), np.array([B_e]), A_cl[None], L_wp, L_E, Y, op)


def sample_full_order(fo: FullOrderLoop, dt: float) -> tuple[StateSpaceBatch, np.ndarray]:
    """The full-order loop with the law sampled at ``dt``: ZOH on ``w_p``, Euler controller.

    Parameters
    ----------
    fo : FullOrderLoop
        Continuous linearisation (plant states first, then controller states).
    dt : float
        Sample time, s.

    Returns
    -------
    L : StateSpaceBatch
        Discrete loop gain broken at ``w_p``.
    A_cl : ndarray
        Discrete closed-loop state matrices (stable iff all ``|eig| < 1``).

    Notes
    -----
    As in the simulator: at ``t_k`` the law reads the plant state, ``w_p[k]`` is held
    over the period (the plant is discretised exactly, ZOH), and the controller states
    (impedance filter, integrator) advance by one forward-Euler step.
    """
    Aod, Bod = sample_loop(fo.L_wp.A, fo.L_wp.B, dt)
    C = fo.L_wp.C
    L = StateSpaceBatch(Aod, Bod, C, fo.L_wp.D, dt)
    return L, L.closed_loop_A()
