"""Sign of the PID loops (37), (38): the constant coefficient of the linearised closed loop."""

from __future__ import annotations

from functools import lru_cache

import sympy as sp

from . import symbols as S

__all__ = [
    "pid_loop_constant_coefficient",
]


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
