"""Tests of hsea_analysis.lmi: every certificate against an independent truth."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg as sla

from hsea_analysis import lmi
from hsea_analysis import sim as simulate
from hsea_analysis.lmi.analysis import (
    _ADAPTATION_RUNS,
    _POSITION_RUNS,
    _from_simulation,
    _K_range_for,
    _pick_run,
)
from hsea_analysis.lmi.certificates import _finish
from hsea_analysis.lmi.prop1 import _paper_rates
from hsea_analysis.lmi.theorem1 import _full_order_affine
from oracles.plant_python import plant_model, rhs
from hsea_analysis.params import load_params, paper_params
from oracles import numpy_drc

P0 = paper_params()


# ----------------------------------------------------------------------------- helpers


def _xc(t, a=0.01, w=3.0, c=0.002):
    """A smooth commanded position and its first three derivatives."""
    return (c + a * math.sin(w * t), a * w * math.cos(w * t), -a * w * w * math.sin(w * t),
            -a * w ** 3 * math.cos(w * t))


def _normal_matrix(rng, rates, freqs):
    """Real normal matrix with eigenvalues -rates +- i freqs (orthogonal similarity)."""
    blocks = [np.array([[-r, f], [-f, -r]]) for r, f in zip(rates, freqs)]
    D = sla.block_diag(*blocks)
    Q, _ = np.linalg.qr(rng.standard_normal(D.shape))
    return Q @ D @ Q.T


# ----------------------------------------------------------------------------- Proposition 1


@pytest.mark.parametrize("law", ["corrected", "backstepping"])
def test_z_matrix_matches_plant_rhs_and_drc_law_at_random_states(law):
    """zdot from finite differences along plant.rhs under the DRC law equals A z."""
    rng = np.random.default_rng(1)
    p = P0
    m = plant_model(p, beta_e=p.controller.beta_e, d1_on=False)  # matched hydraulics
    A = lmi.z_dynamics_matrix(p, law)
    for _ in range(5):
        t = rng.uniform(0, 3)
        x = np.array([rng.uniform(-0.01, 0.01), rng.uniform(-0.03, 0.03),
                      rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-500, 500)])
        w = numpy_drc.drc_pump_speed(t, x, _xc(t), p, law, m)
        xdot = rhs(t, x, w, m)
        h = 1e-7
        zp = numpy_drc.drc_errors(t + h, x + h * xdot, _xc(t + h), p, law)
        zm = numpy_drc.drc_errors(t - h, x - h * xdot, _xc(t - h), p, law)
        zdot_fd = (zp - zm) / (2 * h)
        z = numpy_drc.drc_errors(t, x, _xc(t), p, law)
        scale = np.abs(A) @ np.abs(z) + 1e-12
        np.testing.assert_allclose(zdot_fd, A @ z, rtol=0, atol=1e-5 * scale.max() + 0)
        np.testing.assert_array_less(np.abs(zdot_fd - A @ z), 1e-5 * scale + 1e-9)


def test_printed_law_does_not_close_in_z():
    """Under the printed (11) zdot2 is not a function of z: the residual is large."""
    p = P0
    with pytest.raises(ValueError, match="does not close"):
        lmi.z_dynamics_matrix(p, "printed")
    m = plant_model(p, beta_e=p.controller.beta_e, d1_on=False)
    A = lmi.z_dynamics_matrix(p, "corrected")
    x = np.array([0.002, 0.01, 0.05, 0.02, 300.0])
    t = 0.4
    w = numpy_drc.drc_pump_speed(t, x, _xc(t), p, "printed", m)
    xdot = rhs(t, x, w, m)
    h = 1e-7
    zdot = (numpy_drc.drc_errors(t + h, x + h * xdot, _xc(t + h), p, "printed")
            - numpy_drc.drc_errors(t - h, x - h * xdot, _xc(t - h), p, "printed")) / (2 * h)
    z = numpy_drc.drc_errors(t, x, _xc(t), p, "printed")
    assert abs(zdot[1] - (A @ z)[1]) > 1e-2 * abs(zdot[1])


def test_z_matrix_matches_symbolic_derivation():
    """The z-Jacobian equals the sympy backstepping derivation of hsea_analysis.symbolic."""
    import sympy as sp

    from hsea_analysis import symbolic

    from hsea_analysis.symbolic import symbols as S

    g, pl = P0.drc, P0.plant
    subs = {S.k1: g.k1, S.k2: g.k2, S.k3: g.k3, S.k3s2: g.k3s2, S.m_cyl: pl.m_cyl}
    for law, laws in (("corrected", symbolic.minimal_laws()),
                      ("backstepping", symbolic.corrected_laws())):
        B = symbolic.derive_backstepping(*laws)
        J = sp.Matrix(B.zdot).jacobian([S.z1, S.z2, S.z3]).subs(subs)
        np.testing.assert_allclose(np.array(J, dtype=float), lmi.z_dynamics_matrix(P0, law),
                                   rtol=1e-12, atol=0)
        assert sp.simplify(B.zdot[2].diff(S.d1) - 1) == 0


def test_full_order_jacobian_contains_z_spectrum_and_load_zero_dynamics():
    """5-state closed loop (generated Jacobians of plant + DRC) = z-system + load mode."""
    J = lmi.closed_loop_jacobian(P0, "corrected", matched=True)
    ev = np.sort_complex(np.linalg.eigvals(J))
    env, pl = P0.environment, P0.plant
    load = np.roots([pl.m_load, env.B_e, pl.K_s + env.K_e])
    expect = np.sort_complex(np.concatenate([np.linalg.eigvals(lmi.z_dynamics_matrix(P0)),
                                             load]))
    np.testing.assert_allclose(ev, expect, rtol=1e-6)


_MY = "reports/my_actuator.toml"


@pytest.mark.parametrize("law", numpy_drc.DRC_LAWS)
@pytest.mark.parametrize("matched", [True, False])
@pytest.mark.parametrize("x_c", [0.0, 0.01])
@pytest.mark.parametrize("pset", ["paper", "my_actuator"])
def test_closed_loop_jacobian_matches_numpy_drc_finite_differences(law, matched, x_c, pset):
    """Generated position-loop Jacobian (linear.position) vs the former numpy DRC's central
    differences (tests/oracles/numpy_drc.py, step 1e-6 of each state's scale).

    At rest with x_c = 0 the central differences are exact up to rounding: <= 1e-14 of each
    column's scale (measured <= 1e-15).  At x_c = 0.01 m the hydraulics are no longer symmetric
    and the difference quotient carries its O(h^2) error: <= 1e-7 (measured 2e-8), and the
    spectra agree to 1e-7 of the largest modulus.
    """
    from pathlib import Path

    p = P0 if pset == "paper" else load_params(Path(__file__).resolve().parents[1] / _MY)
    J = lmi.closed_loop_jacobian(p, law, matched=matched, x_c=x_c)
    J_fd = numpy_drc.closed_loop_jacobian(p, law, matched=matched, x_c=x_c)
    col = np.abs(J_fd).max(axis=0)
    tol = 1e-14 if x_c == 0.0 else 1e-7
    assert np.all(np.abs(J - J_fd) <= tol * col)
    e, e_fd = (np.sort_complex(np.linalg.eigvals(M)) for M in (J, J_fd))
    np.testing.assert_allclose(e, e_fd, rtol=0, atol=1e-7 * np.abs(e_fd).max())


def test_closed_loop_jacobian_rejects_unknown_law():
    with pytest.raises(ValueError, match="law must be one of"):
        lmi.closed_loop_jacobian(P0, "consistent")


def test_decay_rate_bisection_equals_spectral_abscissa_of_normal_matrix():
    rng = np.random.default_rng(7)
    A = _normal_matrix(rng, rates=[0.7, 3.0], freqs=[2.0, 40.0])
    res = lmi.max_decay_rate(A, rtol=1e-4)
    exact = -lmi.spectral_abscissa(A)
    assert res.certificate.reverified
    assert res.rate <= exact * (1 + 1e-6)
    assert res.rate == pytest.approx(exact, rel=2e-4)
    assert res.upper >= exact * (1 - 1e-6)
    # for a normal matrix the identity P is optimal: closed form -lambda_max(sym A)
    assert lmi.rate_certified_by(np.eye(4), A) == pytest.approx(exact, rel=1e-10)


@pytest.mark.parametrize("eps", [1e-2, 1e-3])
def test_feasibility_boundary_just_stable_and_just_unstable(eps):
    rng = np.random.default_rng(3)
    A0 = _normal_matrix(rng, rates=[1.0, 2.5], freqs=[5.0, 0.3])
    s0 = -lmi.spectral_abscissa(A0)
    stable = lmi.lyapunov_lmi(A0 + (s0 - eps) * np.eye(4), 0.0, margin=1e-7)
    unstable = lmi.lyapunov_lmi(A0 + (s0 + eps) * np.eye(4), 0.0, margin=1e-7)
    assert stable.status == "certified" and stable.reverified
    assert unstable.status == "infeasible"
    # numpy re-check of the returned certificate, independently of the module
    Pc = stable.P
    As = A0 + (s0 - eps) * np.eye(4)
    assert np.linalg.eigvalsh(Pc).min() > 0
    assert np.linalg.eigvalsh(As.T @ Pc + Pc @ As).max() < 0


def test_solver_failure_is_not_infeasibility():
    A = -np.eye(2)
    c = lmi.lyapunov_lmi(A, 0.0, solvers=("NO_SUCH_SOLVER",))
    assert c.status == "solver_failed" and not c.feasible
    c2 = lmi.lyapunov_lmi(A, 0.0, solvers=("NO_SUCH_SOLVER", "SCS"))
    assert c2.status == "certified" and c2.solver == "SCS"


def test_paper_z_system_rates():
    A = lmi.z_dynamics_matrix(P0)
    g, m = P0.drc, P0.plant.m_cyl
    exact = min(g.k1, g.k2 / m, g.k3 + g.k3s2)
    res = lmi.max_decay_rate(A, rtol=1e-4)
    assert res.rate == pytest.approx(exact, rel=2e-4) and res.rate <= exact
    # P = I/2 (the paper's V3) with every cross term kept: -lambda_max(sym A)
    closed = -np.linalg.eigvalsh(0.5 * (A + A.T)).max()
    assert lmi.rate_certified_by(0.5 * np.eye(3), A) == pytest.approx(closed, rel=1e-12)
    assert res.rate >= closed * (1 - 2e-4)
    # the LMI certifies the identity-P rate (just below it) and numpy agrees on P = I/2
    c = lmi.lyapunov_lmi(A, closed * (1 - 1e-3))
    assert c.reverified
    L = A.T + A + 2 * closed * np.eye(3)
    assert np.linalg.eigvalsh(0.5 * L).max() == pytest.approx(0.0, abs=1e-9)
    # V3 is not unit-invariant: in mm, mm/s, kN the z2-z3 coupling is 1e6 larger
    T = np.diag([1e3, 1e3, 1e-3])
    At = T @ A @ np.linalg.inv(T)
    assert -lmi.spectral_abscissa(At) == pytest.approx(exact, rel=1e-12)
    assert lmi.rate_certified_by(0.5 * np.eye(3), At) < 0 < res.rate
    # backstepping terms cancel the cross terms: P = I/2 certifies min(k1, k2/m, k3+k3s2)
    Ab = lmi.z_dynamics_matrix(P0, "backstepping")
    assert lmi.rate_certified_by(0.5 * np.eye(3), Ab) == pytest.approx(exact, rel=1e-12)


def test_disturbance_sup_against_dense_grid():
    d = P0.disturbance
    t = np.linspace(0, 40, 2_000_001)
    brute = np.max(np.abs((d.a + d.b * np.exp(-d.c * (t - d.t0))) * np.sin(d.omega * t)))
    h = lmi.disturbance_sup(P0)
    assert h == pytest.approx(brute, rel=1e-9)
    assert h >= brute


def test_cascade_bound_is_the_l1_gain_and_lmi_bound_is_above_it():
    b = lmi.ultimate_bounds(P0)
    A = lmi.z_dynamics_matrix(P0)
    # impulse response from d1 (enters z3) to z1 by the matrix exponential
    t = np.linspace(0, 0.2, 20001)
    dt = t[1] - t[0]
    Phi = sla.expm(A * dt)
    x = np.array([0.0, 0.0, 1.0])
    g = np.empty(t.size)
    for i in range(t.size):
        g[i] = x[0]
        x = Phi @ x
    assert g.min() >= -1e-15                      # non-negative impulse response
    l1 = np.trapezoid(np.abs(g), t)
    assert b.cascade_printed == pytest.approx(b.h * l1, rel=1e-4)
    assert b.lmi_printed >= b.cascade_printed
    assert b.k_s2_arc == pytest.approx(b.h ** 2 / (4 * P0.drc.eps3))
    assert not b.condition_ii_printed


@pytest.fixture(scope="module")
def known_run():
    """Continuous, matched, known environment, printed k3s2 (4 s), shared by two tests."""
    return simulate.simulate(P0, "C1", "known", continuous=True, beta_c=P0.plant.beta_e,
                             drc_robust="printed", t_final=4.0)


@pytest.fixture(scope="module")
def adaptive_run():
    """Continuous, matched, adaptive run (the simulator's default length), shared by two tests."""
    return simulate.simulate(P0, "C1", "adaptive", continuous=True, beta_c=P0.plant.beta_e)


def test_bound_against_simulated_position_error(known_run):
    """Continuous, matched, known environment: the simulated max |z1| reaches the bound."""
    s = _from_simulation(known_run, P0)
    b = lmi.ultimate_bounds(P0, with_lmi=False)
    cmp = lmi.compare_bound_with_trajectory(s["t"], s["z1"], b.cascade_printed, t_from=0.0)
    assert cmp["within"]
    assert cmp["ratio"] > 0.95                       # the peak-to-peak bound is tight


# ----------------------------------------------------------------------------- Theorem 1


def test_ideal_loop_char_poly_and_energy_identity():
    rng = np.random.default_rng(5)
    imp, pl = P0.impedance, P0.plant
    for _ in range(4):
        K_e, B_e = 10 ** rng.uniform(2, 9), rng.uniform(0, 1000)
        A = lmi.ideal_loop_A(P0, K_e, B_e)
        Zt = np.array([imp.M_t, imp.B_t, imp.K_t])
        Ze = np.array([pl.m_load, B_e, K_e])
        poly = np.polyadd(np.polymul(Zt, Ze), pl.K_s * np.polyadd(Zt, Ze))
        np.testing.assert_allclose(np.poly(A), poly / poly[0], rtol=1e-9)
        Pe = lmi.ideal_loop_energy(P0, K_e)
        L = A.T @ Pe + Pe @ A
        np.testing.assert_allclose(L, -np.diag([0, imp.B_t, 0, B_e]), atol=1e-9 * np.abs(
            A.T @ Pe).max())


def test_full_order_loop_is_ideal_loop_plus_z_system_and_affine_in_K_e():
    """Matched hydraulics: the 7-state C1 loop is block triangular in (ideal loop, z)."""
    rng = np.random.default_rng(11)
    for _ in range(2):
        K_e, B_e = 10 ** rng.uniform(2, 8), rng.uniform(10, 800)
        J = lmi.full_order_matrix(P0, K_e, B_e, matched=True)
        expect = np.concatenate([np.linalg.eigvals(lmi.ideal_loop_A(P0, K_e, B_e)),
                                 np.linalg.eigvals(lmi.z_dynamics_matrix(P0))])
        np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(J)),
                                   np.sort_complex(expect), rtol=1e-6, atol=1e-6)
        A0, AK, AB = _full_order_affine(P0, "corrected", False)
        Jm = lmi.full_order_matrix(P0, K_e, B_e, matched=False)
        np.testing.assert_allclose(A0 + K_e * AK + B_e * AB, Jm, rtol=0,
                                   atol=1e-8 * np.abs(Jm).max())


