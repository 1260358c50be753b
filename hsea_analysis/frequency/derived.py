"""The derived formulas of the frequency checks, printed by sympy.latex from the symbolic loop.

Each function derives its expression from :func:`hsea_analysis.symbolic.derive_impedance_loop`
(the ideal inner loop x_cyl = x_c with the impedance filter (26)), so the formula a check
prints is the one computed, never typed by hand.
"""

from __future__ import annotations

import sympy as sp

from .. import symbolic as sy
from ..symbolic import paper_eqs as pe
from ..symbolic import symbols as S

__all__ = ["char_poly_latex", "dc_error", "dc_error_latex", "loop_gain", "loop_gain_latex",
           "port_impedance", "port_impedance_latex"]


def dc_error() -> tuple[sp.Expr, sp.Expr]:
    """``E/F_r`` at ``s = 0`` of the derived (33) with the feedforward ``x_r = F_r/K_es``
    (28, x_e = 0) for a symbolic ``K_es``, and the same with the true ``K_es`` (29)."""
    L = sy.derive_impedance_loop()
    e0 = sp.factor(sp.cancel((L.E.subs({S.X_r: S.F_r / S.K_es, S.X_e: 0}) / S.F_r)
                             .subs(S.s, 0)))
    return e0, sp.simplify(e0.subs(S.K_es, pe.eq29_K_es))


def dc_error_latex() -> str:
    """LaTeX of :func:`dc_error`: ``E/F_r(0) = <K_es symbolic> = <with (29)>``."""
    e0, true = dc_error()
    return r"\frac{E}{F_r}(0) = " + sp.latex(e0) + " = " + sp.latex(true)


def loop_gain() -> sp.Expr:
    """The loop gain of the ideal loop, ``K_s Z_e / (Z_t (Z_e + K_s))``, from the derived
    ``Z_t`` (26) and ``Z_e``."""
    L = sy.derive_impedance_loop()
    return S.K_s * L.Z_e / (L.Z_t * (L.Z_e + S.K_s))


def loop_gain_latex() -> str:
    """LaTeX of :func:`loop_gain`, ``L(s) = ...``."""
    return "L(s) = " + sp.latex(loop_gain())


def char_poly_latex() -> str:
    """LaTeX of the derived characteristic polynomial of the ideal loop, said Hurwitz."""
    return sp.latex(sy.ideal_loop_polynomial().as_expr()) + r"\ \text{Hurwitz}"


def port_impedance() -> tuple[sp.Expr, sp.Expr]:
    """The port impedance of the ideal loop, ``Z(s) = m_load s + K_s Z_t / (s (Z_t + K_s))``,
    and its real part on ``s = j omega``."""
    L = sy.derive_impedance_loop()
    w = sp.Symbol("omega", positive=True)
    Z = S.m_load * S.s + S.K_s * L.Z_t / (S.s * (L.Z_t + S.K_s))
    return Z, sp.factor(sp.simplify(sp.re(sp.expand_complex(Z.subs(S.s, sp.I * w)))))


def port_impedance_latex() -> str:
    """LaTeX of :func:`port_impedance`: ``Z(s) = ...,\\ Re Z(j omega) = ...``."""
    Z, re = port_impedance()
    return "Z(s) = " + sp.latex(Z) + r",\quad \mathrm{Re}\,Z(j\omega) = " + sp.latex(re)
