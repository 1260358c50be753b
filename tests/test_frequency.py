"""Tests of hsea_analysis.frequency against python-control, closed forms and the symbolic ledger."""

from __future__ import annotations

import dataclasses
import math
import warnings

import control as ct
import numpy as np
import pytest
from oracles.fd_linearize import numeric_full_order, pid_full_order, sample_full_order

from hsea_analysis import frequency as fr
from hsea_analysis import paper_params
from hsea_analysis.frequency.ideal import _static_force_error
from hsea_analysis.frequency.polys import _asymptotically_stable, _dominant
from hsea_analysis.frequency.stability_margins import _grid
from hsea_analysis.frequency.sweeps import _tustin_filter

RTOL = 1e-8


@pytest.fixture(scope="module")
def params():
    return paper_params()


@pytest.fixture(scope="module")
def sweep(params):
    # >= 200 log-spaced K_e over 1e2..1e9 and three B_e values (the default sweep)
    return fr.ideal_sweep(params)


def _rel(a, b):
    if (np.isinf(a) and np.isinf(b) and np.sign(a) == np.sign(b)) or (np.isnan(a) and np.isnan(b)):
        return 0.0
    return abs(a - b) / max(abs(b), 1e-300)


# ----------------------------------------------------------------------------- ideal loop


def test_sweep_size(sweep):
    K = np.unique(sweep.loop.K_e)
    assert K.size >= 200 and K.min() <= 1e2 * (1 + 1e-12) and K.max() >= 1e9 * (1 - 1e-12)
    assert np.unique(sweep.loop.B_e).size >= 3


def test_transfer_functions_closed_form(params, sweep):
    """The batched polynomials equal the block-diagram algebra of (25)-(31) at random s."""
    rng = np.random.default_rng(0)
    m, Ks = params.plant.m_load, params.plant.K_s
    imp = params.impedance
    idx = rng.choice(sweep.loop.K_e.size, 12, replace=False)
    w = rng.uniform(0.1, 300.0, 12)
    for i, wi in zip(idx, w):
        s = 1j * wi
        Ke, Be = sweep.loop.K_e[i], sweep.loop.B_e[i]
        Ze = m * s**2 + Be * s + Ke
        Zt = imp.M_t * s**2 + imp.B_t * s + imp.K_t
        G = Ze * Ks / (Ze + Ks)
        Kes = Ke * Ks / (Ke + Ks)
        # solve the loop directly: F_s = G (F_r/Kes + E/Zt), E = F_r - F_s, with F_r = 1
        Fs = G * (1 / Kes + 1 / Zt) / (1 + G / Zt)
        rows = np.array([i])
        ws = np.array([wi])
        assert sweep.loop.L.response(ws, rows)[0] == pytest.approx(G / Zt, rel=1e-12)
        assert sweep.loop.S.response(ws, rows)[0] == pytest.approx(1 / (1 + G / Zt), rel=1e-12)
        assert sweep.loop.Fs_Fr.response(ws, rows)[0] == pytest.approx(Fs, rel=1e-12)
        assert sweep.loop.E_Fr.response(ws, rows)[0] == pytest.approx(1 - Fs, rel=1e-9, abs=1e-12)


def test_steady_state_error_is_zero(params, sweep):
    """E/F_r vanishes at s = 0 under (28)-(29) (Theorem 1's e_ss = 0), and not for a wrong K_es."""
    Ks = params.plant.K_s
    scale = sweep.loop.K_e * Ks + sweep.loop.K_es_hat * Ks
    assert np.all(np.abs(sweep.loop.E_Fr.num[:, -1]) <= 1e-12 * scale * params.impedance.K_t)
    wrong = fr.ideal_loop(params, sweep.loop.K_e[:5], sweep.loop.B_e[:5],
                          K_es_hat=0.9 * sweep.loop.K_es_hat[:5])
    e0 = wrong.E_Fr.response(np.zeros(5), rows=np.arange(5))
    # closed form with x_r = F_r/K_h: e_ss = K_t/(K_t + K_es) (1 - K_es/K_h)
    Kes = sweep.loop.K_es_hat[:5]
    K_t = params.impedance.K_t
    np.testing.assert_allclose(e0.real, K_t / (K_t + Kes) * (1 - 1 / 0.9), rtol=1e-9)


def test_frequency_response_matches_control(sweep):
    w = np.geomspace(1e-2, 1e5, 300)
    idx = np.arange(0, sweep.loop.K_e.size, 7)
    ours = sweep.loop.L.response(np.broadcast_to(w, (idx.size, w.size)).copy(), rows=idx)
    for k, i in enumerate(idx):
        resp = ct.frequency_response(sweep.loop.L.to_control(i), w)
        ref = resp.magnitude * np.exp(1j * resp.phase)
        np.testing.assert_allclose(ours[k], ref, rtol=RTOL)


def test_margins_match_control_everywhere(sweep):
    """gm, pm, sm and their frequencies agree with control.stability_margins at every point."""
    mg = sweep.margins
    worst = 0.0
    for i in range(sweep.loop.K_e.size):
        gm, pm, sm, wpc, wgc, wms = ct.stability_margins(sweep.loop.L.to_control(i))
        for a, b in ((mg.gm[i], gm), (mg.pm[i], pm), (mg.sm[i], sm), (mg.wpc[i], wpc),
                     (mg.wgc[i], wgc)):
            e = _rel(a, b)
            worst = max(worst, e)
            assert e <= RTOL, (i, sweep.loop.K_e[i], sweep.loop.B_e[i], a, b)
        # the frequency of a flat minimum is conditioned as sqrt(eps)
        assert _rel(mg.wms[i], wms) <= 1e-6
    assert worst <= RTOL