def test_common_P_interval_is_tight_and_its_certificate_holds_on_a_grid():
    r = lmi.robust_K_e_interval(P0, "common", K_range=(1e3, 1e5), n_bisect=8)
    assert r.interval is not None and not r.feasible and r.pointwise_stable
    lo, hi = r.interval
    assert lo < P0.environment.K_e < hi
    P = r.certificate.P
    for K in np.geomspace(lo, hi, 50):
        for B in r.B_e_range:
            A = lmi.ideal_loop_A(P0, K, B)
            assert np.linalg.eigvalsh(A.T @ P + P @ A).max() < 0
    wider = lmi.lyapunov_lmi([lmi.ideal_loop_A(P0, k, b) for k in (lo / 1.05, hi * 1.05)
                              for b in r.B_e_range])
    assert wider.status == "infeasible"


def test_affine_lyapunov_certifies_oscillator_family_where_common_fails():
    """x'' + c x' + k x = 0, k in [1, 100]: energy P(k) works, no common P exists."""
    c = 0.2
    A0 = np.array([[0.0, 1.0], [0.0, -c]])
    Ak = np.array([[0.0, 0.0], [-1.0, 0.0]])
    common = lmi.lyapunov_lmi([A0 + k * Ak for k in (1.0, 100.0)])
    assert common.status == "infeasible"
    aff = lmi.affine_lyapunov_lmi(A0, Ak, (1.0, 100.0))
    assert aff.status == "certified"
    p0, p1 = aff.P_scaled
    d = np.asarray(aff.scaling.d)
    rng = np.random.default_rng(0)
    for k in rng.uniform(1.0, 100.0, 200):
        th = (k - 1.0) / 99.0
        P = (p0 + th * p1) / np.outer(d, d)
        A = A0 + k * Ak
        assert np.linalg.eigvalsh(P).min() > 0
        assert np.linalg.eigvalsh(A.T @ P + P @ A).max() < 0


