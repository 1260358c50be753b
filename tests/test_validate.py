"""Tests of the linear-against-nonlinear validation (hsea_analysis.validation)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hsea_analysis import linear as lin
from hsea_analysis import validation as v
from hsea_analysis.model.reference import REF_PAPER
from hsea_analysis.params import paper_params
from hsea_analysis.sim import scenario_setup, simulate, simulate_batch
from hsea_analysis.validation import analysis as va
from hsea_analysis.validation import claims as vc


@pytest.fixture(scope="module")
def p():
    return paper_params()


# ------------------------------------------------------------------ least-squares sine fit


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fit_sine_recovers_amplitude_phase_offset(seed):
    rng = np.random.default_rng(seed)
    amp, ph, c0 = rng.uniform(0.1, 10), rng.uniform(-math.pi, math.pi), rng.uniform(-5, 5)
    w = rng.uniform(0.3, 30)
    # a window that is NOT an integer number of periods and does not start at t = 0
    t = np.linspace(3.7, 3.7 + 2.3 * 2 * math.pi / w, 777)
    y = c0 + amp * np.sin(w * t + ph)
    p_, off, rms = v.fit_sine(t, y, w)
    assert abs(abs(p_) - amp) <= 1e-10 * amp
    assert abs(np.angle(p_ * np.exp(-1j * ph))) <= 1e-10
    assert abs(off - c0) <= 1e-10 * max(1, abs(c0))
    assert rms <= 1e-10 * amp


def test_fit_sine_rejects_bad_input():
    with pytest.raises(ValueError, match="omega"):
        v.fit_sine(np.arange(10.0), np.arange(10.0), 0.0)
    with pytest.raises(ValueError, match="same length"):
        v.fit_sine(np.arange(10.0), np.arange(9.0), 1.0)


# ------------------------------------------------------------------ formula (34)


def test_ess_formula_matches_symbolic_derivation(p):
    """Corrected (34) against sympy's E(s -> 0) of the ideal loop, at random points."""
    import sympy as sp

    from hsea_analysis.symbolic import derive_impedance_loop
    from hsea_analysis.symbolic import symbols as S

    e = derive_impedance_loop().e_ss
    f = sp.lambdify((S.F_r, S.X_r, S.X_e, S.K_e, S.K_s, S.K_t), e, "numpy")
    rng = np.random.default_rng(7)
    for _ in range(20):
        K_e, K_h = rng.uniform(1e3, 1e6, 2)
        F, xe = rng.uniform(10, 200), rng.uniform(-0.01, 0.01)
        pp = p.replace("environment", x_e=xe)
        Ks, Kt = p.plant.K_s, p.impedance.K_t
        x_r = xe + F / (K_h * Ks / (K_h + Ks))
        ref = f(F, x_r, xe, K_e, Ks, Kt)
        got = v.ess_formula(pp, K_e, K_h, F_r=F)
        assert abs(got - ref) <= 1e-9 * max(1.0, abs(ref))
    # random K_s, K_t too (the formula must not rely on the paper's values)
    for _ in range(10):
        K_e, K_h, Ks, Kt = rng.uniform(1e3, 1e6, 4)
        F, xe = rng.uniform(10, 200), rng.uniform(-0.01, 0.01)
        pp = (p.replace("environment", x_e=xe).replace("plant", K_s=Ks)
              .replace("impedance", K_t=Kt))
        x_r = xe + F / (K_h * Ks / (K_h + Ks))
        ref = f(F, x_r, xe, K_e, Ks, Kt)
        assert abs(v.ess_formula(pp, K_e, K_h, F_r=F) - ref) <= 1e-9 * max(1.0, abs(ref))
    # the printed form differs by -2 K_es x_e K_t/(K_t + K_es)
    K_e, xe = 2e4, 0.01
    pp = p.replace("environment", x_e=xe)
    Kes = K_e * p.plant.K_s / (K_e + p.plant.K_s)
    d = v.ess_formula_printed(pp, K_e) - v.ess_formula(pp, K_e)
    assert d == pytest.approx(-2 * Kes * xe * p.impedance.K_t / (p.impedance.K_t + Kes), rel=1e-12)


