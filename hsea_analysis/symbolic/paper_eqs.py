"""The paper's printed equations as sympy expressions, transcribed exactly (typos included).

This is the only module where the text of Nie et al. enters the code.  Each
module-level name starts with ``eq<N>_`` (its equation number); unnumbered
relations printed next to an equation carry that equation's number and say so.
Nothing here is corrected: undefined symbols (``B_load`` in (8), ``x_v`` in (12),
``x_m`` in (30), ``k_e`` and ``K_s(s)`` in (31)) are kept as printed, and the
ledger compares these expressions with :mod:`hsea_analysis.symbolic`.

The ledger reads these attributes at call time, so a test may monkeypatch one
(flip a sign, swap a term) and see the verdict change.
"""

from __future__ import annotations

import sympy as sp

from .symbols import (
    A1, A2, B_cyl, B_e, B_e_hat, B_t, D_p, E, F_1, F_e, F_e_hat, F_r, F_s, Fdot_1, K_e, K_e_hat,
    K_es, K_s, K_t, L_p, M_t, P1, P2, V0, V1, V2, V_A0, V_B0, X_c, X_e, X_p, X_r, alpha, beta,
    beta_e, d1, eps3, gamma, k1, k2, k3, k3s2, k_e, lam, m_cyl, m_load, s, t, varphi, w_p, x1,
    x2, x3, x4, x5, x_c, x_cyl, x_e, x_lim1, x_lim2, x_load, x_m, x_p, x_r, x_v, xc_derivs,
    xddot_cyl, xddot_load, xdot_cyl, xdot_load, z1, z2, z3,
)

__all__ = ["catalogue", "B_load", "x_4eq", "xdot_4eq", "x_5eq", "xdot_5eq", "Gamma", "K_s_of_s"]

# Symbols that exist only in the paper's notation
B_load = sp.Symbol("B_load", positive=True)           # (8): never defined; (1) has B_e there
x_4eq, xdot_4eq = sp.symbols("x_4eq xdot_4eq", real=True)   # (9), (10)
x_5eq, xdot_5eq = sp.symbols("x_5eq xdot_5eq", real=True)   # (11), (12)
K_s_of_s = sp.Function("K_s")(s)                       # (31), (32): printed "K_s(s)"
Gamma = sp.diag(sp.Symbol("Gamma_K", positive=True), sp.Symbol("Gamma_B", positive=True))
xdot_c = xc_derivs[1]
xdot_r = sp.Symbol("xdot_r", real=True)
Fdot_e, Fdot_r = sp.symbols("Fdot_e Fdot_r", real=True)
V3 = sp.Symbol("V_3", nonnegative=True)

# ---------------------------------------------------------------- (1) mechanics
eq1_cyl = sp.Eq(m_cyl * xddot_cyl + B_cyl * xdot_cyl + K_s * (x_cyl - x_load) - F_1, 0)
eq1_load = sp.Eq(m_load * xddot_load + B_e * xdot_load + (K_s + K_e) * x_load - K_s * x_cyl, 0)

# ---------------------------------------------------------------- (2)-(5) hydraulics
eq2_force = sp.Eq(F_1, P1 * A1 - P2 * A2)
eq2_rate = sp.Eq(Fdot_1, alpha * w_p + beta * xdot_cyl + varphi * F_1 + gamma)
#: printed argument lists: alpha(x_cyl, t), beta(x_cyl, t), varphi(x_cyl, t), gamma(x_cyl, xdot_cyl)
eq2_gamma_arguments = (x_cyl, xdot_cyl)
eq3_alpha = (V1 / A1 + V2 / A2) * beta_e * D_p
eq4_beta = (A1**2 / V1 + A2**2 / V2) * beta_e
eq5_varphi = (1 / V1 + 1 / V2) * L_p * beta_e
#: the chamber volumes, printed after (5)
eq5_V1 = V_A0 + A1 * x_cyl
eq5_V2 = V_B0 - A2 * x_cyl

# ---------------------------------------------------------------- (6), (7) limits
eq6_x_cyl_range = (-x_lim1, x_lim1)
eq6_x_load_range = (-x_lim2, x_lim2)
eq7_V_Amin = V_A0 - A1 * x_lim1
eq7_V_Amax = V_A0 + A1 * x_lim1
eq7_V_Bmin = V_B0 - A2 * x_lim1
eq7_V_Bmax = V_B0 + A2 * x_lim2

# ---------------------------------------------------------------- (8) state equations
eq8_rhs = (
    x3,
    x4,
    (-B_load * x3 - (K_s + K_e) * x1 + K_s * x2) / m_load,
    (-B_cyl * x4 - K_s * (x2 - x1) + x5) / m_cyl,
    alpha * w_p + beta * x4 + varphi * x5 + d1,
)

# ---------------------------------------------------------------- (9)-(13) backstepping
eq9_z1 = x2 - x_c                      # printed before (9)
eq9_x4eq = xdot_c - k1 * z1
eq9_z2 = x4 - x_4eq
eq10_z2dot = (-B_cyl * x4 - K_s * (x2 - x1) + x5) / m_cyl - xdot_4eq
eq11_x5eqa = m_cyl * ((B_cyl * x4) + K_s * (x2 - x1)) + xdot_4eq
eq11_x5eqs1 = -k2 * z2
eq12_z3dot = alpha * w_p + beta * x_v + varphi * x5 + d1 - xdot_5eq
eq13_w_a = -beta * x4 - varphi * x5 + xdot_5eq
eq13_w_s1 = -k3 * z3
eq13_w_s2 = -k3s2 * z3
eq13_w_p_numerator = sp.Symbol("w_a") + sp.Symbol("w_s1") + sp.Symbol("w_s2")
eq13_w_p_denominator = alpha