def test_bandwidth_matches_control(sweep):
    for i in range(0, sweep.loop.K_e.size, 5):
        assert _rel(sweep.bandwidth[i], ct.bandwidth(sweep.loop.T.to_control(i))) <= RTOL


def test_disk_margin_matches_control_on_grid(sweep):
    """python-control evaluates disk margins on a grid: ours (refined) is <= its grid value and
    equal to it on a dense grid around the peak."""
    for i in range(0, sweep.loop.K_e.size, 61):
        L = sweep.loop.L.to_control(i)
        w0 = sweep.margins.w_disk[i]
        grid = np.concatenate([np.geomspace(1e-2, 1e5, 2000),
                               w0 * (1 + np.linspace(-1e-4, 1e-4, 201))])
        grid = np.sort(grid)
        dm, dgm, dpm = ct.disk_margins(L, grid, skew=0.0)
        assert sweep.margins.disk_margin[i] <= dm * (1 + 1e-12)
        assert sweep.margins.disk_margin[i] == pytest.approx(dm, rel=1e-7)
        assert sweep.margins.disk_phase_margin_deg[i] == pytest.approx(dpm, rel=1e-6)


def test_poles_and_routh_agree(sweep, params):
    p = sweep.poles
    stable_poles = p.real.max(axis=1) < 0
    np.testing.assert_array_equal(sweep.routh, stable_poles)
    # poles are the roots of Z_t Z_e + K_s (Z_t + Z_e): residual check
    m, Ks, imp = params.plant.m_load, params.plant.K_s, params.impedance
    for i in range(0, p.shape[0], 50):
        s = p[i]
        Ze = m * s**2 + sweep.loop.B_e[i] * s + sweep.loop.K_e[i]
        Zt = imp.M_t * s**2 + imp.B_t * s + imp.K_t
        scale = np.abs(Zt * Ze) + Ks * (np.abs(Zt) + np.abs(Ze))
        assert np.all(np.abs(Zt * Ze + Ks * (Zt + Ze)) <= 1e-9 * scale)
        np.testing.assert_allclose(np.sort_complex(s), np.sort_complex(
            ct.poles(ct.feedback(sweep.loop.L.to_control(i)))), rtol=1e-7)


def test_batched_margin_rows_equal_each_sweep_alone(params):
    """ideal_margin_rows builds the loops of many parameter sets in one batch; each row's margin
    columns must be bitwise those of its own ideal_sweep (one-point sweeps and a default grid),
    and the batched verdict must be the sweep's _check_margins verdict."""
    from hsea_analysis.frequency.claims import _low_margins, _margins_hold
    from hsea_analysis.frequency.sweeps import _extremes, ideal_margin_rows

    rng = np.random.default_rng(3)
    sweeps = [(params, None, None)]
    for _ in range(40):
        f = np.exp(rng.normal(0.0, 0.6, 7))
        q = params.replace("plant", m_load=params.plant.m_load * f[0],
                           K_s=params.plant.K_s * f[1])
        q = q.replace("impedance", M_t=params.impedance.M_t * f[2],
                      B_t=params.impedance.B_t * f[3], K_t=params.impedance.K_t * f[4])
        K, B = params.environment.K_e * f[5], params.environment.B_e * f[6] * (rng.random() > 0.2)
        sweeps.append((q, np.array([K]), np.array([B])))
    batched = ideal_margin_rows(sweeps)
    assert len(batched) == len(sweeps)
    verdicts = set()
    for (p, K, B), rows in zip(sweeps, batched):
        alone = fr.ideal_sweep(p, K_e=K, B_e_values=B).rows
        assert len(rows) == len(alone) >= 1
        for r, a in zip(rows, alone):
            assert r == {k: a[k] for k in r}          # same values, bit for bit (None for None)
        verdicts.add(_margins_hold(rows))
        assert _margins_hold(rows) == (not any(_low_margins(_extremes(alone))))
    assert verdicts == {True, False}                    # both verdicts exercised


def test_routh_detects_instability():
    # s^4 + s^3 + s^2 + 2 s + 1 has roots in the right half plane; (s+1)^4 does not
    bad = np.array([[1.0, 1.0, 1.0, 2.0, 1.0]])
    good = np.array([[1.0, 4.0, 6.0, 4.0, 1.0]])
    assert not fr.routh_stable(bad)[0] and np.roots(bad[0]).real.max() > 0
    assert fr.routh_stable(good)[0]


def test_routh_agrees_with_symbolic(params, sweep):
    """Compare with hsea_analysis.symbolic.routh_conditions_numeric (a rename fails loudly)."""
    from hsea_analysis.symbolic import routh_conditions_numeric

    imp, pl = params.impedance, params.plant
    for i in range(0, sweep.loop.K_e.size, 3):
        cond = routh_conditions_numeric(float(sweep.loop.K_e[i]), float(sweep.loop.B_e[i]),
                                                 imp.M_t, imp.B_t, imp.K_t, pl.K_s, pl.m_load)
        assert all(float(v) > 0 for v in cond.values()) == bool(sweep.routh[i])
        # the coefficients it reports equal our characteristic polynomial's
        if "a0" in cond:
            assert float(cond["a0"]) == pytest.approx(sweep.loop.char[i, -1], rel=1e-12)


def test_margins_on_known_loop():
    """A textbook loop with a finite gain margin and a single crossover: L = 4/(s+1)^3."""
    L = fr.RationalBatch(np.array([[0.0, 0.0, 0.0, 4.0]]), np.array([[1.0, 3.0, 3.0, 1.0]]))
    mg = fr.margins(L)
    # phase crossover at w = sqrt(3), |L| = 4/8 -> gm = 2
    assert mg.gm[0] == pytest.approx(2.0, rel=1e-12)
    assert mg.wpc[0] == pytest.approx(math.sqrt(3), rel=1e-12)
    wc = math.sqrt(4 ** (2 / 3) - 1)
    assert mg.wgc[0] == pytest.approx(wc, rel=1e-12)
    assert mg.pm[0] == pytest.approx(180 - 3 * math.degrees(math.atan(wc)), rel=1e-12)
    assert mg.delay_margin[0] == pytest.approx(math.radians(mg.pm[0]) / wc, rel=1e-12)


