"""The sympy symbols shared by the paper transcriptions and the derivations.

Every physical constant is a positive real symbol (so that sympy may simplify
square roots and signs); states, errors, references and time derivatives are
real symbols.  Time derivatives are separate symbols (``x_c``, ``xdot_c``,
``xddot_c``, ...) and :func:`hsea_analysis.symbolic.ddt` differentiates along
a vector field, which keeps the backstepping algebra polynomial and fast.

Only :mod:`hsea_analysis.symbolic` (with :mod:`~hsea_analysis.symbolic.paper_eqs` and
:mod:`~hsea_analysis.symbolic.units`) and :mod:`hsea_analysis.ledger` (with
:mod:`~hsea_analysis.ledger.proofs`) import this module; numeric code never does.
"""

from __future__ import annotations

import sympy as sp

__all__ = [
    "t", "s",
    # plant constants
    "m_cyl", "m_load", "B_cyl", "K_s", "K_e", "B_e", "x_e", "A1", "A2", "V_A0", "V_B0",
    "L_p", "D_p", "beta_e", "x_lim1", "x_lim2",
    # hydraulic states
    "P1", "P2", "Pdot1", "Pdot2", "V1", "V2", "w_p",
    # mechanical states (eq. (8) layout)
    "x1", "x2", "x3", "x4", "x5", "x_load", "x_cyl", "xdot_load", "xdot_cyl", "xddot_load",
    "xddot_cyl", "F_1", "Fdot_1", "d1", "gamma",
    # coefficient placeholders of (2)
    "alpha", "beta", "varphi",
    # backstepping
    "z1", "z2", "z3", "k1", "k2", "k3", "k3s2", "eps3", "w_s2", "lam", "h_d",
    "x_c", "xc_derivs", "x_v",
    # adaptation
    "K_e_hat", "B_e_hat", "Gamma_K", "Gamma_B", "F_e", "F_e_hat",
    # impedance loop
    "M_t", "B_t", "K_t", "K_es", "F_r", "F_s", "E", "x_r", "x_p", "x_m", "k_e", "V0",
    "X_c", "X_r", "X_e", "X_p", "X_load",
    "CONSTANTS",
]

t = sp.Symbol("t", nonnegative=True)
s = sp.Symbol("s")

_pos = dict(positive=True)
m_cyl, m_load, B_cyl, K_s, K_e, B_e = sp.symbols("m_cyl m_load B_cyl K_s K_e B_e", **_pos)
A1, A2, V_A0, V_B0, L_p, D_p, beta_e = sp.symbols("A_1 A_2 V_A0 V_B0 L_p D_p beta_e", **_pos)
x_lim1, x_lim2 = sp.symbols("x_lim1 x_lim2", **_pos)
x_e = sp.Symbol("x_e", real=True)

P1, P2, Pdot1, Pdot2 = sp.symbols("P_1 P_2 Pdot_1 Pdot_2", real=True)
V1, V2 = sp.symbols("V_1 V_2", **_pos)
w_p = sp.Symbol("w_p", real=True)

x1, x2, x3, x4, x5 = sp.symbols("x_1 x_2 x_3 x_4 x_5", real=True)
x_load, x_cyl, xdot_load, xdot_cyl = sp.symbols("x_load x_cyl xdot_load xdot_cyl", real=True)
xddot_load, xddot_cyl = sp.symbols("xddot_load xddot_cyl", real=True)
F_1, Fdot_1, d1, gamma = sp.symbols("F_1 Fdot_1 d_1 gamma", real=True)
alpha, beta, varphi = sp.symbols("alpha beta varphi", real=True)

z1, z2, z3 = sp.symbols("z_1 z_2 z_3", real=True)
k1, k2, k3, eps3, lam, h_d = sp.symbols("k_1 k_2 k_3 epsilon_3 lambda h", **_pos)
k3s2 = sp.Symbol("k_3s2", real=True)
w_s2 = sp.Symbol("w_s2", real=True)
x_v = sp.Symbol("x_v", real=True)  # appears only in the printed (12)
x_c = sp.Symbol("x_c", real=True)
#: x_c and its first four time derivatives
xc_derivs = (x_c,) + tuple(sp.symbols("xdot_c xddot_c xdddot_c xddddot_c", real=True))

K_e_hat, B_e_hat = sp.symbols("Khat_e Bhat_e", real=True)
Gamma_K, Gamma_B = sp.symbols("Gamma_K Gamma_B", **_pos)
F_e, F_e_hat = sp.symbols("F_e Fhat_e", real=True)

M_t, B_t, K_t, K_es = sp.symbols("M_t B_t K_t K_es", **_pos)
F_r, F_s, E, x_r, x_p, x_m = sp.symbols("F_r F_s E x_r x_p x_m", real=True)
k_e = sp.Symbol("k_e", positive=True)  # lower-case, appears only in the printed Z_e of (31)
V0 = sp.Symbol("V_3(0)", nonnegative=True)
X_c, X_r, X_e, X_p, X_load = sp.symbols("X_c X_r X_e X_p X_load")

#: Positive physical constants (for "holds for all positive parameters" statements).
CONSTANTS = (m_cyl, m_load, B_cyl, K_s, K_e, B_e, A1, A2, V_A0, V_B0, L_p, D_p, beta_e,
             M_t, B_t, K_t)