def test_ess_formula_printed_matches_paper_eqs(p):
    """ess_formula_printed against the transcription pe.eq34_e_ss (with (28), (29)) at random
    points."""
    import sympy as sp

    from hsea_analysis.symbolic import paper_eqs as pe
    from hsea_analysis.symbolic import symbols as S

    Kh = sp.Symbol("K_e_hat", positive=True)
    e = pe.eq34_e_ss.subs(S.x_r, S.x_e + S.F_r / (Kh * S.K_s / (Kh + S.K_s))).subs(
        S.K_es, pe.eq29_K_es)
    f = sp.lambdify((S.F_r, S.x_e, S.K_e, Kh, S.K_s, S.K_t), e, "numpy")
    rng = np.random.default_rng(34)
    for _ in range(20):
        K_e, K_h, Ks, Kt = rng.uniform(1e3, 1e6, 4)
        F, xe = rng.uniform(10, 200), rng.uniform(-0.01, 0.01)
        pp = (p.replace("environment", x_e=xe).replace("plant", K_s=Ks)
              .replace("impedance", K_t=Kt))
        ref = f(F, xe, K_e, K_h, Ks, Kt)
        got = v.ess_formula_printed(pp, K_e, K_h, F_r=F)
        assert abs(got - ref) <= 1e-9 * max(1.0, abs(ref))


def test_simulated_ess_agrees_with_formula(p):
    """C1 (continuous), estimate frozen at a wrong K_e_hat: mean |E| of the last second vs (34).

    Tolerance 1e-3 relative: the slowest closed-loop mode decays at ~1.4 1/s, so 4.5 s after
    the ramp its residue is ~1e-3 of the ramp transient (~ 1 N), i.e. ~1e-5 of e_ss ~ 1-5 N; the
    disturbance d1 leaves ~1e-5 N (the exact case below).  A 0.1 % error in K_es would already
    change e_ss by more than the tolerance.
    """
    K = np.array([8e3, 3e4, 2e5, 1e6])
    Kh = p.adaptation.K_e_hat0
    z = np.zeros(K.size)
    b = simulate_batch(p, "C1", "adaptive", continuous=True, t_final=8.0,
                       values={"K_e": K, "gain_K": z, "gain_B": z}, K_e_hat0=Kh,
                       B_e_hat0=p.environment.B_e)
    assert np.all(b.status == 0)
    pred = v.ess_formula(p, K, Kh)
    assert np.all(np.abs(pred) > 1.0)  # a case where (34) predicts a non-zero error
    rel = np.abs(b.metrics["mean_abs_E_last_s"] - np.abs(pred)) / np.abs(pred)
    assert np.max(rel) <= 1e-3
    # the exact estimate: (34) predicts 0; the simulator's residual is the d1 ripple
    b0 = simulate_batch(p, "C1", "known", continuous=True, t_final=8.0, values={"K_e": K})
    assert np.max(b0.metrics["mean_abs_E_last_s"]) <= 1e-3 * p.reference.F_max


# ------------------------------------------------------------------ own loop = simulator


@pytest.mark.parametrize("ctrl,cont", [("C1", True), ("C2", False)])
def test_custom_loop_reproduces_simulate(p, ctrl, cont):
    """run_logged on the paper's ramp is simulate()'s run (the one compiled loop): bitwise."""
    P, X0 = scenario_setup(p, "adaptive")
    _ts, logs, S = v.run_logged(p, ctrl, P, X0, kind=REF_PAPER, rp=np.zeros(4), t_final=1.0,
                                continuous=cont)
    r = simulate(p, ctrl, "adaptive", continuous=cont, t_final=1.0)
    assert S[0] == 0
    assert np.array_equal(logs[0][:, 0], r.F_s)
    assert np.array_equal(logs[0][:, 1], r.x[:, 1])


def test_kernel_references_match_closed_forms(p):
    """The packed sine and septic-step references against numpy closed forms / polyval."""
    from hsea_analysis.model.layout import pack
    from hsea_analysis.model.reference import (
        REF_SINE,
        REF_STEP,
        reference_samples,
        set_reference,
    )

    t = np.linspace(0.0, 3.0, 301)
    F0, a, w = 20.0, 3.0, 7.0
    got = reference_samples(t, set_reference(pack(p), REF_SINE, (F0, a, w)))
    want = np.stack([F0 + a * np.sin(w * t), a * w * np.cos(w * t),
                     -a * w ** 2 * np.sin(w * t), -a * w ** 3 * np.cos(w * t)], 1)
    assert np.max(np.abs(got - want)) <= 1e-12 * a * w ** 3
    dF, t0, T = 5.0, 0.4, 1.3
    got = reference_samples(t, set_reference(pack(p), REF_STEP, (F0, dF, t0, T)))
    # the monomial form of the smoothstep and its derivatives (numpy Polynomial)
    tau = np.clip((t - t0) / T, 0.0, 1.0)
    inside = (t > t0) & (t < t0 + T)
    c = np.polynomial.Polynomial([0, 0, 0, 0, 35.0, -84.0, 70.0, -20.0])
    want = np.stack([F0 + dF * c(tau)] + [np.where(inside, dF * c.deriv(k)(tau) / T ** k, 0.0)
                                          for k in (1, 2, 3)], 1)
    for k in range(4):
        assert np.max(np.abs(got[:, k] - want[:, k])) <= 1e-12 * (F0 + dF) / T ** k


