"""Chamber continuity to the force dynamics (2)-(5), and the state equations (1), (8), derived."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp

from . import symbols as S

__all__ = [
    "Hydraulics",
    "derive_hydraulics",
    "derive_state_equations",
    "gamma_remainder",
    "newton_balances",
]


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