def test_affine_interval_covers_wide_K_e_range():
    r = lmi.robust_K_e_interval(P0, "affine", K_range=(1e2, 1e9))
    assert r.feasible and r.certificate.reverified and r.interval == (1e2, 1e9)


# ----------------------------------------------------------------------------- Proposition 2


def test_excitation_closed_form():
    a, b, w, T = 0.3, 2.0, 5.0, 1.3
    t = np.linspace(0, 6, 60001)
    phi = np.column_stack([np.full_like(t, a), b * np.sin(w * t)])
    ex = lmi.excitation(t, phi, T, step=0.5)
    for s, lmin, lmax in zip(ex.t_start, ex.lam_min, ex.lam_max):
        e = s + T
        m11 = a * a * T
        m12 = a * b * (math.cos(w * s) - math.cos(w * e)) / w
        m22 = b * b * (T / 2 - (math.sin(2 * w * e) - math.sin(2 * w * s)) / (4 * w))
        ev = np.linalg.eigvalsh(np.array([[m11, m12], [m12, m22]]))
        assert lmin == pytest.approx(ev[0], rel=1e-6)
        assert lmax == pytest.approx(ev[1], rel=1e-6)
    # a constant regressor is not persistently exciting
    ex0 = lmi.excitation(t, np.column_stack([np.full_like(t, a), np.full_like(t, b)]), T)
    assert np.max(np.abs(ex0.lam_min)) < 1e-12 * np.max(ex0.lam_max)