# ----------------------------------------------------------------------------- sampled loop


def _sampled_control_model(params, Ke, Be, dt):
    """The same sampled loop built independently with python-control's c2d.

    Returns the loop as one python-control system (for margins and poles) and a
    function that evaluates it factor by factor (conditioning-safe reference).
    """
    m, Ks, imp = params.plant.m_load, params.plant.K_s, params.impedance
    P = ct.ss([[0, 1], [-(Ke + Ks) / m, -Be / m]], [[0], [Ks / m]], [[-Ks, 0]], [[Ks]])
    Pd = ct.c2d(P, dt, "zoh")
    # spring force sampled at t_k^-: its feed-through acts one sample late
    Pstrict = ct.ss(Pd.A, Pd.B, Pd.C, 0, dt)
    Pm = Pstrict + ct.tf([Pd.D[0, 0]], [1, 0], dt)
    Kd = ct.c2d(ct.tf([1], [imp.M_t, imp.B_t, imp.K_t]), dt, "tustin")

    def evaluate(z):
        # the Tustin filter as the exact bilinear substitution (c2d's tf route loses ~1e-7 near
        # Nyquist); the plant factor from c2d's ZOH state space
        z = np.atleast_1d(z)
        sp = (2 / dt) * (z - 1) / (z + 1)
        filt = 1 / (imp.M_t * sp**2 + imp.B_t * sp + imp.K_t)
        return np.array([Pstrict(zi) + Pd.D[0, 0] / zi for zi in z]) * filt

    return ct.ss(Pm * Kd), evaluate


def test_sampled_loop_matches_control(params, sweep):
    ss = fr.sampled_sweep(params, sweep)
    dt = params.run.dt
    w = np.geomspace(0.1, 0.99 * math.pi / dt, 200)
    for i in range(0, sweep.loop.K_e.size, 90):
        Lc, Leval = _sampled_control_model(params, sweep.loop.K_e[i], sweep.loop.B_e[i], dt)
        ref = Leval(np.exp(1j * w * dt))
        ours = ss.loop.L.response(w, rows=np.full(w.size, i))
        np.testing.assert_allclose(ours, ref, rtol=RTOL)
        z = np.exp(1j * ss.margins.wgc[i] * dt)
        Lz = Leval(z)[0]
        # python-control's own evaluation confirms our crossover and phase margin
        assert abs(Lz) == pytest.approx(1.0, abs=1e-9)
        assert np.remainder(np.angle(Lz, deg=True), 360) - 180 == pytest.approx(
            ss.margins.pm[i], abs=1e-7)
        if np.isfinite(ss.margins.gm[i]):
            L180 = Leval(np.exp(1j * ss.margins.wpc[i] * dt))[0]
            assert abs(L180.imag) <= 1e-9 * abs(L180) and L180.real < 0
            assert 1 / abs(L180) == pytest.approx(ss.margins.gm[i], rel=RTOL)
        # every genuine gain crossover python-control finds is one of ours
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _, _, _, _, wc_pc, _ = ct.stability_margins(Lc, returnall=True)
        for wpc in wc_pc:
            if abs(abs(Leval(np.exp(1j * wpc * dt))[0]) - 1) < 1e-7:
                assert np.min(np.abs(ss.margins.all_wgc[i] - wpc)) <= 1e-6 * wpc
        # closed-loop poles
        np.testing.assert_allclose(np.sort_complex(ss.poles[i]),
                                   np.sort_complex(ct.poles(ct.feedback(Lc))), rtol=1e-7)


def test_sampled_tends_to_continuous(params, sweep):
    """As dt -> 0 the sampled margins converge to the continuous ones (first order in dt)."""
    i = np.array([40])
    K, B = sweep.loop.K_e[i], sweep.loop.B_e[i]
    pm_c = sweep.margins.pm[i][0]
    errs = []
    for dt in (1e-3, 1e-4, 1e-5):
        mg = fr.margins(fr.sampled_loop(params, K, B, dt=dt).L)
        errs.append(abs(mg.pm[0] - pm_c))
    assert errs[2] < errs[1] < errs[0]
    assert errs[1] / errs[2] == pytest.approx(10, rel=0.2)


# ----------------------------------------------------------------------------- passivity


def test_driving_point_impedance_closed_form(params):
    Z = fr.driving_point_impedance(params)
    m, Ks, imp = params.plant.m_load, params.plant.K_s, params.impedance
    w = np.geomspace(1e-2, 1e4, 50)
    z = Z.response(w, rows=np.zeros(w.size, int))
    s = 1j * w
    Zt = imp.M_t * s**2 + imp.B_t * s + imp.K_t
    np.testing.assert_allclose(z, m * s + Ks * Zt / (s * (Zt + Ks)), rtol=1e-12)
    a, b = Ks / s, Zt / s
    # Re Z is tiny beside |Z| ~ m w at high frequency: compare on the scale of |Z|
    np.testing.assert_allclose(z.real, imp.B_t * (Ks / w) ** 2 / np.abs(a + b) ** 2,
                               rtol=1e-9, atol=1e-13 * np.max(np.abs(z)))


