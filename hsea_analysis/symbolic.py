"""First-principles sympy derivations of the paper's model, controller and impedance loop.

Each public ``derive_*`` function is pure (no arguments that change its
meaning, or hashable sympy arguments) and cached with :func:`functools.lru_cache`;
only the derivations are cached, never a verdict (verdicts are computed in
:mod:`hsea_analysis.ledger` by comparing these results with the transcriptions in
:mod:`hsea_analysis.paper_eqs`).

Numeric helpers (:func:`routh_conditions_numeric`, :func:`ideal_loop_char_poly_coeffs`)
evaluate the sympy results with :func:`sympy.lambdify`; callers pass floats and get
floats, so numeric modules can use them without building sympy expressions.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp

from . import symbols as S

__all__ = [
    # hydraulics and state equations
    "Hydraulics",
    "derive_hydraulics",
    "gamma_remainder",
    "derive_state_equations",
    "newton_balances",
    "ddt",
    "plant_field",
    # backstepping
    "Backstepping",
    "derive_backstepping",
    "minimal_laws",
    "corrected_laws",
    "cross_term_cancelling_gains",
    "arc_gain_requirement",
    "comparison_bound_residual",
    "bulk_modulus_mismatch",
    # adaptation
    "Adaptation",
    "derive_adaptation",
    "quadratic_form_matrix",
    # PID sign
    "pid_loop_constant_coefficient",
    # impedance loop
    "ImpedanceLoop",
    "derive_impedance_loop",
    "ideal_loop_polynomial",
    "routh_hurwitz_conditions",
    "hurwitz_delta3_certificate",
    "has_positive_coefficients",
    "routh_conditions_numeric",
    "ideal_loop_char_poly_coeffs",
]


# ============================================================================ hydraulics


@dataclass(frozen=True)
class Hydraulics:
    """Chamber continuity and the force dynamics (2) that follow from it.

    Attributes
    ----------
    Pdot1, Pdot2 : sympy.Expr
        Chamber pressure rates, Pa/s:
        ``P1' = beta_e/V1 (D_p w_p - A1 xdot_cyl - L_p (P1 - P2))``,
        ``P2' = beta_e/V2 (-D_p w_p + A2 xdot_cyl + L_p (P1 - P2))``.
    Fdot1 : sympy.Expr
        ``A1 P1' - A2 P2'`` (time derivative of ``F_1 = P1 A1 - P2 A2``, eq. (2)), N/s.
    alpha, beta : sympy.Expr
        Coefficients of ``w_p`` and ``xdot_cyl`` in ``Fdot1`` (eqs. (3), (4)).
    leakage : sympy.Expr
        The remaining term ``-beta_e L_p (A1/V1 + A2/V2)(P1 - P2)``.
    varphi_equal_area : sympy.Expr
        ``leakage / F_1`` when ``A1 = A2`` (eq. (5)); for ``A1 != A2`` the leakage is not
        proportional to ``F_1`` (see :func:`gamma_remainder`).
    """

    Pdot1: sp.Expr
    Pdot2: sp.Expr
    Fdot1: sp.Expr
    alpha: sp.Expr
    beta: sp.Expr
    leakage: sp.Expr
    varphi_equal_area: sp.Expr


@lru_cache(maxsize=1)
def derive_hydraulics() -> Hydraulics:
    """Derive (2)-(5) from chamber continuity with compressibility and cross-port leakage.

    Notes
    -----
    Mass conservation in chamber ``i`` with volume ``V_i`` and bulk modulus ``beta_e`` gives
    ``(V_i/beta_e) P_i' = Q_in,i - V_i'``.  The pump delivers ``D_p w_p`` into chamber A and
    draws it from B; ``V1' = A1 xdot_cyl``, ``V2' = -A2 xdot_cyl``; the leakage ``L_p (P1 - P2)``
    flows from A to B.  The volumes are the ones printed after (5).
    """
    b = S.beta_e
    leak = S.L_p * (S.P1 - S.P2)
    Pdot1 = b / S.V1 * (S.D_p * S.w_p - S.A1 * S.xdot_cyl - leak)
    Pdot2 = b / S.V2 * (-S.D_p * S.w_p + S.A2 * S.xdot_cyl + leak)
    Fdot1 = sp.expand(S.A1 * Pdot1 - S.A2 * Pdot2)
    alpha = sp.factor(Fdot1.coeff(S.w_p))
    beta = sp.factor(Fdot1.coeff(S.xdot_cyl))
    rest = sp.expand(Fdot1 - alpha * S.w_p - beta * S.xdot_cyl)
    leakage = sp.factor(rest)
    A = sp.Symbol("A", positive=True)
    F1_eq = A * (S.P1 - S.P2)
    varphi_eq = sp.factor(sp.cancel(leakage.subs({S.A1: A, S.A2: A}) / F1_eq))
    return Hydraulics(Pdot1=Pdot1, Pdot2=Pdot2, Fdot1=Fdot1, alpha=alpha, beta=beta,
                      leakage=leakage, varphi_equal_area=varphi_eq)


@lru_cache(maxsize=16)
def gamma_remainder(alpha_expr: sp.Expr, beta_expr: sp.Expr, varphi_expr: sp.Expr) -> sp.Expr:
    """``gamma = Fdot_1 - (alpha w_p + beta xdot_cyl + varphi F_1)`` with ``P1`` eliminated.

    Parameters
    ----------
    alpha_expr, beta_expr, varphi_expr : sympy.Expr
        Candidate coefficients of (2) (derived or printed), in ``V1, V2``.

    Returns
    -------
    sympy.Expr
        The remainder as a function of ``F_1`` and ``P2`` (``P1 = (F_1 + A2 P2)/A1``).  For the
        derived ``alpha, beta`` and the equal-area ``varphi`` it is
        ``-beta_e L_p (A2 - A1)(P2/V1 + P1/V2)``: it depends on a chamber pressure, not only
        on ``(x_cyl, xdot_cyl)`` as (2) prints.
    """
    H = derive_hydraulics()
    g = H.Fdot1 - (alpha_expr * S.w_p + beta_expr * S.xdot_cyl + varphi_expr * S.F_1)
    g = g.subs(S.P1, (S.F_1 + S.A2 * S.P2) / S.A1)
    return sp.factor(sp.simplify(sp.expand(g)))


@lru_cache(maxsize=1)
def derive_state_equations() -> tuple[sp.Expr, ...]:
    """The state equations (8) obtained by solving (1) for the accelerations.

    Returns
    -------
    tuple of sympy.Expr
        ``(x1', .., x5')`` in the states ``x1 .. x5`` (layout of (8)), with (1) as printed
        for the mechanics (environment at ``x_e = 0``) and (2) for ``x5' = F_1'`` with
        ``gamma`` (and the bulk-modulus error) lumped into ``d1`` (Remark 1).

    Notes
    -----
    Newton's law on the piston: ``m_cyl x_cyl'' = F_1 - B_cyl x_cyl' - K_s (x_cyl - x_load)``;
    on the load: ``m_load x_load'' = K_s (x_cyl - x_load) - K_e x_load - B_e x_load'``.  These
    are the free-body balances; the ledger compares them with (1) as printed.
    """
    sub = {S.x_load: S.x1, S.x_cyl: S.x2, S.xdot_load: S.x3, S.xdot_cyl: S.x4, S.F_1: S.x5}
    cyl = sp.Eq(S.m_cyl * S.xddot_cyl,
                S.F_1 - S.B_cyl * S.xdot_cyl - S.K_s * (S.x_cyl - S.x_load))
    load = sp.Eq(S.m_load * S.xddot_load,
                 S.K_s * (S.x_cyl - S.x_load) - S.K_e * S.x_load - S.B_e * S.xdot_load)
    acc = sp.solve([cyl, load], [S.xddot_cyl, S.xddot_load], dict=True)[0]
    x5dot = S.alpha * S.w_p + S.beta * S.x4 + S.varphi * S.x5 + S.d1
    return (S.x3, S.x4, sp.expand(acc[S.xddot_load].subs(sub)),
            sp.expand(acc[S.xddot_cyl].subs(sub)), x5dot)


@lru_cache(maxsize=1)
def newton_balances() -> tuple[sp.Expr, sp.Expr]:
    """Free-body balances of piston and load written as ``... = 0`` (the derived (1)).

    The load balance keeps the environment position ``x_e``:
    ``m_load x_load'' + B_e x_load' + K_e (x_load - x_e) - K_s (x_cyl - x_load) = 0``.
    """
    cyl = S.m_cyl * S.xddot_cyl + S.B_cyl * S.xdot_cyl + S.K_s * (S.x_cyl - S.x_load) - S.F_1
    load = (S.m_load * S.xddot_load + S.B_e * S.xdot_load + S.K_e * (S.x_load - S.x_e)
            - S.K_s * (S.x_cyl - S.x_load))
    return cyl, load


# ============================================================================ backstepping


def plant_field(w: sp.Expr) -> dict[sp.Symbol, sp.Expr]:
    """Vector field of the derived (8) with input ``w_p = w``, plus the reference chain.

    ``x_c^{(k)}' = x_c^{(k+1)}`` for the command and its derivatives.  ``alpha``, ``beta``,
    ``varphi`` stand for the (position-dependent) coefficients, known exactly to the
    controller; the bulk-modulus error is part of ``d1`` (Remark 1).
    """
    f = dict(zip((S.x1, S.x2, S.x3, S.x4, S.x5), derive_state_equations()))
    f[S.x5] = f[S.x5].subs(S.w_p, w)
    for a, b in zip(S.xc_derivs[:-1], S.xc_derivs[1:]):
        f[a] = b
    return f


def ddt(expr: sp.Expr, field: dict[sp.Symbol, sp.Expr]) -> sp.Expr:
    """Time derivative of ``expr`` along ``field`` (Lie derivative; d1 treated as an input).

    Raises
    ------
    ValueError
        If ``expr`` depends on the highest reference derivative (its derivative is unknown).
    """
    if S.xc_derivs[-1] in expr.free_symbols:
        raise ValueError("ddt: expression depends on the 4th derivative of x_c; "
                         "extend symbols.xc_derivs")
    return sp.expand(sum(sp.diff(expr, v) * fv for v, fv in field.items()
                         if v in expr.free_symbols))


@dataclass(frozen=True)
class Backstepping:
    """Error dynamics and Lyapunov derivative of one version of the laws (9)-(13).

    Attributes
    ----------
    zdot : tuple of sympy.Expr
        ``(z1', z2', z3')`` in the coordinates ``z1, z2, z3`` (plus load states ``x1, x3``,
        the reference ``x_c`` derivatives and ``d1`` where they do not cancel).
    V3dot : sympy.Expr
        ``z1 z1' + z2 z2' + z3 z3'`` (the derivative of (15)), expanded, every term kept.
    x5eq, w_p : sympy.Expr
        The laws in the states, for reference.
    """

    zdot: tuple[sp.Expr, sp.Expr, sp.Expr]
    V3dot: sp.Expr
    x5eq: sp.Expr
    w_p: sp.Expr


def minimal_laws() -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """Dimensionally consistent reading of (11) and (13): ``(x4eq, x5eq, w_p numerator extra)``.

    ``x5eq = B_cyl x4 + K_s (x2 - x1) + m_cyl xdot_4eq - k2 z2`` (the model compensation that
    makes ``m_cyl z2' = -k2 z2 + z3``), and (13) unchanged.
    """
    from .paper_eqs import xdot_4eq  # the placeholder for the derivative of x4eq
    x4eq = S.xc_derivs[1] - S.k1 * S.z1
    x5eq = S.B_cyl * S.x4 + S.K_s * (S.x2 - S.x1) + S.m_cyl * xdot_4eq - S.k2 * S.z2
    return x4eq, x5eq, sp.Integer(0)


def corrected_laws(c1: sp.Expr = S.m_cyl, c3: sp.Expr = 1 / S.m_cyl):
    """Backstepping laws with the cross-term cancellation terms ``-c1 z1`` and ``-c3 z2``.

    ``x5eq`` of :func:`minimal_laws` minus ``c1 z1``; the ``w_p`` numerator of (13) plus
    ``-c3 z2``.  For the unweighted (15), :func:`cross_term_cancelling_gains` gives
    ``c1 = m_cyl``, ``c3 = 1/m_cyl`` (with implicit unit constants).
    """
    x4eq, x5eq, _ = minimal_laws()
    return x4eq, x5eq - c1 * S.z1, -c3 * S.z2


def _w_terms():
    from . import paper_eqs as pe
    return pe.eq13_w_a, pe.eq13_w_s1, pe.eq13_w_s2


def derive_backstepping(x4eq: sp.Expr, x5eq: sp.Expr, w_extra: sp.Expr,
                        w_a: sp.Expr | None = None, w_s1: sp.Expr | None = None,
                        w_s2: sp.Expr | None = None,
                        weights: tuple = (1, 1, 1)) -> Backstepping:
    """Error dynamics of ``z1 = x2 - x_c``, ``z2 = x4 - x4eq``, ``z3 = x5 - x5eq`` under given laws.

    Parameters
    ----------
    x4eq : sympy.Expr
        Virtual velocity (9) in ``x_c'`` and ``z1``.
    x5eq : sympy.Expr
        Virtual force (11) in the states, ``z1``, ``z2`` and the placeholder ``xdot_4eq``.
    w_extra : sympy.Expr
        Extra term added to the ``w_p`` numerator of (13) (in ``z2``), 0 for (13) as printed.
    w_a, w_s1, w_s2 : sympy.Expr, optional
        Terms of (13) in the placeholders ``xdot_5eq`` and ``z3``; default: the printed (13).
    weights : tuple
        ``(w1, w2, w3)`` of ``V = (w1 z1^2 + w2 z2^2 + w3 z3^2)/2``; (15) is ``(1, 1, 1)``.

    Notes
    -----
    The plant is the derived (8) (:func:`derive_state_equations`), i.e. (12) with ``x_v`` read
    as ``x4``.  Time derivatives of the virtual controls are taken along the plant field.
    """
    if w_a is None:
        w_a, w_s1, w_s2 = _w_terms()  # read at call time, so part of the cache key below
    return _derive_backstepping(sp.sympify(x4eq), sp.sympify(x5eq), sp.sympify(w_extra),
                                sp.sympify(w_a), sp.sympify(w_s1), sp.sympify(w_s2),
                                tuple(sp.sympify(w) for w in weights))


@lru_cache(maxsize=64)
def _derive_backstepping(x4eq, x5eq, w_extra, w_a, w_s1, w_s2, weights) -> Backstepping:
    from .paper_eqs import xdot_4eq, xdot_5eq
    z1e = S.x2 - S.x_c
    x4eq_e = x4eq.subs(S.z1, z1e)
    z2e = S.x4 - x4eq_e
    f0 = plant_field(S.w_p)
    x5eq_e = sp.expand(x5eq.subs({xdot_4eq: ddt(x4eq_e, f0)}).subs({S.z2: z2e}).subs(S.z1, z1e))
    z3e = S.x5 - x5eq_e
    num = (w_a + w_s1 + w_s2 + w_extra)
    num = num.subs(xdot_5eq, ddt(x5eq_e, f0)).subs(S.z3, z3e).subs(S.z2, z2e).subs(S.z1, z1e)
    w = num / S.alpha
    f = plant_field(w)
    zdot_x = [ddt(z1e, f), ddt(z2e, f), ddt(z3e, f)]
    # to z coordinates: x5 -> z3 + x5eq, x4 -> z2 + x4eq, x2 -> z1 + x_c
    back = [(S.x5, S.z3 + x5eq_e), (S.x4, S.z2 + x4eq_e), (S.x2, S.z1 + S.x_c)]
    zdot = []
    for e in zdot_x:
        for v, r in back:
            e = e.subs(v, r)
        zdot.append(sp.expand(e))
    w1, w2, w3 = weights
    V3dot = sp.expand(w1 * S.z1 * zdot[0] + w2 * S.z2 * zdot[1] + w3 * S.z3 * zdot[2])
    return Backstepping(zdot=tuple(zdot), V3dot=V3dot, x5eq=x5eq_e, w_p=w)


@lru_cache(maxsize=1)
def cross_term_cancelling_gains() -> dict[str, sp.Expr]:
    """Solve for ``c1, c3`` that cancel the ``z1 z2`` and ``z2 z3`` terms of ``V'``.

    Returns
    -------
    dict
        ``{"c1", "c3"}`` for the unweighted (15), and ``{"c1_w", "c3_w"}`` for
        ``V = (w1 z1^2 + w2 z2^2 + w3 z3^2)/2`` with positive weight symbols ``w1, w2, w3``.
    """
    c1, c3 = sp.symbols("c_1 c_3")
    wts = sp.symbols("w_1 w_2 w_3", positive=True)
    out = {}
    for tag, weights in (("", (1, 1, 1)), ("_w", wts)):
        x4eq, x5eq, extra = corrected_laws(c1, c3)
        B = derive_backstepping(x4eq, x5eq, extra, weights=weights)
        P = sp.Poly(B.V3dot, S.z1, S.z2, S.z3)
        eqs = [P.coeff_monomial(S.z1 * S.z2), P.coeff_monomial(S.z2 * S.z3)]
        sol = sp.solve(eqs, [c1, c3], dict=True)[0]
        out["c1" + tag], out["c3" + tag] = sp.simplify(sol[c1]), sp.simplify(sol[c3])
    return out


@lru_cache(maxsize=1)
def arc_gain_requirement() -> dict[str, sp.Expr]:
    """Standard adaptive-robust-control gain for ``w_s2 = -kappa z3`` and ``|d1| <= h``.

    Returns
    -------
    dict
        ``worst`` = ``max_{z3} z3 (-kappa z3 + h)`` = ``h^2/(4 kappa)`` (kappa > 0), and
        ``kappa_min`` = ``h^2/(4 eps3)``: condition (i) ``z3 (w_s2 + d1) <= eps3`` holds for all
        ``z3`` and ``|d1| <= h`` iff ``kappa >= kappa_min``; condition (ii) ``z3 w_s2 <= 0``
        iff ``kappa >= 0``.
    """
    kappa = sp.Symbol("kappa", positive=True)
    zz = sp.Symbol("z_3", real=True)
    f = zz * (-kappa * zz + S.h_d)
    zstar = sp.solve(sp.diff(f, zz), zz)[0]
    worst = sp.simplify(f.subs(zz, zstar))
    kmin = sp.solve(sp.Eq(worst, S.eps3), kappa)[0]
    return {"kappa": kappa, "worst": worst, "kappa_min": kmin}


def comparison_bound_residual(bound: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """Residuals of ``W' = -2 lambda W + eps3`` and ``W(0) = V3(0)`` for a candidate bound W(t).

    A bound that makes both residuals vanish is the comparison-lemma bound of (16)->(17).
    """
    ode = sp.simplify(sp.diff(bound, S.t) + 2 * S.lam * bound - S.eps3)
    ic = sp.simplify(bound.subs(S.t, 0) - S.V0)
    return ode, ic


@lru_cache(maxsize=1)
def bulk_modulus_mismatch() -> dict[str, sp.Expr]:
    """z3 dynamics when the controller's bulk modulus is ``beta_e / rho`` (section 4.1.2).

    The controller's ``alpha, beta, varphi`` are all proportional to ``beta_e``, so they are the
    plant's divided by ``rho = beta_e,plant / beta_e,controller``.  With (13) and the minimal
    (11), along the plant:

    ``z3' = -rho (k3 + k3s2) z3 + d1 + (rho - 1) xdot_5eq``.

    Returns
    -------
    dict
        ``rho`` (symbol), ``z3dot`` (in the states), ``claimed`` (the form above, in the states)
        and ``residual`` (their difference, simplified; 0 when the form is right).
    """
    from . import paper_eqs as pe
    rho = sp.Symbol("rho", positive=True)
    x4eq, x5eq, _ = minimal_laws()
    w_a = rho * pe.eq13_w_a.subs({S.beta: S.beta / rho, S.varphi: S.varphi / rho})
    B = derive_backstepping(x4eq, x5eq, sp.Integer(0), w_a, rho * pe.eq13_w_s1,
                            rho * pe.eq13_w_s2)
    f0 = plant_field(S.w_p)
    x5eq_e = B.x5eq
    z3e = S.x5 - x5eq_e
    f = plant_field(B.w_p)
    z3dot = ddt(z3e, f)
    claimed = (-rho * (S.k3 + S.k3s2) * z3e + S.d1 + (rho - 1) * ddt(x5eq_e, f0))
    return {"rho": rho, "z3dot": z3dot, "claimed": claimed,
            "residual": sp.simplify(sp.expand(z3dot - claimed))}


# ============================================================================ adaptation


@dataclass(frozen=True)
class Adaptation:
    """Derived estimation error, adaptive law and Lyapunov derivative of (19)-(24)."""

    F_e_true: sp.Expr
    F_e_tilde: sp.Expr
    theta_tilde: sp.Matrix
    phi: sp.Matrix
    theta_tilde_dot: sp.Matrix
    Vdot: sp.Expr
    Vdot_matrix: sp.Matrix


@lru_cache(maxsize=1)
def derive_adaptation() -> Adaptation:
    """Derive (20)-(24): the contact force of the spring-damper environment and the gradient law.

    Notes
    -----
    The environment force is ``F_e = K_e (x_load - x_e) + B_e xdot_load`` (the spring-damper of
    Fig. 1).  ``theta = (K_e, B_e)`` is constant, so ``theta_tilde' = theta_hat'``; the law is the
    gradient ``-Gamma^{-1} d(F_e_tilde^2/2)/d theta_hat``.  ``V = theta_tilde^T Gamma theta_tilde``
    with symmetric ``Gamma`` gives ``V' = 2 theta_tilde^T Gamma theta_tilde'``.
    """
    Gk, Gb = S.Gamma_K, S.Gamma_B
    Gamma = sp.diag(Gk, Gb)
    F_true = S.K_e * (S.x_load - S.x_e) + S.B_e * S.xdot_load
    F_hat = S.K_e_hat * (S.x_load - S.x_e) + S.B_e_hat * S.xdot_load
    Ft = sp.expand(F_hat - F_true)
    th_hat = sp.Matrix([S.K_e_hat, S.B_e_hat])
    phi = sp.Matrix([sp.diff(F_hat, v) for v in th_hat])
    theta_t = th_hat - sp.Matrix([S.K_e, S.B_e])
    grad = sp.Matrix([sp.diff(Ft**2 / 2, v) for v in th_hat])
    tdot = sp.expand(-Gamma.inv() * grad)
    Vfun = (theta_t.T * Gamma * theta_t)[0, 0]
    Vdot = sp.factor(sum(sp.diff(Vfun, v) * tdot[i] for i, v in enumerate(th_hat)))
    return Adaptation(F_e_true=F_true, F_e_tilde=Ft, theta_tilde=theta_t, phi=phi,
                      theta_tilde_dot=tdot, Vdot=Vdot, Vdot_matrix=quadratic_form_matrix(Vdot))


def quadratic_form_matrix(q: sp.Expr) -> sp.Matrix:
    """Symmetric matrix ``Q`` with ``q = theta_tilde^T Q theta_tilde`` (Hessian / 2 in K_e_hat, B_e_hat)."""
    v = (S.K_e_hat, S.B_e_hat)
    return sp.Matrix(2, 2, lambda i, j: sp.simplify(sp.diff(q, v[i], v[j]) / 2))


# ============================================================================ PID sign


@lru_cache(maxsize=8)
def pid_loop_constant_coefficient(error: sp.Expr, error_rate: sp.Expr) -> sp.Expr:
    """Constant coefficient of the linearised closed loop of plant (8) and a PID on ``error``.

    Parameters
    ----------
    error, error_rate : sympy.Expr
        The printed error (in ``x_cyl``, ``x_r``, ``F_e``, ``F_r`` ...) and its rate.

    Returns
    -------
    sympy.Expr
        ``p(0) = det(-A)`` of the monic characteristic polynomial ``p(s) = det(s I - A)`` of
        the 6-state loop (5 plant states and the integral of ``error``) around ``x = 0``, with
        ``u = k_p e + k_i int e + k_d e'`` and ``alpha_0 > 0`` (pump), ``beta_0 = -b_0 < 0``,
        ``varphi_0 = -p_0 <= 0``.  A Hurwitz polynomial needs ``p(0) > 0``.

    Notes
    -----
    References and ``x_e`` are zero; ``F_e = K_e x_load + B_e xdot_load`` (the sensor force).
    """
    a0, b0, p0, kp, ki, kd = sp.symbols("alpha_0 b_0 p_0 k_p k_i k_d", positive=True)
    from .paper_eqs import Fdot_e, Fdot_r, xdot_r
    xs = sp.symbols("q1:6", real=True)
    xi = sp.Symbol("xi", real=True)
    sub = {S.x_load: xs[0], S.x_cyl: xs[1], S.xdot_load: xs[2], S.xdot_cyl: xs[3],
           S.F_e: S.K_e * xs[0] + S.B_e * xs[2], S.x_r: 0, xdot_r: 0, S.F_r: 0, Fdot_r: 0}
    e = sp.sympify(error).subs(sub)
    f_mech = [xs[2], xs[3],
              (-S.B_e * xs[2] - (S.K_s + S.K_e) * xs[0] + S.K_s * xs[1]) / S.m_load,
              (-S.B_cyl * xs[3] - S.K_s * (xs[1] - xs[0]) + xs[4]) / S.m_cyl]
    # the error rate as printed, with Fdot_e along the plant (needs xdot_load')
    rate_sub = dict(sub)
    rate_sub[Fdot_e] = S.K_e * xs[2] + S.B_e * f_mech[2]
    ed = sp.sympify(error_rate).subs(rate_sub)
    u = kp * e + ki * xi + kd * ed
    f = f_mech + [a0 * u - b0 * xs[3] - p0 * xs[4], e]
    X = list(xs) + [xi]
    A = sp.Matrix(6, 6, lambda i, j: sp.diff(f[i], X[j]))
    return sp.factor(sp.expand((-A).det()))


# ============================================================================ impedance loop


@dataclass(frozen=True)
class ImpedanceLoop:
    """The ideal force loop (x_cyl = x_c, Proposition 1) of eqs. (25)-(34), derived.

    Attributes
    ----------
    Z_e, Z_t : sympy.Expr
        Environment+load impedance ``m_load s^2 + B_e s + K_e`` and target impedance (26), N/m.
    X_load : sympy.Expr
        Laplace transform of the load position from the load dynamics (1)/(30).
    F_s : sympy.Expr
        Spring force ``K_s (X_c - X_load)`` in terms of ``X_c`` and ``X_e`` (the derived (31)).
    E : sympy.Expr
        Force error (25) with ``X_c = X_r + E/Z_t`` ((26), (27)) solved for ``E`` (the derived (33)).
    e_ss : sympy.Expr
        ``E`` at ``s = 0`` for constant ``F_r``, ``x_r``, ``x_e`` (final value theorem; the derived (34)).
    e_ss_under_28 : sympy.Expr
        ``e_ss`` with ``x_r = x_e + F_r/K_es`` (28) and ``K_es`` from (29), simplified.
    char_poly : sympy.Expr
        Denominator of ``E``: ``Z_t Z_e + K_s (Z_t + Z_e)``.
    """

    Z_e: sp.Expr
    Z_t: sp.Expr
    X_load: sp.Expr
    F_s: sp.Expr
    E: sp.Expr
    e_ss: sp.Expr
    e_ss_under_28: sp.Expr
    char_poly: sp.Expr


@lru_cache(maxsize=1)
def derive_impedance_loop() -> ImpedanceLoop:
    """Derive F_s(s), E(s), e_ss and the characteristic polynomial of the ideal loop.

    Notes
    -----
    Load dynamics (1) with the environment at ``x_e`` (as in (30)), zero initial conditions:
    ``m_load s^2 X_l + B_e s X_l + K_e (X_l - X_e) = K_s (X_c - X_l)``.  The spring force is
    ``F_s = K_s (X_c - X_l)`` ((30) with ``x_m`` read as ``x_cyl = x_c``).  Eqs. (25)-(27) give
    ``E = F_r - F_s`` with ``X_c = X_r + E / Z_t``.
    """
    s = S.s
    Z_e = S.m_load * s**2 + S.B_e * s + S.K_e
    Z_t = S.M_t * s**2 + S.B_t * s + S.K_t
    Xl = sp.Symbol("X_l")
    load = sp.Eq(S.m_load * s**2 * Xl + S.B_e * s * Xl + S.K_e * (Xl - S.X_e), S.K_s * (S.X_c - Xl))
    X_load = sp.solve(load, Xl)[0]
    F_s_raw = sp.expand(S.K_s * (S.X_c - X_load))
    F_s = (sp.factor(sp.cancel(F_s_raw.coeff(S.X_c))) * S.X_c
           + sp.factor(sp.cancel(F_s_raw.coeff(S.X_e))) * S.X_e)
    Ev = sp.Symbol("E_v")
    eq = sp.Eq(Ev, S.F_r - F_s.subs(S.X_c, S.X_r + Ev / Z_t))
    E = sp.solve(eq, Ev)[0]
    num, den = sp.fraction(sp.cancel(sp.together(E)))
    char_poly = sp.expand(Z_t * Z_e + S.K_s * (Z_t + Z_e))
    # den must be proportional to the characteristic polynomial (checked in the ledger)
    e_ss = sp.factor(sp.cancel(E.subs(s, 0)))
    K_es_29 = S.K_e * S.K_s / (S.K_e + S.K_s)
    e_ss_28 = sp.simplify(e_ss.subs(S.X_r, S.X_e + S.F_r / K_es_29))
    return ImpedanceLoop(Z_e=Z_e, Z_t=Z_t, X_load=X_load, F_s=F_s, E=sp.factor(E), e_ss=e_ss,
                         e_ss_under_28=e_ss_28, char_poly=char_poly)


@lru_cache(maxsize=1)
def ideal_loop_polynomial() -> sp.Poly:
    """Characteristic polynomial ``Z_t Z_e + K_s (Z_t + Z_e)`` of the ideal loop, in ``s``.

    Returns
    -------
    sympy.Poly
        Quartic in ``s`` with coefficients in ``K_e, B_e, M_t, B_t, K_t, K_s, m_load``.
    """
    return sp.Poly(derive_impedance_loop().char_poly, S.s)


@lru_cache(maxsize=1)
def routh_hurwitz_conditions() -> dict[str, sp.Expr]:
    """Hurwitz conditions of the quartic ideal-loop polynomial, each ``> 0`` for stability.

    Returns
    -------
    dict
        ``a4 .. a0`` (coefficients, highest power first), ``hurwitz_2 = a3 a2 - a4 a1`` and
        ``hurwitz_3 = a1 hurwitz_2 - a3^2 a0``.  For a quartic with ``a4 > 0`` the polynomial is
        Hurwitz iff all of these are positive (Liénard–Chipart: the coefficients, ``Delta_2``
        is implied, ``Delta_3``); ``Delta_4 = a0 Delta_3``.
    """
    a4, a3, a2, a1, a0 = ideal_loop_polynomial().all_coeffs()
    d2 = sp.expand(a3 * a2 - a4 * a1)
    d3 = sp.expand(a1 * d2 - a3**2 * a0)
    return {"a4": a4, "a3": a3, "a2": a2, "a1": a1, "a0": a0, "hurwitz_2": d2, "hurwitz_3": d3}


def has_positive_coefficients(expr: sp.Expr) -> bool:
    """True when the expanded polynomial has only positive numeric coefficients.

    A polynomial in positive symbols with positive coefficients is positive for every
    positive value of the symbols (used for the Routh-Hurwitz certificates).
    """
    p = sp.Poly(sp.expand(expr), *sorted(expr.free_symbols, key=str))
    return all(c > 0 for c in p.coeffs())


@lru_cache(maxsize=1)
def hurwitz_delta3_certificate() -> tuple[sp.Expr, sp.Expr, bool]:
    """Positivity certificate of ``hurwitz_3`` for all positive parameters.

    ``hurwitz_3 = B_e B_t ((K_e + K_s) M_t - (K_t + K_s) m_load)^2 + R`` where ``R`` has only
    positive coefficients (hand derivation; this function re-checks it by expansion).

    Returns
    -------
    square, remainder, ok
        ``ok`` is True when ``remainder`` expands to a polynomial with positive coefficients
        only, i.e. ``hurwitz_3 > 0`` whenever all parameters are positive.
    """
    d3 = routh_hurwitz_conditions()["hurwitz_3"]
    square = S.B_e * S.B_t * ((S.K_e + S.K_s) * S.M_t - (S.K_t + S.K_s) * S.m_load) ** 2
    rem = sp.expand(d3 - square)
    return square, rem, has_positive_coefficients(rem)


_LOOP_ARGS = (S.K_e, S.B_e, S.M_t, S.B_t, S.K_t, S.K_s, S.m_load)


@lru_cache(maxsize=1)
def _routh_numeric_fn():
    cond = routh_hurwitz_conditions()
    names = list(cond)
    fn = sp.lambdify(_LOOP_ARGS, [cond[n] for n in names], modules="math")
    return names, fn


def _check_loop_args(values: dict[str, float]) -> None:
    for name, v in values.items():
        try:
            fv = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a real number; got {v!r}") from None
        if fv != fv or fv in (float("inf"), float("-inf")):
            raise ValueError(f"{name} must be finite; got {v!r}")


def routh_conditions_numeric(K_e: float, B_e: float, M_t: float, B_t: float, K_t: float,
                             K_s: float, m_load: float) -> dict[str, float]:
    """Hurwitz conditions of the ideal impedance loop at numeric parameters.

    Parameters
    ----------
    K_e : float
        Environment stiffness, N/m.
    B_e : float
        Environment damping, N s/m.
    M_t, B_t, K_t : float
        Target impedance (26), kg, N s/m, N/m.
    K_s : float
        Series spring stiffness, N/m.
    m_load : float
        Load mass, kg.

    Returns
    -------
    dict of str to float
        ``a4 .. a0``, ``hurwitz_2``, ``hurwitz_3``; the loop is asymptotically stable iff
        every value is ``> 0``.

    Notes
    -----
    Characteristic polynomial ``Z_t Z_e + K_s (Z_t + Z_e)`` of eq. (33); see
    :func:`routh_hurwitz_conditions`.

    Examples
    --------
    >>> c = routh_conditions_numeric(1e4, 200, 10, 100, 250, 1e4, 100)
    >>> all(v > 0 for v in c.values())
    True
    """
    _check_loop_args(dict(K_e=K_e, B_e=B_e, M_t=M_t, B_t=B_t, K_t=K_t, K_s=K_s, m_load=m_load))
    names, fn = _routh_numeric_fn()
    vals = fn(float(K_e), float(B_e), float(M_t), float(B_t), float(K_t), float(K_s),
              float(m_load))
    return {n: float(v) for n, v in zip(names, vals)}


@lru_cache(maxsize=1)
def _poly_numeric_fn():
    coeffs = ideal_loop_polynomial().all_coeffs()
    return sp.lambdify(_LOOP_ARGS, coeffs, modules="math")


def ideal_loop_char_poly_coeffs(K_e: float, B_e: float, M_t: float, B_t: float, K_t: float,
                                K_s: float, m_load: float) -> list[float]:
    """Coefficients (highest power first) of ``Z_t Z_e + K_s (Z_t + Z_e)`` at numeric values.

    Parameters are as in :func:`routh_conditions_numeric` (SI units).

    Examples
    --------
    >>> ideal_loop_char_poly_coeffs(1e4, 200, 10, 100, 250, 1e4, 100)[0]
    1000.0
    """
    _check_loop_args(dict(K_e=K_e, B_e=B_e, M_t=M_t, B_t=B_t, K_t=K_t, K_s=K_s, m_load=m_load))
    fn = _poly_numeric_fn()
    return [float(c) for c in fn(float(K_e), float(B_e), float(M_t), float(B_t), float(K_t),
                                 float(K_s), float(m_load))]