def test_adaptation_rate_matches_averaged_excitation():
    """theta~' = -G phi phi' theta~ with fast phi: |eta| decays at lambda_min(G^1/2 R G^1/2)."""
    from scipy.integrate import solve_ivp

    a, b, w = 1.0, 1.0, 50.0
    G = np.array([0.2, 0.1])

    def f(t, th):
        ph = np.array([a, b * math.sin(w * t)])
        return -G * ph * (ph @ th)

    t = np.linspace(0, 60, 30001)
    sol = solve_ivp(f, (0, 60), [1.0, 1.0], t_eval=t, rtol=1e-10, atol=1e-14)
    phi = np.column_stack([np.full_like(t, a), b * np.sin(w * t)])
    r = lmi.adaptation_rates(t, phi, sol.y.T, G, window=2 * math.pi / w * 20)
    R = np.diag([a * a, b * b / 2])
    exp_min = np.linalg.eigvalsh(np.diag(np.sqrt(G)) @ R @ np.diag(np.sqrt(G)))[0]
    np.testing.assert_allclose(r.predicted_min, exp_min, rtol=2e-2)
    late = r.t_start > 30
    assert np.mean(r.observed[late]) == pytest.approx(exp_min, rel=3e-2)
    # Vdot <= 0 along the run (eq. (24) made exact)
    V = (sol.y.T ** 2 / G).sum(axis=1)
    assert np.all(np.diff(V) <= 1e-14)