def test_coupled_poles_equal_loop_poles(params, sweep):
    """Z_actuator + Z_environment = 0 has the ideal loop's closed-loop poles."""
    Z = fr.driving_point_impedance(params)
    for i in range(0, sweep.loop.K_e.size, 97):
        s = sweep.poles[i]
        num = np.polyval(Z.num[0], s)
        den = np.polyval(Z.den[0], s)
        ze = sweep.loop.B_e[i] + sweep.loop.K_e[i] / s
        assert np.all(np.abs(num / den + ze) <= 1e-6 * (np.abs(num / den) + np.abs(ze)))


def test_passivity_ideal_and_control_ispassive(params):
    pytest.importorskip("cvxopt")  # control.ispassive needs cvxopt
    res = fr.passivity_ideal(params)
    assert res.verdict == "passive" and res.bands == [] and res.stable
    assert res.ispassive is True
    # a negative impedance damping makes the port active: both tests must say so
    bad = dataclasses.replace(params, impedance=dataclasses.replace(params.impedance, B_t=-1.0))
    res_bad = fr.passivity_ideal(bad)
    assert res_bad.verdict == "not passive" and res_bad.ispassive is False


def test_numba_and_numpy_engines_agree(sweep):
    L = sweep.loop.L
    Ln = fr.RationalBatch(L.num, L.den, engine="numpy")
    g = _grid(L)
    h1, d1 = L.response(g, deriv=True)
    h2, d2 = Ln.response(g, deriv=True)
    np.testing.assert_allclose(h1, h2, rtol=1e-12)
    np.testing.assert_allclose(d1, d2, rtol=1e-9, atol=1e-12 * np.nanmax(np.abs(d2)))
    with pytest.raises(ValueError, match="engine"):
        fr.RationalBatch(L.num, L.den, engine="fortran")


# ----------------------------------------------------------------------------- full-order loop


def test_c2_analytic_jacobian_matches_compiled_law(params):
    """Hand Jacobian of plant (8) + C2 == central differences of plant.rhs and the compiled law."""
    for K_e, F, x in ((1e3, 0.0, 0.0), (1e4, 50.0, 0.01), (1e6, 100.0, -0.02)):
        a = pid_full_order(params, [K_e], [200.0], F_op=F, x_cyl=x)
        b = numeric_full_order(params, "C2", K_e, 200.0, F, x)
        # the package's generated loop equals the hand-written analytic one to rounding
        ll = fr.study_loop(params, "C2", K_e, 200.0, F, x)
        np.testing.assert_allclose(ll.A, a.A_cl[0], rtol=0, atol=1e-14 * np.abs(a.A_cl[0]).max())
        for got, want in ((ll.loop_E(), a.L_E), (ll.port_admittance(), a.Y_port)):
            np.testing.assert_allclose(got.A, want.A, rtol=0, atol=1e-14 * np.abs(want.A).max())
            np.testing.assert_array_equal(got.B, want.B)
            np.testing.assert_array_equal(got.C, want.C)
        scale = np.abs(a.A_cl[0]).max(axis=0)  # column scale (the states differ by 1e5 in size)
        assert np.all(np.abs(a.A_cl[0] - b.A_cl[0]) <= 1e-7 * scale)
        np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(a.A_cl[0])),
                                   np.sort_complex(np.linalg.eigvals(b.A_cl[0])), rtol=1e-6)
        ma, mb = fr.margins(a.L_wp), fr.margins(b.L_wp)
        assert ma.pm[0] == pytest.approx(mb.pm[0], rel=1e-6)
        assert ma.gm[0] == pytest.approx(mb.gm[0], rel=1e-6)


def test_c1_linearisation_matches_lmi_python_drc(params):
    """FD of the compiled DRC == the lmi module's independent Python DRC at rest (same robust
    term: the simulator uses -|k3s2| z3, lmi -k3s2 z3, equal for k3s2 > 0)."""
    from hsea_analysis import lmi

    q = params.replace("drc", k3s2=abs(params.drc.k3s2))
    A_l = lmi.full_order_matrix(q, 1e4, 200.0, law="corrected", matched=False)
    fo = numeric_full_order(q, "C1", 1e4, 200.0, 0.0, 0.0)
    e1 = np.sort_complex(np.linalg.eigvals(A_l))
    e2 = np.sort_complex(np.linalg.eigvals(fo.A_cl[0]))
    np.testing.assert_allclose(e2, e1, rtol=1e-7)


def test_full_order_loop_closes_to_A_cl(params):
    """The loop broken at w_p, closed with unity negative feedback, gives the closed-loop matrix;
    and its margins agree with python-control on the same state space."""
    fo = fr.study_loop(params, "C1", 1e5, 200.0, 50.0, 0.0)
    L_wp = fo.loop_wp()
    np.testing.assert_allclose(L_wp.closed_loop_A()[0], fo.A, rtol=1e-12, atol=1e-9)
    mg = fr.margins(L_wp)
    L = ct.ss(L_wp.A[0], L_wp.B[0], L_wp.C[0], L_wp.D[0])
    w = np.geomspace(1e-1, 1e5, 200)
    r = ct.frequency_response(L, w)
    np.testing.assert_allclose(L_wp.response(w, rows=np.zeros(w.size, int)),
                               r.magnitude * np.exp(1j * r.phase), rtol=1e-8)
    # python-control's margins of the same loop, checked at our crossovers with its evaluation
    h = L(1j * mg.wgc[0])
    assert abs(h) == pytest.approx(1.0, abs=1e-9)
    assert np.remainder(np.angle(h, deg=True), 360) - 180 == pytest.approx(mg.pm[0], abs=1e-7)
    h180 = L(1j * mg.wpc[0])
    assert 1 / abs(h180) == pytest.approx(mg.gm[0], rel=1e-8) and h180.real < 0