# ---------------------------------------------------------------- (14)-(17) robust conditions
eq14_i = sp.LessThan(z3 * (k3s2 - d1), eps3)
eq14_ii = sp.LessThan(z3 * k3s2, 0)
eq15_V3 = z1**2 / 2 + z2**2 / 2 + z3**2 / 2
eq16_line1 = -k1 * z1**2 - k2 * z2**2 - k3 * z3**2 + z3 * (k3s2 - d1)
eq16_line2 = -k1 * z1**2 - k2 * z2**2 - k3 * z3**2 + eps3
eq16_line3 = -2 * lam * V3 + eps3
#: printed after (17)
eq17_lambda = sp.Min(k1, k2, k3)
eq17_bound = sp.exp(-2 * lam * t) * V0 + eps3 / (2 * lam) * (1 - sp.exp(-2 * lam * t))

# ---------------------------------------------------------------- (18)-(24) adaptation
eq18_x_r = F_r / K_es + x_e
eq19_F_e_hat = K_e_hat * (x_load - x_e) + B_e_hat * (xdot_load)
eq20_lhs = F_e_hat - F_e
eq20_rhs = (K_e_hat - K_e) * (x_load - x_e) + (B_e_hat - B_e) * (xdot_load)
eq21_phi = sp.Matrix([x_load - x_e, xdot_load])
eq21_theta_tilde = sp.Matrix([K_e_hat - K_e, B_e_hat - B_e])
eq21_F_e_tilde = (eq21_phi.T * eq21_theta_tilde)[0, 0]
#: (22): theta_tilde_dot = -Gamma^{-1} phi F_e_tilde
eq22_theta_tilde_dot = -Gamma.inv() * eq21_phi * eq21_F_e_tilde
eq23_V = (eq21_theta_tilde.T * Gamma * eq21_theta_tilde)[0, 0]
eq24_middle = 2 * (eq21_theta_tilde.T * Gamma * eq22_theta_tilde_dot)[0, 0]
eq24_rhs = -2 * (eq21_theta_tilde.T * eq21_phi * eq21_phi.T * eq21_theta_tilde)[0, 0]
#: the printed relation "< 0"
eq24_relation = sp.StrictLessThan(eq24_rhs, 0)
#: Proposition 2: "If F_e satisfies the persistent exciting (PE) condition ..."
prop2_pe_signal = sp.Matrix([F_e])

# ---------------------------------------------------------------- (25)-(34) impedance loop
eq25_E = F_r - F_s
#: printed before (26)
eq26_Z_t = M_t * s**2 + B_t * s + K_t
eq26_x_p = E / eq26_Z_t
eq27_x_c = x_r + x_p
eq28_x_r = x_e + F_r / K_es
eq29_K_es = K_e * K_s / (K_e + K_s)
eq30_F_s = K_s * (x_m - x_load)
eq30_F_e = K_e * (x_load - x_e)
eq30_balance = sp.Eq(F_s - F_e, m_load * xddot_load + B_e * xdot_load)
#: printed after (31): "Z_e = m_load s^2 + B_e s + k_e"
eq31_Z_e = m_load * s**2 + B_e * s + k_e
_Ze = sp.Symbol("Z_e")
_Zt = sp.Symbol("Z_t")
#: (31)-(33) are written with the placeholders Z_e, Z_t; substitute eq31_Z_e, eq26_Z_t
eq31_F_s = _Ze * K_s_of_s / (_Ze + K_s) * X_c + K_s * K_e / (_Ze + K_s) * X_e
eq32_E = F_r - _Ze * K_s_of_s / (_Ze + K_s) * (X_r + X_p) - K_s * K_e / (_Ze + K_s) * X_e
eq33_E = (_Zt * (_Ze + K_s) / (_Zt * _Ze + K_s * (_Zt + _Ze))
          * (F_r - _Ze * K_s / (_Ze + K_s) * X_r - K_s * K_e / (_Ze + K_s) * X_e))
eq34_e_ss = K_t / (K_t + K_es) * (F_r - K_es * x_r - K_es * x_e)
Z_e_placeholder, Z_t_placeholder = _Ze, _Zt

# ---------------------------------------------------------------- (35)-(39) simulation set-up
eq35_Z_t = 10 * s**2 + 100 * s + 250
eq36_gains = {"k1": 100, "k2": 50_000, "k3": 600, "eps3": sp.Rational(1, 1000)}
eq36_k3s2 = -1 / (4 * eps3)
#: (37): u = k_p2 e + k_i2 int e + k_d2 edot with the printed error e
eq37_error = x_cyl - x_r
eq37_error_rate = xdot_cyl - xdot_r
eq38_error = F_e - F_r
eq38_error_rate = Fdot_e - Fdot_r
eq39_d1 = (100 + 1000 * sp.exp(-sp.Rational(1, 10) * (t - 1))) * sp.sin(t)


def catalogue() -> dict[int, list[str]]:
    """Equation number -> names of the transcriptions of that equation (read at call time).

    Examples
    --------
    >>> catalogue()[3]
    ['eq3_alpha']
    """
    out: dict[int, list[str]] = {}
    for name in sorted(globals()):
        if name.startswith("eq") and "_" in name:
            head = name.split("_", 1)[0][2:]
            if head.isdigit():
                out.setdefault(int(head), []).append(name)
    return dict(sorted(out.items()))