def test_ideal_adaptation_agrees_with_simulator(adaptive_run):
    tr = lmi.ideal_adaptation_trajectory(P0)
    r = adaptive_run
    assert tr["K_e_hat"][-1] == pytest.approx(r.K_e_hat[-1], rel=1e-3)
    assert tr["B_e_hat"][-1] == pytest.approx(r.B_e_hat[-1], rel=1e-3)


# ----------------------------------------------------------------------------- analysis


_FAST = dict(k1_values=[50.0, 100.0, 1000.0], K_range=(1e3, 1e5))


@pytest.fixture(scope="module")
def analysis():
    return lmi.analyse(P0, **_FAST)


def test_analyse_summary_fields_and_verdicts_follow_the_parameters(analysis):
    # the re-analyses check Proposition 1's verdicts: one sweep point and no Theorem 1
    # certificates (the K_e intervals do not enter those verdicts) keep them fast
    kw = dict(_FAST, k1_values=[100.0], theorem1=False)
    res = analysis
    s = res.summary()
    for key in ("certified_decay_rate", "paper_decay_rate", "identity_P_decay_rate",
                "reverified"):
        assert key in s["prop1"]
    for key in ("interval", "feasible", "reverified"):
        assert key in s["robust_K_e"]
    assert "excitation_levels" in s["adaptation"]
    v = {c.id: c.verdict for c in res.checks()}
    assert v["prop1-decay-rate"] == "confirmed"       # k1 binds for the paper's gains
    assert v["prop1-v3-rate"] == "erratum"            # cross terms: 99.9999 < 100 1/s
    assert v["prop1-robust-gain"] == "erratum"        # k3s2 = -250 fails (i) and (ii)
    assert v["thm1-robust-stability"] == "confirmed"
    assert v["prop2-pe-on-run"] == "not-reproduced"   # xdot_load -> 0: B_e not excited
    assert s["prop1"]["paper_decay_rate"] == pytest.approx(100.0, rel=1e-12)
    # k1 = 1000 1/s: the paper's min{k1, k2, k3} = 600 exceeds the true k3 + k3s2 = 350
    p2 = P0.replace("drc", k1=1000.0)
    r2 = lmi.analyse(p2, **kw)
    v2 = {c.id: c.verdict for c in r2.checks()}
    assert v2["prop1-decay-rate"] == "erratum"
    # theorem1=False: no Theorem 1 certificate, summary section or check
    assert r2.robust_affine is None and r2.robust_full_common is None
    assert "robust_K_e" not in r2.summary() and "thm1-robust-stability" not in v2
    assert "thm1-robust-stability" in v and "prop1-robust-gain" in v2
    # a positive robust gain satisfies (14)(ii) but not (i): 250 << h^2/(4 eps3) = 2.75e8 1/s
    p3 = P0.replace("drc", k3s2=250.0)
    c3 = {c.id: c for c in lmi.analyse(p3, **kw).checks()}
    assert c3["prop1-robust-gain"].verdict == "erratum"
    assert "(14)(i) fail" in c3["prop1-robust-gain"].consequence
    # the ARC gain from the disturbance parameters, computed here on a dense grid
    d = P0.disturbance
    t = np.linspace(0, 60, 600001)
    h = np.max(np.abs((d.a + d.b * np.exp(-d.c * (t - d.t0))) * np.sin(d.omega * t)))
    k_arc = h ** 2 / (4 * P0.drc.eps3)
    assert c3["prop1-robust-gain"].extra["k3s2_required_min"] == pytest.approx(k_arc, rel=1e-6)
    p4 = P0.replace("drc", k3s2=1.01 * k_arc)
    c4 = {c.id: c for c in lmi.analyse(p4, **kw).checks()}
    assert c4["prop1-robust-gain"].verdict == "confirmed"
    assert c4["prop1-robust-gain"].consequence.startswith("(14) holds")