def test_sampled_c1_instability_matches_simulation(params):
    """Nonlinear simulator at 1 kHz vs the sampled linearisation: same growth per sample."""
    from hsea_analysis import sim

    K, B = params.environment.K_e, params.environment.B_e
    Ad = fr.study_loop(params, "C1", K, B, 0.0, 0.0).loop_wp(params.run.dt).closed_loop_A()
    rate_lin = np.log(np.abs(np.linalg.eigvals(Ad[0]))).max()
    r = sim.simulate(params, "C1", "known", d1_on=False, t_final=1.0, on_failure="flag")
    F1 = np.abs(r.state("F_1"))
    j = int(np.nonzero(F1 > 1e3)[0][0])
    rate_sim = np.median(np.diff(np.log(F1[j - 12:j])))
    assert rate_lin > 0 and rate_sim == pytest.approx(rate_lin, rel=1e-3)
    # a soft plant (bulk modulus 1/4 of the controller's) lowers the DRC's loop gain: stable
    q = params.replace("plant", beta_e=0.25 * params.controller.beta_e)
    Aq = fr.study_loop(q, "C1", K, B, 0.0, 0.0).loop_wp(q.run.dt).closed_loop_A()
    assert np.abs(np.linalg.eigvals(Aq[0])).max() < 1
    rq = sim.simulate(q, "C1", "known", d1_on=False, t_final=2.0, on_failure="flag")
    assert not np.any(rq.failed)


def test_c2_growth_rate_matches_simulation(params):
    """C2's linearised unstable pair predicts the envelope growth of the nonlinear simulation."""
    from hsea_analysis import sim

    K, B = params.environment.K_e, params.environment.B_e
    F = params.reference.F_max
    Kes = K * params.plant.K_s / (K + params.plant.K_s)
    fo = fr.study_loop(params, "C2", K, B, F, params.environment.x_e + F / Kes)
    Ad = fo.loop_wp(params.run.dt).closed_loop_A()
    rate_lin = np.log(np.abs(np.linalg.eigvals(Ad[0]))).max() / params.run.dt
    r = sim.simulate(params, "C2", "known", d1_on=False, t_final=40.0)
    amp = [np.ptp(r.E[(r.t >= a) & (r.t < a + 4)]) for a in (16.0, 32.0)]
    rate_sim = np.log(amp[1] / amp[0]) / 16.0
    assert rate_lin > 0 and rate_sim == pytest.approx(rate_lin, rel=0.1)


def test_full_order_passivity(params):
    pytest.importorskip("cvxopt")
    fo1 = fr.study_loop(params, "C1", params.environment.K_e, 200.0, 50.0, 0.0)
    fo2 = fr.study_loop(params, "C2", params.environment.K_e, 200.0, 50.0, 0.0)
    p1 = fr.passivity_statespace(fo1.port_admittance(), "C1")
    Y2 = fo2.port_admittance()
    p2 = fr.passivity_statespace(Y2, "C2")
    assert p1.verdict == "passive" and p1.ispassive is True
    assert p2.verdict == "not passive" and p2.ispassive is False
    # frequency scan of Re Y agrees with python-control's evaluation
    Y = ct.ss(Y2.A[0], Y2.B[0], Y2.C[0], Y2.D[0])
    w = p2.w[::50]
    np.testing.assert_allclose(p2.re_Y[::50], np.real(Y(1j * w)), rtol=1e-6,
                               atol=1e-12 * np.abs(p2.re_Y).max())


# ----------------------------------------------------------------------------- analysis


@pytest.fixture(scope="module")
def small_analysis(params):
    return fr.analyse(params, K_e=np.geomspace(1e2, 1e9, 15), B_e_values=[params.environment.B_e])


def test_summary_schema_and_fields(small_analysis):
    import json
    from importlib import resources

    import jsonschema

    s = small_analysis.summary()
    json.dumps(s)  # JSON-ready
    sch = json.loads(resources.files("hsea_analysis").joinpath(
        "report/summary.schema.json").read_text())
    jsonschema.validate(s, {"$defs": sch["$defs"], **sch["properties"]["frequency"]})
    assert len(s["ideal_inner_loop"]) == 15 and s["full_order"] and s["sampled"]
    row = s["ideal_inner_loop"][0]
    assert row["gain_margin"] is None  # infinite for the ideal loop
    assert s["passivity"]["verdict"] in ("passive", "not passive")
    assert {"beta_ratio", "m_load", "D_p"} <= set(s["robustness"])


def test_checks_follow_the_computation(params, small_analysis):
    checks = {c.id: c for c in small_analysis.checks()}
    assert checks["freq-thm1-ideal-stability"].verdict == "confirmed"
    assert checks["freq-port-passivity-ideal"].verdict == "confirmed"
    # the verdict changes when the computation does: an active impedance filter
    bad = dataclasses.replace(params, impedance=dataclasses.replace(params.impedance, B_t=-1.0))
    res = dataclasses.replace(small_analysis, passivity=fr.passivity_ideal(bad, use_control=False))
    assert {c.id: c for c in res.checks()}["freq-port-passivity-ideal"].verdict == "gap"
    # margin check: with a heavily damped impedance the phase margin exceeds 30 deg
    soft = params.replace("impedance", B_t=2000.0)
    sw = fr.ideal_sweep(soft, K_e=np.geomspace(1e2, 1e9, 15), B_e_values=[200.0])
    res2 = dataclasses.replace(small_analysis, ideal=sw)
    assert min(r["phase_margin_deg"] for r in sw.rows) > 30
    assert {c.id: c for c in res2.checks()}["freq-robust-stiffness-margins"].verdict == "confirmed"