# ------------------------------------------------------------------ linearisation


@pytest.mark.parametrize("ctrl", ["C1", "C2"])
def test_full_order_matches_frequency_module(p, ctrl):
    """validation's loop (generated Jacobians) against the frequency study's former central
    differences of the same closed loop (tests/oracles/fd_linearize.py)."""
    from oracles.fd_linearize import numeric_full_order

    L = v.linear_loop(p, ctrl, 50.0)
    nf = numeric_full_order(p, ctrl, p.environment.K_e, p.environment.B_e, F_op=50.0,
                            x_cyl=L.x_op[1])
    A = nf.A_cl[0]
    assert np.max(np.abs(A - L.A)) <= 1e-7 * np.max(np.abs(A))


def test_full_order_c1_matches_ideal_loop_at_low_frequency(p):
    from hsea_analysis.frequency import ideal_loop

    w = np.array([0.01, 0.3, 3.0])
    H = v.linear_loop(p, "C1", 50.0).frequency_response(w)[:, 0]
    Hi = ideal_loop(p, p.environment.K_e, p.environment.B_e).Fs_Fr.response(w[None, :])[0]
    assert np.max(np.abs(H - Hi)) <= 1e-4


def test_operating_point_rejects_out_of_stroke(p):
    with pytest.raises(ValueError, match="stroke"):
        v.operating_point(p, "C1", 1e4)


# ------------------------------------------------------------------ empirical response


def test_empirical_response_low_frequency_equals_dc_gain(p):
    """At 0.2 rad/s the measured |F_s/F_r| equals the linear DC gain 1 (x_r exact, (28))."""
    fr = v.empirical_frequency_response(p, "C1", continuous=True, omega=[0.2, 5.0],
                                        min_window=1.0)
    assert np.all(fr.status == 0)
    assert abs(fr.H_sim[0] - 1.0) <= 2e-3
    # and at every frequency the simulator matches the full-order linearisation closely
    assert np.max(np.abs(fr.H_sim - fr.H_full) / np.abs(fr.H_full)) <= 1e-4


def test_sampled_step_matches_discrete_linearisation(p):
    """C2 at 1 kHz (a D_p where its loop is stable): simulator vs the ZOH/Euler linear model."""
    D = 0.076 * p.plant.D_p
    st = v.step_comparison(p, "C2", continuous=False, t_final=3.0, D_p=D)
    m = st.metrics()
    assert m["max_diff_full_order_over_step"] <= 1e-3
    # the PID inner loop is far from Proposition 1's x_cyl = x_c: the ideal loop is off
    assert m["max_diff_ideal_over_step"] > 0.1


# ------------------------------------------------------------------ verdicts


@pytest.fixture(scope="module")
def small_ess(p):
    return {x: v.ess_sweep(p, "C1", continuous=True, n=4, t_final=8.0, residual_cases=False,
                           sign_points=2, x_e_offset=x) for x in (0.01, 0.0)}


def test_ess_sweep_rows_and_signs(small_ess, p):
    sw = small_ess[0.01]
    rows = sw.rows("wrong_estimate")
    assert len(rows) == 4 and all(r["status"] == 0 for r in rows)
    for r in rows:
        if math.isfinite(r["rel_diff"]):
            assert abs(r["rel_diff"]) <= 1e-3
    # the signed error of single runs has the sign (34) predicts
    for s in sw.signs:
        assert np.sign(s["mean_E_sim_N"]) == np.sign(s["e_ss_formula_N"])
        assert s["mean_abs_E_sim_N"] == pytest.approx(s["batch_mean_abs_E_N"], rel=1e-9)