def test_input_errors_name_the_argument():
    with pytest.raises(ValueError, match="square"):
        lmi.lyapunov_lmi(np.ones((2, 3)))
    with pytest.raises(ValueError, match="law"):
        lmi.z_dynamics_matrix(P0, "nonsense")
    with pytest.raises(ValueError, match="window"):
        lmi.excitation(np.linspace(0, 1, 10), np.ones((10, 2)), 5.0)
    with pytest.raises(ValueError, match="not certified stable"):
        lmi.max_decay_rate(np.eye(2))


def test_analyse_uses_simulation_runs(known_run, adaptive_run):
    """The runs of a simulation analysis are picked by key; the bound uses the known run."""
    known, adaptive = known_run, adaptive_run
    # only picked by key, never analysed: a short run will do
    rigid = simulate.simulate(P0, "C1", "rigid", continuous=True, t_final=0.2)
    # the picks are by key: a sampled run (stored first) is not used; a failed run is skipped
    sim = simulate.SimulationAnalysis(
        params=P0, sweeps={}, sign_runs={}, D_p_alt=P0.plant.D_p,
        runs={("sampled", "adaptive", "C1"): rigid, ("continuous", "rigid", "C1"): rigid,
              ("continuous", "adaptive", "C1"): adaptive, ("continuous", "known", "C1"): known})
    assert _pick_run(sim, _ADAPTATION_RUNS) is adaptive
    assert _pick_run(sim, _POSITION_RUNS) is known
    sim.runs[("continuous", "known", "C1")] = dataclasses.replace(known, failed=True)
    assert _pick_run(sim, _POSITION_RUNS) is rigid
    sim.runs[("continuous", "known", "C1")] = known
    # the runs feed Propositions 1 and 2 only
    res = lmi.analyse(P0, simulation=sim, **dict(_FAST, theorem1=False))
    vs = res.summary()["prop1"]["ultimate_bound"]["vs_simulation"]
    assert vs["robust_term"] == "printed k3s2" and vs["beta_matched"] and vs["continuous"]
    assert vs["max_abs_z1_whole_run_m"] <= res.bounds.cascade_printed
    assert res.adaptation_source.startswith("simulation")
    np.testing.assert_allclose(res.adaptation_traj["K_e_hat"], adaptive.K_e_hat)


