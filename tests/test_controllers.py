"""Control laws C1-C4, the impedance filter and the estimator against independent truths."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from hsea_analysis.controllers import (
    _codegen,
    adaptive,
    drc,
    force_pid,
    pid_impedance,
    pid_position,
)
from hsea_analysis.model import layout as _layout
from hsea_analysis.model.hydraulics import hydraulics
from oracles.plant_python import hydraulic_coefficients, plant_model
from oracles.plant_python import rhs as plant_rhs
from hsea_analysis.model.reference import force_reference, reference
from hsea_analysis.params import paper_params

P0 = paper_params()
RNG = np.random.default_rng(20260613)


def _random_point(rng):
    x = np.array([rng.uniform(-5e-3, 5e-3), rng.uniform(-0.02, 0.02), rng.uniform(-0.05, 0.05),
                  rng.uniform(-0.05, 0.05), rng.uniform(-500, 500)])
    c = np.array([rng.uniform(-1e-3, 1e-3), rng.uniform(-1e-2, 1e-2), rng.uniform(-1e-3, 1e-3),
                  rng.uniform(4e3, 2e4), rng.uniform(50, 400)])
    r = np.array([rng.uniform(0, 100), rng.uniform(-100, 100), rng.uniform(-300, 300),
                  rng.uniform(-1e3, 1e3)])
    return x, c, r


def test_generated_module_is_up_to_date():
    committed = _codegen.GENERATED.read_text(encoding="utf-8")
    assert committed == _codegen.generate()


@pytest.mark.parametrize("variant", _codegen.VARIANTS)
def test_generated_code_matches_sympy_at_random_points(variant):
    exprs, s = _codegen.drc_expressions(variant)
    syms = [s[a] for a in _codegen.ARGS]
    f = sp.lambdify(syms, exprs, "mpmath")
    P = _layout.pack(P0, drc_variant=variant)
    for _ in range(20):
        x, c, r = _random_point(RNG)
        Kes = float(RNG.uniform(3e3, 9e3))
        got = drc.drc_terms(x, c[0], c[1], r, Kes, P)
        args = [*x, c[0], c[1], *r, Kes, P[_layout.X_E], P[_layout.M_CYL], P[_layout.B_CYL],
                P[_layout.K_S], P[_layout.M_T], P[_layout.B_T], P[_layout.K_T], P[_layout.K1],
                P[_layout.K2]]
        want = [float(v) for v in f(*args)]
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-9)


@pytest.mark.parametrize("variant", ["consistent", "backstepping"])
def test_xdot5eq_is_the_time_derivative_along_a_trajectory(variant):
    """Central difference of x5eq along an independently integrated trajectory (plant.rhs)."""
    P = _layout.pack(P0, drc_variant=variant, d1_on=True)
    m = plant_model(P0)
    imp = P0.impedance
    Kes = 4.0e3
    t0, h = 1.3, 1e-6  # inside the ramp so that F_r''' != 0

    def flow(t, y):
        x, xp, vp = y[:5], y[5], y[6]
        F = force_reference(t, P0.reference)
        E = F[0] - m.K_s * (x[1] - x[0])
        w = 37.0 * np.sin(50 * t)  # any pump input: x5eq must not depend on x5'
        return np.r_[plant_rhs(t, x, w, m), vp, (E - imp.B_t * vp - imp.K_t * xp) / imp.M_t]

    y0 = np.array([1e-3, 2e-2, 1e-2, 3e-2, 80.0, 2e-4, -1e-3])
    sol = solve_ivp(flow, (t0, t0 + 2 * h), y0, method="DOP853", rtol=1e-12, atol=1e-14,
                    dense_output=True)

    def terms(t):
        y = sol.sol(t)
        r = np.asarray(force_reference(t, P0.reference), float)
        return drc.drc_terms(y[:5], y[5], y[6], r, Kes, P)

    tm = t0 + h
    num = (terms(tm + h)[2] - terms(tm - h)[2]) / (2 * h)
    exact = terms(tm)[3]
    assert abs(num - exact) <= 1e-6 * max(1.0, abs(exact)), (num, exact)
    # and z2 is d z1/dt + k1 z1 (9)
    dz1 = (terms(tm + h)[0] - terms(tm - h)[0]) / (2 * h)
    assert terms(tm)[1] == pytest.approx(dz1 + P0.drc.k1 * terms(tm)[0], rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("variant", _codegen.VARIANTS)
def test_exogenous_command_with_the_impedance_command_substituted_is_the_simulated_law(variant):
    """drc_expressions(command="exogenous") (the position loop of Prop. 1) with
    x_c = x_e + F_r/K_es + x_p (27)-(28) and its exact derivatives along the impedance filter
    substituted equals the law the simulator runs (command="impedance"), symbolically."""
    imp, s = _codegen.drc_expressions(variant)
    exo, _ = _codegen.drc_expressions(variant, "exogenous")
    Fr = [s[f"Fr{k}"] for k in range(4)]
    Kes, xp, vp = s["Kes"], s["xp"], s["vp"]
    E = Fr[0] - s["K_s"] * (s["x2"] - s["x1"])
    Edot = Fr[1] - s["K_s"] * (s["x4"] - s["x3"])
    vp1 = (E - s["B_t"] * vp - s["K_t"] * xp) / s["M_t"]
    vp2 = (Edot - s["B_t"] * vp1 - s["K_t"] * vp) / s["M_t"]
    sub = {s["xc0"]: s["x_e"] + Fr[0] / Kes + xp, s["xc1"]: Fr[1] / Kes + vp,
           s["xc2"]: Fr[2] / Kes + vp1, s["xc3"]: Fr[3] / Kes + vp2}
    for a, b in zip(imp, exo):
        assert sp.simplify(a - b.subs(sub)) == 0
    with pytest.raises(ValueError, match="command must be one of"):
        _codegen.drc_expressions(variant, "given")


def test_x5eq_never_depends_on_unmeasurable_derivatives():
    for v in _codegen.VARIANTS:
        (_, _, x5eq, _), s = _codegen.drc_expressions(v)
        assert sp.diff(x5eq, s["x3"]) == 0 and sp.diff(x5eq, s["x5"]) == 0


@pytest.mark.parametrize("form", ["derived", "printed"])
def test_the_compiled_hydraulics_equal_their_sympy_form_and_the_papers(form):
    """The one written alpha, beta, phi (model.hydraulics): numba's compiled code (on ``P`` as an
    array: the laws; as a tuple: the fused plant rate ``_f5``) against the same text run on sympy
    symbols and lambdified (rel 1e-13), and that sympy form against the first-principles
    derivation (derived) or the printed (3)-(5) with the volumes printed after (5) (exactly)."""
    from hsea_analysis import symbolic as sy
    from hsea_analysis.model.hydraulics import coefficients_of
    from hsea_analysis.model.plant import _f5, derived_consts
    from hsea_analysis.symbolic import paper_eqs as pe
    from hsea_analysis.symbolic import symbols as S

    P = _layout.pack(P0, form=form)
    sym = {n: sp.Symbol(n, real=True) for n in _layout.P_NAMES}
    x, b = sp.symbols("x b", real=True)
    expr = coefficients_of(x, b, sym, form)
    names = sorted(set().union(*(e.free_symbols for e in expr)) - {x, b}, key=str)
    fn = sp.lambdify([x, b, *names], expr, "math")
    vals = [P[_layout.idx(str(n))] for n in names]
    beta = P0.plant.beta_e
    pt = derived_consts(P)
    for x2 in np.r_[RNG.uniform(-0.04, 0.04, 20), 0.0]:
        want = fn(x2, beta, *vals)
        np.testing.assert_allclose(hydraulics(x2, beta, P), want, rtol=1e-13, atol=0)
        if form == "derived":
            w, x4, x5 = 3.0, 0.02, 400.0
            got = _f5(0.0, x2, 0.0, x4, x5, w, 1e4, 0.0, pt)[4]
            assert got == pytest.approx(want[0] * w + want[1] * x4 + want[2] * x5, rel=1e-13)
    # the sympy form is the paper's physics: slots the derivation has no symbol for keep their value
    to_paper = {"V_A0": S.V_A0, "V_B0": S.V_B0, "A1": S.A1, "A2": S.A2, "D_p": S.D_p, "L_p": S.L_p}
    sub = {sym[n]: to_paper.get(n, P[_layout.idx(n)]) for n in _layout.P_NAMES}
    sub.update({x: S.x_cyl, b: S.beta_e})
    vol = {S.V1: pe.eq5_V1, S.V2: pe.eq5_V2}
    if form == "derived":
        H = sy.derive_hydraulics()
        paper = (H.alpha, H.beta, H.varphi_equal_area)
    else:
        paper = (pe.eq3_alpha, pe.eq4_beta, pe.eq5_varphi)
    for e, want in zip(expr, paper):
        assert sp.simplify(e.subs(sub) - want.subs(vol)) == 0


def test_compiled_hydraulics_and_reference_match_the_plant_module():
    for form in ("derived", "printed"):
        m = plant_model(P0, form=form)
        P = _layout.pack(P0, form=form)
        for x2 in RNG.uniform(-0.04, 0.04, 5):
            np.testing.assert_allclose(hydraulics(x2, P0.plant.beta_e, P),
                                       hydraulic_coefficients(x2, m), rtol=1e-13)
    P = _layout.pack(P0)
    r = np.empty(4)
    ref = P0.reference
    t = np.r_[RNG.uniform(0, 4, 300), 0.5, 2.5, ref.t_start, ref.t_start + ref.t_rise]
    got = force_reference(t, ref)
    # force_reference is the compiled septic: bitwise what the controllers see
    for i, ti in enumerate(t):
        np.testing.assert_array_equal(got[:, i], reference(ti, P, r))
    assert force_reference(t.reshape(2, -1), ref, order=1).shape == (2, 2, t.size // 2)
    with pytest.raises(ValueError, match="order must be"):
        force_reference(t, ref, order=4)


def test_force_reference_against_mpmath():
    """The septic ramp and its derivatives against a 40-digit evaluation of the monomial form.

    Tolerance 1e-13 of each derivative's largest value over the ramp (measured 4.8e-14, at the
    third derivative; the factored and the monomial forms both lose ~2^-53 x 209, the sum of
    the coefficient magnitudes, near tau = 1), and outside the ramp exact.
    """
    import mpmath as mp

    ref = P0.reference
    T, F = ref.t_rise, ref.F_max
    t = np.r_[ref.t_start + T * np.linspace(0.0, 1.0, 2001), ref.t_start - 1.0,
              ref.t_start + T + 1.0]
    got = force_reference(t, ref)
    c = [0, 0, 0, 0, 35, -84, 70, -20]
    with mp.workdps(40):
        want = np.empty_like(got)
        for i, ti in enumerate(t):
            tau = min(max((mp.mpf(float(ti)) - mp.mpf(ref.t_start)) / T, 0), 1)
            for k in range(4):
                dk = sum(mp.mpf(c[j]) * mp.ff(j, k) * tau ** (j - k) for j in range(k, 8))
                inside = 0 < tau < 1
                want[k, i] = float(F * dk / mp.mpf(T) ** k) if (k == 0 or inside) else 0.0
    scale = np.abs(want).max(axis=1)
    for k in range(4):
        assert np.max(np.abs(got[k] - want[k])) <= 1e-13 * scale[k], k
    np.testing.assert_array_equal(got[:, -2:], want[:, -2:])


def test_pid_laws_match_hand_written_formulas():
    P = _layout.pack(P0, adapt=False)
    pp, pf, K_s = P0.pid_position, P0.pid_force, P0.plant.K_s
    for _ in range(10):
        x, c, r = _random_point(RNG)
        fe = np.array([RNG.uniform(0, 100), RNG.uniform(-50, 50)])
        cd = np.zeros(5)
        Kes = c[3] * K_s / (c[3] + K_s)
        xr, xr1 = r[0] / Kes, r[1] / Kes
        # C2: stabilising sign -1 -> w = kp (x_c - x_cyl) + ki * (-int e) + kd (x_c' - x_cyl')
        w2 = pid_impedance.law(0.0, x, c, r, fe, P, cd)
        e = x[1] - (xr + c[0])
        want = -(pp.kp * e + pp.ki * c[2] + pp.kd * (x[3] - (xr1 + c[1])))
        assert w2 == pytest.approx(want, rel=1e-12)
        assert cd[2] == pytest.approx(e, rel=1e-12)
        E = r[0] - K_s * (x[1] - x[0])
        imp = P0.impedance  # (35): M_t x_p'' + B_t x_p' + K_t x_p = E
        assert cd[1] == pytest.approx((E - imp.B_t * c[1] - imp.K_t * c[0]) / imp.M_t, rel=1e-12)
        # C4: no impedance
        w4 = pid_position.law(0.0, x, c, r, fe, P, cd)
        e4 = x[1] - xr
        assert w4 == pytest.approx(-(pp.kp * e4 + pp.ki * c[2] + pp.kd * (x[3] - xr1)), rel=1e-12)
        assert cd[0] == 0 and cd[1] == 0
        # C3: force PID, printed error F_e - F_r with the stabilising sign
        w3 = force_pid.law(0.0, x, c, r, fe, P, cd)
        assert w3 == pytest.approx(-(pf.kp * (fe[0] - r[0]) + pf.ki * c[2]
                                     + pf.kd * (fe[1] - r[1])), rel=1e-12)


def test_estimator_decreases_the_lyapunov_function_as_in_24():
    P = _layout.pack(P0, adapt=True)
    ad, env = P0.adaptation, P0.environment
    Gamma = np.diag([1 / ad.gain_K, 1 / ad.gain_B])
    for _ in range(10):
        x, c, _ = _random_point(RNG)
        phi = np.array([x[0] - env.x_e, x[2]])
        F_e = env.K_e * phi[0] + env.B_e * phi[1]
        dK, dB = adaptive.estimator_rates(x, F_e, c[3], c[4], P)
        th = np.array([c[3] - env.K_e, c[4] - env.B_e])
        Vdot = 2 * th @ Gamma @ np.array([dK, dB])
        assert Vdot == pytest.approx(-2 * (phi @ th) ** 2, rel=1e-10, abs=1e-12)
    P_off = _layout.pack(P0, adapt=False)
    assert adaptive.estimator_rates(x, F_e, c[3], c[4], P_off) == (0.0, 0.0)


@pytest.mark.parametrize("variant", ["consistent", "backstepping"])
def test_drc_z_errors_decay_as_the_z_dynamics_predict(variant):
    """Exact model (controller beta_e = plant beta_e), d1 off, continuous control.

    Consistent: z1' = -k1 z1 + z2, z2' = -(k2/m) z2 + z3/m, z3' = -(k3+ks2) z3; backstepping adds
    -z1 to z2' and -z2/m to z3'.  The simulated z(t) must follow expm(A t) z(0).
    """
    from hsea_analysis.sim import simulate

    beta = P0.plant.beta_e
    x0 = [0.0, 2e-3, 0.0, 0.0, 30.0]  # piston displaced and pre-loaded: z(0) != 0
    res = simulate(P0, "C1", "known", continuous=True, t_final=0.05, dt=1e-4, substeps=4,
                   beta_c=beta, d1_on=False, drc_variant=variant, x0=x0)
    P = _layout.pack(P0, beta_c=beta, d1_on=False, drc_variant=variant)
    Kes = P0.K_es
    r = np.empty(4)
    Z = []
    for k in range(len(res.t)):
        reference(res.t[k], P, r)
        z1, z2, x5eq, _ = drc.drc_terms(res.x[k], res.x_p[k], res.c[k, 1], r, Kes, P)
        Z.append((z1, z2, res.x[k, 4] - x5eq))
    Z = np.array(Z)
    k1, k2, k3, m = P0.drc.k1, P0.drc.k2, P0.drc.k3, P0.plant.m_cyl
    ks = abs(P0.drc.k3s2)
    A = np.array([[-k1, 1, 0], [0, -k2 / m, 1 / m], [0, 0, -(k3 + ks)]])
    if variant == "backstepping":
        A[1, 0] = -1.0
        A[2, 1] = -1.0 / m
    pred = np.array([expm(A * t) @ Z[0] for t in res.t])
    scale = np.abs(Z[0]) + 1e-12
    err = np.max(np.abs(Z - pred) / scale, axis=0)
    assert np.all(err < 1e-5), err
    assert abs(Z[-1, 0]) < 0.1 * abs(Z[0, 0])  # and it does decay


def test_pack_rejects_bad_options():
    with pytest.raises(ValueError, match="drc_variant"):
        _layout.pack(P0, drc_variant="nope")
    with pytest.raises(ValueError, match="D_p must be > 0"):
        _layout.pack(P0, D_p=-1.0)


def test_the_kernel_dispatches_every_registered_controller_to_its_module_law():
    """controllers.CONTROLLER_MODULES is the registry; sim.kernel.control must follow it (a law
    registered without its dispatch line falls through to C4's law and fails here)."""
    import importlib

    from hsea_analysis.controllers import CONTROLLER_MODULES, CONTROLLERS
    from hsea_analysis.sim import kernel
    from hsea_analysis.sim.scenarios import _ctrl_id

    assert CONTROLLERS == tuple(CONTROLLER_MODULES) and CONTROLLERS[:4] == ("C1", "C2", "C3", "C4")
    P = _layout.pack(P0, adapt=True)
    rng = np.random.default_rng(11)
    fe = np.array([40.0, 3.0])
    for name, module in CONTROLLER_MODULES.items():
        law = importlib.import_module(f"hsea_analysis.controllers.{module}").law
        for _ in range(3):
            x, c, r = _random_point(rng)
            want_cd, got_cd = np.zeros(_layout.NC), np.zeros(_layout.NC)
            want = law(0.3, x, c, r, fe, P, want_cd)
            got = kernel.control(_ctrl_id(name), 0.3, x, c, r, fe, P, got_cd)
            assert got == want and np.array_equal(got_cd, want_cd), name
