"""Tests of hsea_analysis.symbolic against hand derivations and numeric evaluation."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings, strategies as st

from hsea_analysis import symbolic as sy
from hsea_analysis.symbolic import symbols as S

pos = st.floats(min_value=1e-2, max_value=1e5, allow_nan=False, allow_infinity=False)


def test_F_s_matches_hand_derivation():
    L = sy.derive_impedance_loop()
    Ze = S.m_load * S.s**2 + S.B_e * S.s + S.K_e
    hand = Ze * S.K_s / (Ze + S.K_s) * S.X_c - S.K_s * S.K_e / (Ze + S.K_s) * S.X_e
    assert sp.simplify(L.F_s - hand) == 0


def test_e_ss_hand_and_zero_under_28():
    L = sy.derive_impedance_loop()
    K_es = S.K_e * S.K_s / (S.K_e + S.K_s)
    hand = S.K_t / (S.K_t + K_es) * (S.F_r - K_es * S.X_r + K_es * S.X_e)
    assert sp.simplify(L.e_ss - hand) == 0
    assert L.e_ss_under_28 == 0


def test_char_poly_coeffs_match_numpy_product():
    rng = np.random.default_rng(3)
    for _ in range(5):
        K_e, B_e, M_t, B_t, K_t, K_s, m = rng.uniform(0.5, 50, 7)
        Zt, Ze = np.array([M_t, B_t, K_t]), np.array([m, B_e, K_e])
        ref = np.polyadd(np.polymul(Zt, Ze), K_s * np.polyadd(Zt, Ze))
        got = sy.ideal_loop_char_poly_coeffs(K_e, B_e, M_t, B_t, K_t, K_s, m)
        np.testing.assert_allclose(got, ref, rtol=1e-12)


def test_routh_numeric_agrees_with_roots():
    # hurwitz_3 changes sign exactly when a root pair crosses the imaginary axis
    rng = np.random.default_rng(4)
    for _ in range(20):
        K_e, B_e, M_t, B_t, K_t, K_s, m = rng.uniform(0.1, 100, 7)
        B_t = -B_t if rng.uniform() < 0.5 else B_t  # negative damping: may be unstable
        c = sy.routh_conditions_numeric(K_e, B_e, M_t, B_t, K_t, K_s, m)
        roots = np.roots(sy.ideal_loop_char_poly_coeffs(K_e, B_e, M_t, B_t, K_t, K_s, m))
        assert all(v > 0 for v in c.values()) == bool(np.all(roots.real < 0))


def test_delta3_certificate():
    square, rem, ok = sy.hurwitz_delta3_certificate()
    assert ok
    d3 = sy.routh_hurwitz_conditions()["hurwitz_3"]
    assert sp.expand(square + rem - d3) == 0


@settings(max_examples=60, deadline=None)
@given(pos, pos, pos, pos, pos, pos, pos)
def test_ideal_loop_stable_for_all_positive_parameters(K_e, B_e, M_t, B_t, K_t, K_s, m):
    c = sy.routh_conditions_numeric(K_e, B_e, M_t, B_t, K_t, K_s, m)
    assert all(v > 0 for v in c.values()), c


def test_routh_numeric_rejects_bad_input():
    with pytest.raises(ValueError, match="K_e"):
        sy.routh_conditions_numeric("x", 1, 1, 1, 1, 1, 1)


# ----------------------------------------------------------------------------- hydraulics

from scipy.integrate import solve_ivp  # noqa: E402

from hsea_analysis.symbolic import paper_eqs as pe  # noqa: E402
from hsea_analysis.params import paper_params  # noqa: E402
from oracles import plant_python as plant  # noqa: E402


def _hyd_values():
    pl = paper_params().plant
    return dict(A1=pl.A1, A2=pl.A2, VA0=pl.V_A0, VB0=pl.V_B0, Lp=pl.L_p, Dp=pl.D_p, b=pl.beta_e)


def test_force_rate_matches_simulated_chamber_continuity():
    """Integrate the two chamber pressures (independent numpy code) and differentiate F_1."""
    v = _hyd_values()
    x = lambda t: 0.01 * np.sin(3 * t)          # noqa: E731  prescribed piston motion, m
    xd = lambda t: 0.03 * np.cos(3 * t)         # noqa: E731
    w = lambda t: 50 * np.sin(5 * t) + 20       # noqa: E731  pump speed, rad/s

    def f(t, P):
        V1 = v["VA0"] + v["A1"] * x(t)
        V2 = v["VB0"] - v["A2"] * x(t)
        q = v["Lp"] * (P[0] - P[1])
        return [v["b"] / V1 * (v["Dp"] * w(t) - v["A1"] * xd(t) - q),
                v["b"] / V2 * (-v["Dp"] * w(t) + v["A2"] * xd(t) + q)]

    tt = np.linspace(0, 1, 20001)
    sol = solve_ivp(f, (0, 1), [2e6, 1e6], t_eval=tt, rtol=1e-11, atol=1e-3, method="DOP853")
    P1, P2 = sol.y
    F1 = v["A1"] * P1 - v["A2"] * P2
    F1dot_fd = np.gradient(F1, tt)
    H = sy.derive_hydraulics()
    sub = {S.A1: v["A1"], S.A2: v["A2"], S.L_p: v["Lp"], S.D_p: v["Dp"], S.beta_e: v["b"]}
    expr = (H.alpha * S.w_p + H.beta * S.xdot_cyl + H.leakage).subs(sub)
    fn = sp.lambdify((S.V1, S.V2, S.w_p, S.xdot_cyl, S.P1, S.P2), expr, "numpy")
    V1 = v["VA0"] + v["A1"] * x(tt)
    V2 = v["VB0"] - v["A2"] * x(tt)
    got = fn(V1, V2, w(tt), xd(tt), P1, P2)
    inner = slice(10, -10)
    scale = np.max(np.abs(got))
    assert np.max(np.abs(got[inner] - F1dot_fd[inner])) < 1e-4 * scale


def test_coefficients_match_plant_module_and_hand_forms():
    H = sy.derive_hydraulics()
    p = paper_params()
    m = plant.plant_model(p)
    rng = np.random.default_rng(0)
    for x in rng.uniform(-p.plant.x_lim1, p.plant.x_lim1, 5):
        V1, V2 = plant.volumes(x, m)
        sub = {S.V1: V1, S.V2: V2, S.A1: m.A1, S.A2: m.A2, S.L_p: m.L_p, S.D_p: m.D_p,
               S.beta_e: m.beta_e}
        a, b, f = plant.hydraulic_coefficients(x, m)
        assert float(H.alpha.subs(sub)) == pytest.approx(a, rel=1e-12)
        assert float(H.beta.subs(sub)) == pytest.approx(b, rel=1e-12)
        assert float(H.varphi_equal_area.subs(sub)) == pytest.approx(f, rel=1e-12)
    # hand forms
    assert sp.simplify(H.alpha - S.beta_e * S.D_p * (S.A1 / S.V1 + S.A2 / S.V2)) == 0
    assert sp.simplify(H.beta + S.beta_e * (S.A1**2 / S.V1 + S.A2**2 / S.V2)) == 0


def test_gamma_remainder_hand_form():
    H = sy.derive_hydraulics()
    g = sy.gamma_remainder(H.alpha, H.beta, H.varphi_equal_area)
    P1 = (S.F_1 + S.A2 * S.P2) / S.A1
    hand = -S.beta_e * S.L_p * (S.A2 - S.A1) * (S.P2 / S.V1 + P1 / S.V2)
    assert sp.simplify(g - hand) == 0
    assert sp.simplify(g.subs(S.A2, S.A1)) == 0


def test_state_equations_match_plant_rhs():
    p = paper_params()
    m = plant.plant_model(p, d1_on=False)
    f = sy.derive_state_equations()
    rng = np.random.default_rng(1)
    for _ in range(5):
        x = rng.normal(size=5) * np.array([1e-2, 1e-2, 0.1, 0.1, 1e3])
        u = rng.normal() * 10
        ref = plant.rhs(0.0, x, u, m)
        alpha, beta, phi = plant.hydraulic_coefficients(x[1], m)
        sub = {S.x1: x[0], S.x2: x[1], S.x3: x[2], S.x4: x[3], S.x5: x[4], S.w_p: u,
               S.alpha: alpha, S.beta: beta, S.varphi: phi, S.d1: 0, S.m_cyl: m.m_cyl,
               S.m_load: m.m_load, S.B_cyl: m.B_cyl, S.B_e: m.B_e, S.K_e: m.K_e, S.K_s: m.K_s}
        got = [float(e.subs(sub)) for e in f]
        np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-12)


# ----------------------------------------------------------------------------- backstepping


def test_error_dynamics_hand_forms():
    x4, x5, ex = sy.minimal_laws()
    Bm = sy.derive_backstepping(x4, x5, ex)
    hand_m = (-S.k1 * S.z1 + S.z2, (-S.k2 * S.z2 + S.z3) / S.m_cyl,
              -(S.k3 + S.k3s2) * S.z3 + S.d1)
    for a, b in zip(Bm.zdot, hand_m):
        assert sp.simplify(a - b) == 0
    x4, x5, ex = sy.corrected_laws()
    Bc = sy.derive_backstepping(x4, x5, ex)
    hand_c = (-S.k1 * S.z1 + S.z2, -S.z1 + (-S.k2 * S.z2 + S.z3) / S.m_cyl,
              -S.z2 / S.m_cyl - (S.k3 + S.k3s2) * S.z3 + S.d1)
    for a, b in zip(Bc.zdot, hand_c):
        assert sp.simplify(a - b) == 0
    assert sp.simplify(Bc.V3dot - (-S.k1 * S.z1**2 - S.k2 / S.m_cyl * S.z2**2
                                   - (S.k3 + S.k3s2) * S.z3**2 + S.d1 * S.z3)) == 0


def test_corrected_law_numeric_directional_derivative():
    """z' from finite differences along the numeric closed-loop field equals the derived z'."""
    x4, x5, ex = sy.corrected_laws()
    B = sy.derive_backstepping(x4, x5, ex)
    rng = np.random.default_rng(7)
    consts = {S.m_cyl: 20.0, S.m_load: 100.0, S.B_cyl: 2000.0, S.B_e: 200.0, S.K_e: 1e4,
              S.K_s: 1e4, S.k1: 100.0, S.k2: 5e4, S.k3: 600.0, S.k3s2: 3.0, S.alpha: 4900.0,
              S.beta: -3.5e7, S.varphi: -160.0, S.d1: 37.0}
    X = (S.x1, S.x2, S.x3, S.x4, S.x5) + S.xc_derivs[:4]
    z1e = S.x2 - S.x_c
    z2e = S.x4 - x4.subs(S.z1, z1e)
    z3e = S.x5 - B.x5eq
    zfun = sp.lambdify(X, [e.subs(consts) for e in (z1e, z2e, z3e)], "math")
    wfun = sp.lambdify(X, B.w_p.subs(consts), "math")
    c = {str(k): float(v) for k, v in consts.items()}
    for _ in range(3):
        pt = rng.normal(size=9) * np.array([1e-3, 1e-3, 1e-2, 1e-2, 10, 1e-3, 1e-2, 0.1, 1.0])
        x1, x2, x3, x4v, x5v, xc, xcd, xcdd, xcddd = pt
        w = wfun(*pt)
        xdot = np.array([
            x3, x4v,
            (-c["B_e"] * x3 - (c["K_s"] + c["K_e"]) * x1 + c["K_s"] * x2) / c["m_load"],
            (-c["B_cyl"] * x4v - c["K_s"] * (x2 - x1) + x5v) / c["m_cyl"],
            c["alpha"] * w + c["beta"] * x4v + c["varphi"] * x5v + c["d_1"],
            xcd, xcdd, xcddd, 0.0])
        h = 1e-7
        zp = np.array(zfun(*(pt + h * xdot)))
        zm = np.array(zfun(*(pt - h * xdot)))
        fd = (zp - zm) / (2 * h)
        z = zfun(*pt)
        zsub = {S.z1: z[0], S.z2: z[1], S.z3: z[2]}
        want = [float(e.subs(consts).subs(zsub)) for e in B.zdot]
        np.testing.assert_allclose(fd, want, rtol=1e-5, atol=1e-6 * max(1, np.max(np.abs(want))))


def test_cross_term_gains():
    g = sy.cross_term_cancelling_gains()
    assert sp.simplify(g["c1"] - S.m_cyl) == 0
    assert sp.simplify(g["c3"] - 1 / S.m_cyl) == 0


def test_arc_gain_worst_case_numeric():
    r = sy.arc_gain_requirement()
    kappa, h = 7.0, 3.0
    zz = np.linspace(-5, 5, 200001)
    worst = np.max(zz * (-kappa * zz + h))
    assert float(r["worst"].subs({r["kappa"]: kappa, S.h_d: h})) == pytest.approx(worst, rel=1e-8)
    assert sp.simplify(r["kappa_min"] - S.h_d**2 / (4 * S.eps3)) == 0


def test_comparison_bound_solves_ode_numerically():
    lam, eps, V0 = 3.0, 0.2, 5.0
    sol = solve_ivp(lambda t, W: -2 * lam * W + eps, (0, 2), [V0], t_eval=[0.5, 1.0, 2.0],
                    rtol=1e-10, atol=1e-12)
    f = sp.lambdify(S.t, pe.eq17_bound.subs({S.lam: lam, S.eps3: eps, S.V0: V0}), "math")
    np.testing.assert_allclose(sol.y[0], [f(t) for t in (0.5, 1.0, 2.0)], rtol=1e-8)
    assert sy.comparison_bound_residual(pe.eq17_bound) == (0, 0)
    assert sy.comparison_bound_residual(-pe.eq17_bound) != (0, 0)


# ----------------------------------------------------------------------------- adaptation


def test_adaptation_Vdot_hand_and_numeric():
    A = sy.derive_adaptation()
    hand = -2 * (A.phi.T * A.theta_tilde)[0, 0] ** 2
    assert sp.simplify(A.Vdot - hand) == 0
    # numeric: finite difference of V along the law
    rng = np.random.default_rng(2)
    vals = {S.K_e: 1e4, S.B_e: 200.0, S.Gamma_K: 1e-3, S.Gamma_B: 1 / 66, S.x_e: 0.0}
    for _ in range(3):
        xl, xd, kh, bh = rng.normal(size=4) * np.array([0.01, 0.05, 3e3, 50])
        pt = {S.x_load: xl, S.xdot_load: xd, S.K_e_hat: 1e4 + kh, S.B_e_hat: 200 + bh}
        th = np.array([float(e.subs(vals).subs(pt)) for e in A.theta_tilde])
        thd = np.array([float(e.subs(vals).subs(pt)) for e in A.theta_tilde_dot])
        G = np.diag([1e-3, 1 / 66])
        h = 1e-6
        V = lambda th_: th_ @ G @ th_  # noqa: E731
        fd = (V(th + h * thd) - V(th - h * thd)) / (2 * h)
        assert float(A.Vdot.subs(vals).subs(pt)) == pytest.approx(fd, rel=1e-6)
    Q = A.Vdot_matrix
    assert sp.simplify(Q.det()) == 0


# ----------------------------------------------------------------------------- PID sign


def test_pid_constant_coefficient_numeric():
    p0 = sy.pid_loop_constant_coefficient(pe.eq37_error, pe.eq37_error_rate)
    a0, kp, ki, kd = sp.symbols("alpha_0 k_p k_i k_d", positive=True)
    c = dict(m_cyl=20.0, m_load=100.0, B_cyl=2000.0, B_e=200.0, K_e=1e4, K_s=1e4)
    al, b0, ph0, Kp, Ki, Kd = 4900.0, 3.5e7, 160.0, 9200.0, 5000.0, 100.0
    A = np.zeros((6, 6))
    A[0, 2] = A[1, 3] = 1
    A[2, :4] = [-(c["K_s"] + c["K_e"]) / c["m_load"], c["K_s"] / c["m_load"], -c["B_e"] / c["m_load"], 0]
    A[3, :5] = [c["K_s"] / c["m_cyl"], -c["K_s"] / c["m_cyl"], 0, -c["B_cyl"] / c["m_cyl"], 1 / c["m_cyl"]]
    # u = Kp x_cyl + Ki xi + Kd xdot_cyl (printed sign, x_r = 0)
    A[4, :] = [0, al * Kp, 0, al * Kd - b0, -ph0, al * Ki]
    A[5, 1] = 1
    want = np.linalg.det(-A)
    sub = {a0: al, kp: Kp, ki: Ki, kd: Kd, sp.Symbol("b_0", positive=True): b0,
           sp.Symbol("p_0", positive=True): ph0}
    sub.update({getattr(S, k): v for k, v in c.items()})
    assert float(p0.subs(sub)) == pytest.approx(want, rel=1e-8)
    assert np.max(np.linalg.eigvals(A).real) > 0


def test_bulk_modulus_mismatch_form_and_numeric():
    r = sy.bulk_modulus_mismatch()
    assert r["residual"] == 0
    # rho = 1 recovers the nominal z3' = -(k3 + k3s2) z3 + d1 in the states
    x4, x5, ex = sy.minimal_laws()
    B = sy.derive_backstepping(x4, x5, ex)
    z3e = S.x5 - B.x5eq
    assert sp.simplify(r["z3dot"].subs(r["rho"], 1) - (-(S.k3 + S.k3s2) * z3e + S.d1)) == 0


@settings(max_examples=40, deadline=None)
@given(pos, pos, pos, pos, pos, pos, pos, st.floats(-1, 1), st.floats(-1e3, 1e3))
def test_e_ss_zero_under_28_for_all_positive_parameters(K_e, B_e, M_t, B_t, K_t, K_s, m, x_e, F_r):
    """Numeric: E(0) (final value for constant inputs) with x_r from (28) vanishes, any positive set."""
    L = sy.derive_impedance_loop()
    K_es = K_e * K_s / (K_e + K_s)
    vals = {S.K_e: K_e, S.B_e: B_e, S.M_t: M_t, S.B_t: B_t, S.K_t: K_t, S.K_s: K_s,
            S.m_load: m, S.X_e: x_e, S.F_r: F_r, S.X_r: x_e + F_r / K_es}
    f = sp.lambdify(S.s, L.E.subs(vals), "math")
    scale = abs(F_r) + K_es * (abs(x_e) + abs(F_r) / K_es) + 1.0
    assert abs(f(0.0)) <= 1e-9 * scale


@settings(max_examples=40, deadline=None)
@given(pos, pos, pos, pos, pos, pos, pos)
def test_printed_position_pid_unstable_for_all_positive_parameters(a0, ki, Ke, Ks, mc, ml, kp):
    p0 = sy.pid_loop_constant_coefficient(pe.eq37_error, pe.eq37_error_rate)
    sub = {sp.Symbol("alpha_0", positive=True): a0, sp.Symbol("k_i", positive=True): ki,
           sp.Symbol("k_p", positive=True): kp, S.K_e: Ke, S.K_s: Ks, S.m_cyl: mc, S.m_load: ml}
    assert float(p0.subs(sub)) < 0