def test_figures_draw_the_result_arrays(analysis):
    from hsea_analysis.plots import lmi as plots

    figs = plots.figures(analysis)
    slugs = [f.slug for f in figs]
    assert slugs == ["lmi-decay-rate-vs-k1", "lmi-robust-K_e", "lmi-excitation"]
    ax = figs[0][2].axes[0]
    lmi_line = [ln for ln in ax.get_lines() if ln.get_label().startswith("LMI")][0]
    np.testing.assert_array_equal(lmi_line.get_ydata(), analysis.k1_sweep["lmi"])
    ax2 = figs[1][2].axes[0]
    np.testing.assert_array_equal(ax2.get_lines()[0].get_ydata(), analysis.abscissa_grid)


def test_ideal_loop_steady_state_force_error_vanishes_with_x_e():
    """Theorem 1 with x_r = x_e + F_r/K_es (28): E = 0 at steady state even for x_e != 0."""
    A0, AK, AB, Bu = lmi.ideal_loop_matrices(P0)
    K_s, K_t = P0.plant.K_s, P0.impedance.K_t
    for K_e, x_e, F_r in ((1e4, 0.02, 80.0), (3e5, -0.01, 150.0)):
        A = A0 + K_e * AK + 200.0 * AB
        K_es = K_e * K_s / (K_e + K_s)
        x_r = x_e + F_r / K_es
        xs = -np.linalg.solve(A, Bu @ np.array([F_r, x_r, K_e * x_e]))
        E = F_r - K_s * (x_r + xs[0] - xs[2])
        assert abs(E) < 1e-9 * F_r
        # the general steady state E = K_t/(K_t+K_es) (F_r - K_es x_r + K_es x_e)
        x_r2 = x_r + 0.003
        xs2 = -np.linalg.solve(A, Bu @ np.array([F_r, x_r2, K_e * x_e]))
        E2 = F_r - K_s * (x_r2 + xs2[0] - xs2[2])
        assert E2 == pytest.approx(K_t / (K_t + K_es) * (F_r - K_es * x_r2 + K_es * x_e),
                                   rel=1e-9)


def test_stated_rate_is_read_from_the_transcription(analysis, monkeypatch):
    """paper_decay_rate follows pe.eq17_lambda; a changed printed rate flips the verdict."""
    import sympy as sp

    from hsea_analysis.symbolic import paper_eqs as pe
    from hsea_analysis.symbolic import symbols as S

    g = P0.drc
    assert _paper_rates(P0)["loop_rates"] == pytest.approx([g.k1, g.k2, g.k3], rel=1e-12)
    monkeypatch.setattr(pe, "eq17_lambda", sp.Min(2 * S.k1, S.k3))
    forms = _paper_rates(P0)
    assert forms["lambda"] == pytest.approx(min(2 * g.k1, g.k3), rel=1e-12)
    res = dataclasses.replace(analysis, paper_rate=forms["lambda"], paper_forms=forms)
    c = {c.id: c for c in res.checks()}
    assert c["prop1-decay-rate"].verdict == "erratum"
    assert "overstates" in c["prop1-decay-rate"].consequence
    assert c["prop1-v3-rate"].verdict == "erratum"