def test_printed_eq34_verdict_follows_the_computation(small_ess, p):
    """x_e != 0: the printed (34) is an erratum; x_e = 0: the two forms coincide, so the
    simulator cannot decide ('untestable'), and the consequence does not call the sign wrong."""
    def verdict(sw):
        a = v.ValidationAnalysis(p, {"C1 continuous": sw}, {}, {}, [], math.nan, math.nan)
        return vc._check_ess_printed(a), vc._check_ess(a)

    pr, ok = verdict(small_ess[0.01])
    assert pr.verdict == "erratum" and "is wrong" in pr.consequence
    assert ok.verdict == "confirmed"
    pr0, _ = verdict(small_ess[0.0])
    assert pr0.verdict == "untestable"
    assert "wrong" not in pr0.consequence and "Not decided" in pr0.consequence


def test_finite_difference_model_matches_analytic_linearisation(p):
    """validation's former finite-difference model (tests/oracles) vs the generated Jacobians,
    continuous and sampled as the simulator (ZOH on w_p, Euler controller)."""
    from oracles.validation_fd_model import full_order_model

    from hsea_analysis.validation._common import sampled_response

    w = np.geomspace(0.1, 30.0, 6)
    for ctrl, dt, ov in (("C1", 2e-4, {}), ("C2", 1e-3, {"D_p": 0.076 * p.plant.D_p})):
        L = v.linear_loop(p, ctrl, 50.0, **ov)
        assert np.array_equal(L.A, lin.full_order_loop(p, ctrl, F_op=50.0, **ov).A)
        fo = full_order_model(p, ctrl, 50.0, **ov)
        assert np.max(np.abs(L.A - fo.A)) <= 1e-8 * np.max(np.abs(L.A))
        H = L.frequency_response(w)[:, 0]
        assert np.max(np.abs(fo.response(w) - H) / np.abs(H)) <= 1e-5
        M, _ = L.sampled(dt)
        M_fd, _ = fo.discrete(dt)
        assert np.max(np.abs(M - M_fd)) <= 1e-7 * np.max(np.abs(M))
        Hd = sampled_response(L, w, dt)
        assert np.max(np.abs(fo.discrete_response(w, dt) - Hd) / np.abs(Hd)) <= 1e-5


def test_linear_loop_rejects_what_it_does_not_linearise(p):
    with pytest.raises(ValueError, match="C1 and C2"):
        v.linear_loop(p, "C4", 50.0)
    with pytest.raises(ValueError, match="F_div"):
        v.linear_loop(p, "C1", 50.0, F_div=1e5)


def test_c1_continuous_loop_is_amplitude_independent(p):
    """The DRC cancels the hydraulic nonlinearity exactly (alpha, beta, phi all scale with the
    bulk modulus, so even the plant/controller mismatch leaves a linear loop): a 40 N sine gives
    the same F_s/F_r as a 1 N one, to rounding."""
    w = [1.0, 20.0]
    small = v.empirical_frequency_response(p, "C1", omega=w, min_window=1.0)
    big = v.empirical_frequency_response(p, "C1", omega=w, min_window=1.0, amplitude=40.0)
    assert np.max(np.abs(big.H_sim / small.H_sim - 1.0)) <= 1e-9


# ------------------------------------------------------------------ out-of-stroke F_max


@pytest.fixture(scope="module")
def big_force(p):
    """A valid file whose F_max = 1000 N would push the piston far beyond the stroke."""
    pb = p.replace("reference", F_max=1000.0)
    return pb, v.analyse(pb, n_K_e=4, t_final_ess=8.0, omega=[0.5, 5.0], with_c2=False,
                         K_e_extra=())


def test_analyse_completes_with_an_out_of_stroke_F_max(big_force, p):
    pb, a = big_force
    env, pl = pb.environment, pb.plant
    # operating point clamped to half the stroke: x_cyl = F0 (1/K_e + 1/K_s) = x_lim1/2
    assert a.F0 * (1 / env.K_e + 1 / pl.K_s) == pytest.approx(0.5 * pl.x_lim1, rel=1e-12)
    assert a.steps["C1 continuous"].F0 == a.F0
    # e_ss force halved until the sweep fits; (34) is then tested at that force
    assert a.ess_F_r == pytest.approx(1000.0 / 2 ** round(math.log2(1000.0 / a.ess_F_r)))
    assert a.ess_F_r < 1000.0
    sw = a.ess["C1 continuous"]
    assert np.all(sw.cases["wrong_estimate"]["status"] == 0)
    assert any("F0 =" in n for n in a.notes) and any("e_ss sweeps use" in n for n in a.notes)
    cs = {c.id: c for c in a.checks()}
    assert cs["val-ess-eq34"].verdict == "confirmed"
    assert cs["val-ess-eq34-printed-xe"].verdict == "erratum"
    s = a.summary()
    assert s["operating_point_F0_N"] == a.F0 and s["e_ss_reference_force_N"] == a.ess_F_r
    # the paper's file is not clamped
    assert va._operating_force(p) == (0.5 * p.reference.F_max, None)
    assert va._ess_params(p, 0.7) == (p, None)


