"""What every ledger check shares: the registry, the residual tests and the parameter values."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import sympy as sp

from ..params import Params
from ..symbolic import paper_eqs as pe
from ..symbolic import symbols as S

__all__ = ["_REGISTRY", "_check", "_consequence", "_res", "_sup_d1", "_tex", "_values",
           "_volumes_at", "_zero"]

_Registry = list[tuple[str, tuple[int, ...], str, str, Callable]]
_REGISTRY: _Registry = []


def _check(id: str, equations, claim: str, section: str = "symbolic"):
    def deco(fn):
        _REGISTRY.append((id, tuple(equations), claim, section, fn))
        return fn
    return deco


def _tex(e) -> str:
    r"""LaTeX in the subset matplotlib mathtext renders (no environments).

    A column vector prints as ``\left(a, b\right)^T``, a matrix as ``\left[a, b; c, d\right]``.
    """
    if isinstance(e, sp.MatrixBase):
        if e.shape[1] == 1:
            return r"\left(" + ", ".join(sp.latex(x) for x in e) + r"\right)^T"
        rows = [", ".join(sp.latex(x) for x in e.row(i)) for i in range(e.shape[0])]
        return r"\left[" + "; ".join(rows) + r"\right]"
    return sp.latex(e)


def _zero(e) -> bool:
    """Exact zero test of a residual (cancel, then simplify if needed)."""
    e = sp.sympify(e)
    if isinstance(e, sp.MatrixBase):
        return all(_zero(x) for x in e)
    r = sp.cancel(sp.together(sp.expand(e)))
    if r == 0:
        return True
    return sp.simplify(r) == 0


def _res(e) -> sp.Expr:
    """Canonical residual: cancelled to one fraction, then factored."""
    return sp.factor(sp.cancel(e))


def _values(params: Params) -> dict[sp.Symbol, float]:
    """Symbol -> numeric value from the parameter file (plant's beta_e)."""
    pl, env, imp, drc = params.plant, params.environment, params.impedance, params.drc
    return {
        S.m_cyl: pl.m_cyl, S.m_load: pl.m_load, S.B_cyl: pl.B_cyl, S.K_s: pl.K_s,
        S.A1: pl.A1, S.A2: pl.A2, S.V_A0: pl.V_A0, S.V_B0: pl.V_B0, S.L_p: pl.L_p,
        S.D_p: pl.D_p, S.beta_e: pl.beta_e, S.x_lim1: pl.x_lim1, S.x_lim2: pl.x_lim2,
        S.K_e: env.K_e, S.B_e: env.B_e, S.x_e: env.x_e, S.M_t: imp.M_t, S.B_t: imp.B_t,
        S.K_t: imp.K_t, S.k1: drc.k1, S.k2: drc.k2, S.k3: drc.k3, S.k3s2: drc.k3s2,
        S.eps3: drc.eps3, S.Gamma_K: 1.0 / params.adaptation.gain_K,
        S.Gamma_B: 1.0 / params.adaptation.gain_B,
    }


def _volumes_at(x, params):
    v = _values(params)
    return (float(pe.eq5_V1.subs(S.x_cyl, x).subs(v)), float(pe.eq5_V2.subs(S.x_cyl, x).subs(v)))


def _sup_d1(params: Params) -> float:
    """sup_t |d1(t)| of (39) with the file's coefficients over [0, max(t_final, 50/c)] (dense grid)."""
    d = params.disturbance
    T = max(params.run.t_final, 50.0 / d.c if d.c > 0 else params.run.t_final)
    tt = np.linspace(0.0, T, 400_001)
    return float(np.max(np.abs((d.a + d.b * np.exp(-d.c * (tt - d.t0))) * np.sin(d.omega * tt))))


def _consequence(ok: bool, if_ok: str, if_not: str) -> str:
    """The consequence text that matches the verdict's own boolean ``ok``."""
    return if_ok if ok else if_not