def test_pe_verdict_follows_the_regressor(analysis):
    """A two-frequency regressor is PE (closed-form Gramian); a constant one is not."""
    from scipy.integrate import solve_ivp

    a, b, w = 1.0, 1.0, 50.0
    G = np.array(analysis.gains["adaptation_gain"])
    t = np.linspace(0, 4, 8001)

    def run(ph_fun):
        sol = solve_ivp(lambda tt, th: -G * ph_fun(tt) * (ph_fun(tt) @ th), (0, 4), [1.0, 1.0],
                        t_eval=t, rtol=1e-10, atol=1e-14, max_step=1e-3)
        phi = np.array([ph_fun(tt) for tt in t])
        traj = {"t": t, "phi": phi, "theta_tilde": sol.y.T, "K_e_hat": sol.y[0] + 5.0,
                "B_e_hat": sol.y[1] + 7.0}
        ex = lmi.excitation(t, phi, 1.0)
        rates = lmi.adaptation_rates(t, phi, sol.y.T, G, 1.0)
        res = dataclasses.replace(analysis, excitation=ex, rates=rates, adaptation_traj=traj,
                                  adaptation_source="test regressor")
        return {c.id: c for c in res.checks()}["prop2-pe-on-run"]

    c = run(lambda tt: np.array([a, b * math.sin(w * tt)]))
    assert c.verdict == "confirmed"
    # last window [3, 4] s: the weighted Gramian G^1/2 R G^1/2 with R from the closed form
    s0, e0 = 3.0, 4.0
    m12 = a * b * (math.cos(w * s0) - math.cos(w * e0)) / w
    m22 = b * b * (0.5 - (math.sin(2 * w * e0) - math.sin(2 * w * s0)) / (4 * w))
    R = np.array([[a * a, m12], [m12, m22]])
    Gh = np.diag(np.sqrt(G))
    ev = np.linalg.eigvalsh(Gh @ R @ Gh)
    assert c.extra["gramian_ratio_last_window"] == pytest.approx(ev[0] / ev[1], rel=1e-4)
    c0 = run(lambda tt: np.array([a, b]))
    assert c0.verdict == "not-reproduced"
    assert c0.extra["gramian_ratio_last_window"] < 1e-10


def test_inaccurate_infeasibility_is_not_a_proof():
    import cvxpy as cp

    A = -np.eye(2)
    sc = lmi.diagonal_scaling([A])
    c = _finish("CLARABEL", cp.INFEASIBLE_INACCURATE, None, [A], [A], 0.0, 0.0, 1e-5, sc,
                    lambda P: P)
    assert c.status == "solver_failed" and not c.feasible
    c2 = _finish("CLARABEL", cp.INFEASIBLE, None, [A], [A], 0.0, 0.0, 1e-5, sc, lambda P: P)
    assert c2.status == "infeasible"


def test_K_range_covers_extreme_stiffness():
    """K_e = 1e13 N/m (valid but extreme): analyse widens its K_e range and certifies it."""
    p = P0.replace("environment", K_e=1e13)
    res = lmi.analyse(p, k1_values=[100.0])
    assert res.K_range == (1e2, 1e14)
    ra = res.robust_affine
    assert ra.tried_max == (1e2, 1e14)
    # the ideal loop is stable at K_e = 1e13 (eigenvalues, independently of the LMI)
    A = lmi.ideal_loop_A(p, 1e13, p.environment.B_e)
    stable = np.max(np.linalg.eigvals(A).real) < 0
    assert stable == ra.pointwise_stable
    c = {c.id: c for c in res.checks()}["thm1-robust-stability"]
    if ra.interval is not None and ra.interval[0] <= 1e13 <= ra.interval[1]:
        assert "K_e" in c.consequence.split("covering")[1]
    np.testing.assert_allclose(
        res.abscissa_grid[-1], lmi.spectral_abscissa(lmi.ideal_loop_A(p, 1e14, p.environment.B_e)),
        rtol=1e-12)
    # K_e_rigid alone also widens the range; the minimum span [1e2, 1e9] stays
    assert _K_range_for(P0.replace("environment", K_e_rigid=1e13), None) == (1e2, 1e14)
    assert _K_range_for(P0, None) == (1e2, 1e9)
    assert _K_range_for(P0, (1e3, 1e5)) == (1e3, 1e5)
    assert _K_range_for(p, (1e3, 1e5)) == (1e3, 1e14)