def test_figures_draw(small_analysis):
    from hsea_analysis.plots import frequency as pf

    figs = pf.figures(small_analysis)
    slugs = [f[0] for f in figs]
    assert {"bode_across_Ke", "margins_vs_Ke", "pole_map_Ke", "passivity_port"} <= set(slugs)
    bode = {f.slug: f.figure for f in figs}["bode_across_Ke"]
    # the plotted |L| curves are the analysis' numbers (plots only draw)
    line = bode.axes[0].lines[0]
    np.testing.assert_allclose(line.get_ydata(), np.abs(small_analysis.bode.L[0]))


def test_bad_inputs(params):
    with pytest.raises(ValueError, match="K_e"):
        fr.ideal_loop(params, [-1.0], [0.0])
    with pytest.raises(ValueError, match="stroke"):
        fr.study_loop(params, "C2", 1e4, 200.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="controller"):
        fr.study_loop(params, "C5", 1e4, 200.0)
    with pytest.raises(ValueError, match="dt"):
        fr.sampled_loop(params, [1e4], [200.0], dt=0.0)


def test_agrees_with_linearize(params):
    """The finite-difference loops (oracle) equal hsea_analysis.linear's analytic ones, continuous
    and sampled; the package's labelled re-check (linear.fd_check) reproduces the oracle."""
    from hsea_analysis import linear as linearize
    from hsea_analysis.linear.fd_check import loop_wp_fd

    w = np.geomspace(0.1, 1e4, 60)
    for ctrl in ("C1", "C2"):
        for K, F, x in ((1e4, 50.0, 0.0), (1e6, 100.0, 0.02)):
            ll = linearize.full_order_loop(params, ctrl, F_op=F, K_e=K, B_e=200.0, x_cyl=x)
            fo = numeric_full_order(params, ctrl, K, 200.0, F, x)
            np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(fo.A_cl[0])),
                                       np.sort_complex(ll.eigenvalues()), rtol=1e-7)
            rows = np.zeros(w.size, int)
            np.testing.assert_allclose(fo.L_wp.response(w, rows=rows),
                                       ll.loop_frequency_response(w), rtol=1e-7)
            np.testing.assert_allclose(loop_wp_fd(ll, params).response(w, rows=rows),
                                       fo.L_wp.response(w, rows=rows), rtol=1e-7)
            _, Ad = sample_full_order(fo, params.run.dt)
            Md = ll.loop_wp(params.run.dt)
            np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(Md.closed_loop_A()[0])),
                                       np.sort_complex(np.linalg.eigvals(Ad[0])), rtol=1e-7)


def test_robustness_dependencies(small_analysis):
    """Computed, not assumed: the ideal loop ignores the bulk moduli and D_p but not m_load;
    the DRC divides D_p out; the PID loop depends on D_p."""
    s = small_analysis.robustness.summary()
    for name in ("beta_ratio", "D_p"):
        pm = s[name]["phase_margin_deg"]["ideal"]
        assert max(pm) - min(pm) <= 1e-9 * abs(pm[0])
    pm_m = s["m_load"]["phase_margin_deg"]["ideal"]
    assert max(pm_m) - min(pm_m) > 1.0
    c1 = [v for v in s["D_p"]["phase_margin_deg"]["C1 w_p"] if v is not None]
    assert max(c1) - min(c1) <= 1e-5 * abs(c1[0])
    c2 = [v for v in s["D_p"]["phase_margin_deg"]["C2 w_p"] if v is not None]
    assert max(c2) - min(c2) > 5.0
    # below_limits lists exactly the swept values that violate a limit or are unstable
    for lab, bad in s["m_load"]["below_limits"].items():
        for v, pm, st in zip(s["m_load"]["values"], s["m_load"]["phase_margin_deg"][lab],
                             s["m_load"]["stable"][lab]):
            if st is not None and ((not st) or (pm is not None and pm < 30)):
                assert v in bad
    # the file's D_p is one of the swept values
    D0 = small_analysis.robustness.point["D_p"]
    assert any(abs(v - D0) <= 1e-12 * D0 for v in s["D_p"]["values"])


# ----------------------------------------------------------------------------- review fixes


def test_axis_pole_gives_nan_not_an_exception():
    """A pole exactly on the j-omega axis: both engines give a non-finite response there."""
    num, den = np.array([[0.0, 0.0, 1.0]]), np.array([[1.0, 0.0, 1.0]])
    for eng in ("numba", "numpy"):
        h = fr.RationalBatch(num, den, engine=eng).response(np.array([[0.5, 1.0, 2.0]]))
        assert not np.isfinite(h[0, 1])
        np.testing.assert_allclose(h[0, [0, 2]], [1 / 0.75, -1 / 3], rtol=1e-14)
    A = np.array([[[0.0, 1.0], [-1.0, 0.0]]])
    ss = fr.StateSpaceBatch(A, np.array([[[0.0], [1.0]]]), np.array([[[1.0, 0.0]]]),
                            np.zeros((1, 1, 1)))
    h = ss.response(np.array([[0.5, 1.0, 2.0]]))
    assert not np.isfinite(h[0, 1])
    np.testing.assert_allclose(h[0, [0, 2]], [1 / 0.75, -1 / 3], rtol=1e-12)


@pytest.fixture(scope="module")
def undamped(params):
    p = params.replace("environment", B_e=0.0, B_e_rigid=0.0)
    return p, fr.analyse(p, K_e=np.geomspace(1e2, 1e9, 20))


