"""The backstepping design (9)-(17) along the derived plant: error dynamics, V3' and the gains."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp

from . import symbols as S
from .hydraulics import derive_state_equations

__all__ = [
    "Backstepping",
    "arc_gain_requirement",
    "bulk_modulus_mismatch",
    "comparison_bound_residual",
    "corrected_laws",
    "cross_term_cancelling_gains",
    "ddt",
    "derive_backstepping",
    "minimal_laws",
    "plant_field",
]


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