def test_validation_consequences_follow_the_numbers(big_force):
    import dataclasses as dc

    _, a = big_force
    c = vc._check_prop1(a)
    assert a.c1_sampled_rho >= 1.0 and "diverges" in c.consequence
    c_stable = vc._check_prop1(dc.replace(a, c1_sampled_rho=0.5))
    assert c_stable.verdict == c.verdict
    assert "diverges" not in c_stable.consequence and "keeps it stable" in c_stable.consequence
    # 0.5 and 5 rad/s lie below the loop's resonance: no peak claimed
    f = vc._check_freq(a)
    rows = a.freq["C1 continuous"].rows()
    rise = max(r["mag_db_sim"] for r in rows) - rows[0]["mag_db_sim"]
    assert ("no resonance peak" in f.consequence) == (rise <= 1.0)


def test_the_ess_checks_judge_one_model_each(big_force):
    """val-ess-eq34 is the continuous C1 sweep, val-ess-eq34-c1-sampled the sweep's runs at
    run.dt (confirmed iff every run completes within the tolerance), val-ess-eq34-c2-sampled
    is untestable without a C2 sweep; an independent single run at run.dt agrees with the
    completion count."""
    from hsea_analysis.model.layout import idx
    from hsea_analysis.sim.run import run_custom
    from hsea_analysis.validation.study import ESS_REL_TOL

    pb, a = big_force
    cs = {c.id: c for c in a.checks()}
    sw = a.ess["C1 continuous"]
    lab = f"wrong_estimate_sampled_dt={pb.run.dt:g}"
    w = sw.worst(lab)
    holds = w["n_ok"] == w["n"] and w["max_abs_rel_diff"] <= ESS_REL_TOL
    assert cs["val-ess-eq34-c1-sampled"].verdict == ("confirmed" if holds else "not-reproduced")
    assert f"{w['n_ok']}/{w['n']} runs complete" in cs["val-ess-eq34-c1-sampled"].evidence
    assert "sampled_dt" not in cs["val-ess-eq34"].evidence
    assert cs["val-ess-eq34-c2-sampled"].verdict == "untestable"
    p_ess = pb.replace("reference", F_max=a.ess_F_r) if a.ess_F_r != pb.reference.F_max else pb
    K0 = float(sw.K_e[0])
    P, X0 = scenario_setup(p_ess, "adaptive", K_e=K0, K_e_hat0=sw.cases[lab]["K_e_hat"][0],
                           B_e_hat0=p_ess.environment.B_e)
    P[idx("gain_K")] = P[idx("gain_B")] = 0.0
    _, _, S = run_custom(p_ess, "C1", P, X0, t_final=sw.t_final, continuous=False)
    assert bool(S[0] == 0) is bool(sw.cases[lab]["status"][0] == 0)


def test_untestable_claims_match_the_real_checks(big_force):
    _, a = big_force
    assert {c.id: (c.equations, c.claim) for c in a.checks()} == vc._CLAIMS


def test_no_room_in_the_stroke_gives_untestable_checks_not_an_exception(p):
    from hsea_analysis.plots import validation as pv

    pb = p.replace("environment", x_e=0.8 * p.plant.x_lim1)
    a = v.analyse(pb, n_K_e=4, omega=[1.0], with_c2=False, K_e_extra=())
    cs = a.checks()
    assert [c.id for c in cs] == list(vc._CLAIMS)
    assert all(c.verdict == "untestable" and "stroke" in c.evidence for c in cs)
    assert a.summary()["e_ss"] == [] and pv.figures(a) == []


def test_amplitude_dependence_at_rounding_level_is_not_printed_as_digits():
    """A change of the fitted response below the rounding floor reads as such (its digits move
    with the order of floating-point operations); above it, the number is printed."""
    from hsea_analysis.validation.claims import ROUNDOFF_FLOOR, _at_most

    assert _at_most(2.2e-13, "dB") == f"less than {ROUNDOFF_FLOOR:g} dB (rounding)"
    assert _at_most(0.013, "deg") == "at most 0.013 deg"
    assert _at_most(ROUNDOFF_FLOOR, "dB").startswith("at most")