def test_undamped_environment_runs_and_matches_control(undamped):
    """B_e = 0 (default_B_e_values supports it): the loop has poles and zeros on the axis.

    Where python-control answers, phase margin and crossover agree; its stability margin is a
    minimum over its own grid, so ours (refined) is <= it and equals |1 + L| evaluated by
    python-control at our frequency; its gain margins sit exactly at axis poles/zeros
    (phase undefined there) and are compared only away from them."""
    p, a = undamped
    rows = a.ideal.rows
    assert {r["B_e"] for r in rows} == {0.0} and all(r["stable"] for r in rows)
    assert all(c.verdict in ("confirmed", "erratum", "gap", "not-reproduced", "untestable")
               for c in a.checks())
    n_cmp = 0
    for i, r in enumerate(rows):
        L = a.ideal.loop.L.to_control(i)
        gm, pm, sm, wpc, wgc, wms = ct.stability_margins(L)
        if np.isfinite(pm):
            assert r["phase_margin_deg"] == pytest.approx(pm, rel=1e-6)
            assert r["crossover_rad_s"] == pytest.approx(wgc, rel=1e-6)
            n_cmp += 1
        if np.isfinite(sm):
            assert r["stability_margin"] <= sm * (1 + 1e-6)
            w = a.ideal.margins.wms[i]
            assert r["stability_margin"] == pytest.approx(abs(1 + L(1j * w)), rel=1e-6)
        roots = np.concatenate([L.poles(), L.zeros()])
        axis_w = np.abs(roots[np.abs(roots.real) <= 1e-9 * np.abs(roots)].imag)
        if np.isfinite(wpc) and not np.any(np.abs(axis_w - wpc) <= 1e-6 * wpc):
            assert r["gain_margin"] == pytest.approx(gm, rel=1e-6)
        elif not np.isfinite(gm):
            assert r["gain_margin"] is None
    assert n_cmp == len(rows)
    # the closed-loop poles are those python-control finds for the feedback loop
    for i in (0, len(rows) // 2, len(rows) - 1):
        cl = ct.feedback(a.ideal.loop.L.to_control(i), 1)
        assert rows[i]["max_real_pole"] == pytest.approx(max(cl.poles().real), rel=1e-5)


def test_default_sweep_includes_file_stiffnesses(params, sweep):
    env = params.environment
    file_K = {env.K_e, env.K_e_rigid, env.K_e_final}
    K = np.unique(sweep.loop.K_e)
    for k in file_K:
        assert np.any(np.abs(K - k) <= 1e-12 * k)
    for r in sweep.rows:
        assert r["from_file"] == any(abs(r["K_e"] - k) <= 1e-8 * k for k in file_K)
    assert sum(r["from_file"] for r in sweep.rows) == len(file_K) * np.unique(sweep.loop.B_e).size
    # an odd stiffness in the file is added to the grid too
    p2 = params.replace("environment", K_e_final=12345.6)
    sw2 = fr.ideal_sweep(p2, B_e_values=[200.0])
    assert any(r["from_file"] and r["K_e"] == pytest.approx(12345.6) for r in sw2.rows)
    assert np.all(np.diff(sw2.loop.K_e) > 0)


def test_static_error_solver_matches_transfer_function(params):
    """The DC linear solve equals E/F_r(0) of the transfer function, also with a wrong K_es."""
    K = np.geomspace(1e3, 1e8, 6)
    Ks = params.plant.K_s
    Kh = 0.7 * K * Ks / (K + Ks)
    e = _static_force_error(params, K, 100.0, 0.0, K_es_hat=Kh)
    loop = fr.ideal_loop(params, K, np.full(K.size, 200.0), K_es_hat=Kh)
    e_tf = 100.0 * loop.E_Fr.response(np.zeros(K.size), rows=np.arange(K.size)).real
    np.testing.assert_allclose(e, e_tf, rtol=1e-9)
    assert np.all(np.abs(e) > 1.0)
    # closed form: e_ss = K_t/(K_t + K_es) (F_r - K_es (x_r - x_e)) with x_r from (28)
    x_e = 0.004
    e2 = _static_force_error(params, K, 100.0, x_e, K_es_hat=Kh)
    Kes = K * Ks / (K + Ks)
    Kt = params.impedance.K_t
    x_r = x_e + 100.0 / Kh
    np.testing.assert_allclose(e2, Kt / (Kt + Kes) * (100.0 - Kes * (x_r - x_e)), rtol=1e-9)


def test_dc_error_check_follows_the_computation(params, small_analysis):
    c = {c.id: c for c in small_analysis.checks()}["freq-eq33-dc-error"]
    assert c.verdict == "confirmed" and 34 not in c.equations
    K = small_analysis.ideal.loop.K_e
    Ks = params.plant.K_s
    bad = fr.ideal_sweep(params, K_e=K, B_e_values=[params.environment.B_e])
    wrong = fr.ideal_loop(params, bad.loop.K_e, bad.loop.B_e,
                          K_es_hat=0.5 * bad.loop.K_e * Ks / (bad.loop.K_e + Ks))
    res = dataclasses.replace(small_analysis, ideal=dataclasses.replace(bad, loop=wrong))
    assert {c.id: c for c in res.checks()}["freq-eq33-dc-error"].verdict == "not-reproduced"


def test_pump_displacement_verdict_is_computed(small_analysis):
    rb = small_analysis.robustness
    dp = rb.sweeps["D_p"]
    D0 = rb.point["D_p"]
    i0 = int(np.argmin([abs(v - D0) for v in dp["values"]]))
    c = {c.id: c for c in rb.checks()}["freq-robust-pump-displacement"]
    expect = "confirmed" if dp["stable"]["C2 w_p"][i0] else "not-reproduced"
    assert c.verdict == expect
    assert ("it is not" in c.consequence) == (expect == "not-reproduced")

    def with_c2(values):
        st = {**dp["stable"], "C2 w_p": values}
        return dataclasses.replace(rb, sweeps={**rb.sweeps, "D_p": {**dp, "stable": st}})

    flipped = [True] * len(dp["values"])
    c2 = {c.id: c for c in with_c2(flipped).checks()}["freq-robust-pump-displacement"]
    assert c2.verdict == "confirmed" and "is stable" in c2.consequence
    flipped = [False] * len(dp["values"])
    assert {c.id: c for c in with_c2(flipped).checks()}[
        "freq-robust-pump-displacement"].verdict == "not-reproduced"
    none = [None] * len(dp["values"])
    c3 = {c.id: c for c in with_c2(none).checks()}["freq-robust-pump-displacement"]
    assert c3.verdict == "untestable" and f"{len(none)} point(s) excluded" in c3.evidence


def test_uncomputable_points_are_excluded(small_analysis):
    rb = small_analysis.robustness
    sw = rb.sweeps["beta_ratio"]
    n = len(sw["values"])
    st = {**sw["stable"], "C1 w_p": [None] + [True] * (n - 1)}
    rb2 = dataclasses.replace(rb, sweeps={**rb.sweeps, "beta_ratio": {**sw, "stable": st}})
    c = {c.id: c for c in rb2.checks()}["freq-robust-bulk-modulus"]
    assert c.verdict == "confirmed" and "1 excluded" in c.evidence
    assert sw["values"][0] not in rb2.below("beta_ratio")["C1 w_p"]
    st = {**sw["stable"], "C1 w_p": [False] + [True] * (n - 1)}
    rb3 = dataclasses.replace(rb, sweeps={**rb.sweeps, "beta_ratio": {**sw, "stable": st}})
    c3 = {c.id: c for c in rb3.checks()}["freq-robust-bulk-modulus"]
    assert c3.verdict == "gap" and "absorbed by the DRC at every" not in c3.consequence
    assert sw["values"][0] in rb3.below("beta_ratio")["C1 w_p"]


def test_full_order_passivity_checks(small_analysis):
    fo = small_analysis.full_order
    ch = {c.id: c for c in small_analysis.checks()}
    for ctrl in ("C1", "C2"):
        p = next(q for q in fo.passivity if q.label == f"full order {ctrl}")
        expect = "confirmed" if p.verdict == "passive" else "gap"
        assert ch[f"freq-port-passivity-{ctrl.lower()}"].verdict == expect
    assert ch["freq-port-passivity-c1"].verdict == "confirmed"
    assert ch["freq-port-passivity-c2"].verdict == "gap"
    res = dataclasses.replace(small_analysis, full_order=dataclasses.replace(fo, passivity=()))
    ch2 = {c.id: c for c in res.checks()}
    assert ch2["freq-port-passivity-c2"].verdict == "untestable"


def test_euler_filter_matches_scipy(params):
    from scipy.signal import cont2discrete

    imp = params.impedance
    A = np.array([[0.0, 1.0], [-imp.K_t / imp.M_t, -imp.B_t / imp.M_t]])
    B = np.array([[0.0], [1.0 / imp.M_t]])
    C = np.array([[1.0, 0.0]])
    dt = params.run.dt
    Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, np.zeros((1, 1))), dt, method="euler")
    a, b, c, d = _tustin_filter(params, dt, "euler")
    np.testing.assert_allclose(a, Ad, rtol=1e-14)
    np.testing.assert_allclose(b, Bd, rtol=1e-14)
    np.testing.assert_allclose(c, Cd)
    # the Euler-filter sampled loop agrees with python-control's frequency response
    sl = fr.sampled_loop(params, [1e4], [200.0], filter_method="euler")
    w = np.geomspace(1.0, 3000.0, 7)
    sys = sl.L.to_control(0)
    np.testing.assert_allclose(sl.L.response(w, rows=np.zeros(w.size, int)),
                               sys(np.exp(1j * w * sl.dt)), rtol=1e-9)


