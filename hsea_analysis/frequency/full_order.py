"""The full-order study: the 5-state actuator with C1 or C2 linearised, continuous and sampled.

The finite-difference linearisation (:func:`numeric_full_order`), the analytic C2 one
(:func:`pid_full_order`), the sampled loop (:func:`sample_full_order`) and
``_hydraulics_and_slopes`` stay here until the one linearisation of :mod:`hsea_analysis.linearize`
replaces them (issue 11, round 2).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..checks import Check
from ..linear.sampled import sample_loop
from ..linear.systems import RationalBatch, StateSpaceBatch
from ..model.hydraulics import series_stiffness
from ..params import Params
from .claims import _check_c1_sampled, _check_c2_stability, _check_fo_passivity, _check_prop1
from .ideal import ideal_loop
from .passivity import passivity_statespace
from .polys import closed_loop_poles
from .stability_margins import margins
from .study import FULL_ORDER_K_E_GRID, FULL_ORDER_POINTS
from .sweeps import _loop_rows, _num, _round_row

__all__ = [
    "FULL_STATE_NAMES",
    "FullOrderLoop",
    "FullOrderStudy",
    "numeric_full_order",
    "pid_full_order",
    "sample_full_order",
]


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
    from ..controllers import drc, pid_impedance
    from ..model.layout import NC
    from ..model.plant_python import plant_model, rhs
    from ..sim import scenario_setup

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
        from ..linear import pid_integral_state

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


def _full_order_points(params: Params):
    """Operating points ``(F_op [N], x_cyl [m])`` and stiffnesses [N/m] of the full-order study."""
    F = params.reference.F_max
    xl = params.plant.x_lim1
    ops = tuple((fF * F, fx * xl) for fF, fx in FULL_ORDER_POINTS)
    K = tuple(float(k) for k in np.geomspace(*FULL_ORDER_K_E_GRID))
    return ops, K


@dataclass(frozen=True)
class FullOrderStudy:
    """Full-order (C1, C2) loops at several operating points and stiffnesses, continuous and
    sampled; rows for summary.json, port passivity, and the comparison with the ideal loop."""

    rows: list
    sampled_rows: list
    passivity: tuple
    loops: tuple
    skipped: tuple
    notes: tuple
    dt: float
    passivity_point: dict = field(default_factory=dict)

    def checks(self, a) -> list[Check]:
        """Verdicts of the study; ``a`` is the :class:`FrequencyAnalysis` it is part of."""
        return [_check_prop1(a, self), _check_c2_stability(self), _check_c1_sampled(self),
                _check_fo_passivity(self, "C1"), _check_fo_passivity(self, "C2")]


def _fo_row(fo: FullOrderLoop, L: StateSpaceBatch, controller: str, loop: str, dt=None,
            A_cl=None) -> dict:
    mg = margins(L)
    A = fo.A_cl if A_cl is None else A_cl
    poles = np.linalg.eigvals(A)
    row = _loop_rows(fo.K_e, fo.B_e, mg, np.full(1, np.nan), poles, None, dt=dt)[0]
    row.pop("bandwidth_rad_s", None)
    row.update({"controller": controller, "loop": loop, "F_op": float(fo.op["F_op"][0]),
                "x_cyl": float(fo.op["x_cyl"][0]), "w_p_op_rad_s": float(fo.op["w_p"][0])})
    if dt is not None:
        row["dt_s"] = dt
        row["delay_margin_samples"] = _num(mg.delay_margin[0] / dt)
    return _round_row(row)


def _linearize_crosscheck(params, fo, ctrl, K, B, F, x, ideal, i) -> dict:
    """Compare with :mod:`hsea_analysis.linearize` (analytic Jacobians) when it is present.

    Returns the largest relative difference of ``L(jw)`` at the pump input over 0.1-1e4 rad/s
    and the largest relative deviation of the full-order ``F_s/F_r`` from the ideal loop's up
    to twice the ideal crossover.
    """
    from ..linear import full_order_loop

    ll = full_order_loop(params, ctrl, F_op=F, K_e=K, B_e=B, x_cyl=x)
    w = np.geomspace(0.1, 1e4, 200)
    L1 = ll.loop_frequency_response(w)
    L2 = fo.L_wp.response(w, rows=np.zeros(w.size, int))
    out = {"linearize_loop_max_rel_diff": float(np.max(np.abs(L1 - L2) / np.abs(L2)))}
    w_hi = 2 * float(margins(RationalBatch(ideal.L.num[i:i + 1], ideal.L.den[i:i + 1])).wgc[0])
    if np.isfinite(w_hi):
        ww = np.geomspace(0.1, w_hi, 200)
        Tf = ll.frequency_response(ww)[:, 0]
        Ti = ideal.Fs_Fr.response(ww, rows=np.full(ww.size, i))
        out["Fs_Fr_max_rel_dev_from_ideal"] = float(np.max(np.abs(Tf - Ti) / np.abs(Ti)))
    return out


def _full_order(params: Params) -> FullOrderStudy:
    """Linearise C1 and C2 about the operating points of :func:`_full_order_points`."""
    ops, Ks = _full_order_points(params)
    B = params.environment.B_e
    dt = params.run.dt
    ideal = ideal_loop(params, np.array(Ks), np.full(len(Ks), B))
    mi = margins(ideal.L)
    ideal_pm = dict(zip(Ks, mi.pm))
    ideal_poles = dict(zip(Ks, closed_loop_poles(ideal.char)))
    rows, srows, loops, skipped = [], [], [], []
    for ctrl in ("C1", "C2"):
        for K in Ks:
            for F, x in ops:
                try:
                    fo = numeric_full_order(params, ctrl, K, B, F, x)
                except ValueError as exc:
                    skipped.append({"controller": ctrl, "K_e": K, "F_op": F, "x_cyl": x,
                                    "reason": str(exc)})
                    continue
                loops.append(fo)
                r = _fo_row(fo, fo.L_wp, ctrl, "w_p")
                r["ideal_phase_margin_deg"] = _num(ideal_pm[K])
                # how closely the full-order loop keeps the ideal loop's four poles
                q = np.linalg.eigvals(fo.A_cl[0])
                pi = ideal_poles[K]
                r["ideal_max_real_pole"] = float(pi.real.max())
                r["ideal_pole_match_rel"] = float(np.max(
                    np.min(np.abs(pi[:, None] - q[None, :]), axis=1) / np.abs(pi)))
                if fo.L_E is not None:
                    mE = margins(fo.L_E)
                    r["E_loop_gain_margin"] = _num(mE.gm[0])
                    r["E_loop_phase_margin_deg"] = _num(mE.pm[0])
                    r["E_loop_crossover_rad_s"] = _num(mE.wgc[0])
                    r["E_loop_disk_margin"] = _num(mE.disk_margin[0])
                    pmE, pmI = mE.pm[0], ideal_pm[K]
                    r["phase_margin_survival"] = (_num(pmE / pmI) if np.isfinite(pmE)
                                                  and np.isfinite(pmI) else None)
                r.update(_linearize_crosscheck(params, fo, ctrl, K, B, F, x, ideal, Ks.index(K)))
                rows.append(_round_row(r))
                Ld, Ad = sample_full_order(fo, dt)
                sr = _fo_row(fo, Ld, ctrl, "w_p_sampled", dt=dt, A_cl=Ad)
                srows.append(sr)
    # port passivity of each controller at the mid operating point and the nominal stiffness
    pas = []
    F_mid, x_mid = ops[1]
    for ctrl in ("C1", "C2"):
        try:
            fo = numeric_full_order(params, ctrl, params.environment.K_e, B, F_mid, x_mid)
        except ValueError:
            continue
        pas.append(passivity_statespace(fo.Y_port, label=f"full order {ctrl}"))
    notes = (
        ("Full order: central finite differences of plant.rhs (derived hydraulics, d1 off) and "
        "of the compiled control law the simulator runs (estimator frozen at the true "
        "environment); C2's Jacobian agrees with the analytic one of pid_full_order."),
        ("Loop 'w_p' is broken at the pump speed; for C2 'E_loop_*' break the outer loop at the "
        "force error, the counterpart of the ideal L = G/Z_t (C1's law also uses dE/dt, so "
        "that cut is not a proper loop gain for it)."),
        (f"Sampled full order: w_p held over dt = {dt:g} s (ZOH), controller states advanced "
        "by forward Euler, as in the simulator."),
    )
    return FullOrderStudy(rows, srows, tuple(pas), tuple(loops), tuple(skipped), notes, dt,
                          {"K_e": params.environment.K_e, "B_e": B, "F_op": F_mid,
                           "x_cyl": x_mid})
