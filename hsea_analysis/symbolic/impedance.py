"""The ideal impedance loop (25)-(34), derived, with its Routh-Hurwitz conditions and numeric forms."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp

from . import symbols as S

__all__ = [
    "ImpedanceLoop",
    "derive_impedance_loop",
    "has_positive_coefficients",
    "hurwitz_delta3_certificate",
    "ideal_loop_char_poly_coeffs",
    "ideal_loop_polynomial",
    "routh_conditions_numeric",
    "routh_hurwitz_conditions",
]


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