def test_marginal_stability_is_not_asymptotic():
    """Poles on the axis (or the unit circle), as the undamped oscillator 1/(s^2 + 1) closed
    with no damping, are not asymptotically stable; python-control's poles agree."""
    undamped = ct.feedback(ct.tf([1.0], [1.0, 0.0, 0.0]), 1)  # s^2 + 1
    assert not _asymptotically_stable(undamped.poles()[None])[0]
    assert _asymptotically_stable(np.array([[-1e-3 + 5j, -1e-3 - 5j, -2.0]]))[0]
    assert not _asymptotically_stable(np.array([[1.0 + 0j, 0.5]]), dt=1e-3)[0]
    assert _asymptotically_stable(np.array([[0.999, 0.5j]]), dt=1e-3)[0]


def test_dominant_pole_damping_at_the_origin_and_at_z_zero():
    """Damping of the dominant pole and the least damped one against the closed form
    ``zeta = -Re s / |s|``; a pole at s = 0 (zero integral gain) and a discrete pole at z = 0
    (s = -inf) have damping 1, without a NaN or a warning (numpy's 0/0 and inf/inf)."""
    pair = -1.0 + 2.0j
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        re, zeta, wn, zmin = _dominant(np.array([[-3.0 + 0j, pair, pair.conjugate()],
                                                 [0.0 + 0j, pair, pair.conjugate()]]))
        z_re, z_zeta, _, z_min = _dominant(np.array([[0.0 + 0j, 0.5 + 0j]]), dt=1e-3)
    assert re.tolist() == [-1.0, 0.0] and wn[0] == pytest.approx(math.sqrt(5.0), rel=1e-15)
    assert zeta == pytest.approx([1 / math.sqrt(5.0), 1.0], rel=1e-15)
    assert zmin == pytest.approx([1 / math.sqrt(5.0)] * 2, rel=1e-15)
    # z = 0.5 is s = ln(0.5) / dt, real: damping 1; z = 0 is s = -inf: damping 1, not NaN
    assert z_re[0] == pytest.approx(math.log(0.5) / 1e-3, rel=1e-15)
    assert z_zeta.tolist() == [1.0] and z_min.tolist() == [1.0]
