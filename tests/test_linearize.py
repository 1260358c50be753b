"""Analytic linearisation against finite differences of the simulator's compiled rhs, and against
nonlinear simulation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hsea_analysis import _linearize_codegen
from hsea_analysis.linear import full_order_loop, operating_point
from hsea_analysis.model.layout import pack
from hsea_analysis.model.reference import force_reference
from hsea_analysis.params import paper_params
from hsea_analysis.sim import kernel as _sim_kernel
from hsea_analysis.sim import simulate

P0 = paper_params()


def test_generated_jacobians_are_up_to_date():
    assert _linearize_codegen.GENERATED.read_text(encoding="utf-8") == _linearize_codegen.generate()
    # every loop the package calls is generated: the impedance loops and the position loop of
    # Prop. 1 for every DRC variant (the printed one included)
    from hsea_analysis.controllers._codegen import VARIANTS
    from hsea_analysis.linear import _generated

    want = {"C1_consistent", "C1_backstepping", "C2"} | {f"C1pos_{v}" for v in VARIANTS}
    assert set(_linearize_codegen.LOOPS) == want
    assert set(_generated.__all__) == {"PARAM_ARGS"} | {f"jacobians_{v}" for v in want}
    assert _generated.PARAM_ARGS == _linearize_codegen.PARAM_ARGS
    # derived from model.layout: the loops' slots in P's order, then the applied robust gain and
    # C2's position PID gains by field name
    from hsea_analysis.model.layout import P_NAMES, idx

    slots = [a for a in _linearize_codegen.PARAM_ARGS if a in P_NAMES]
    assert [idx(a) for a in slots] == sorted(idx(a) for a in slots)
    assert _linearize_codegen.PARAM_ARGS == (*slots, "ks2", "kp", "ki", "kd", "sign")
    assert {"m_cyl", "L_p", "D_p", "beta_p", "beta_c", "K_t", "k3"} <= set(slots)


def _numeric_rhs(ctrl, P, X, r, w=None):
    """Closed-loop (or open-loop, with ``w``) rhs from the simulator's compiled pieces, d1 = 0."""
    n = len(X)
    x = np.array(X[:5], float)
    c = np.zeros(5)
    c[0], c[1] = X[5], X[6]
    if n == 8:
        c[2] = X[7]
    c[3], c[4] = P[4], P[5]  # estimates = true values (known environment)
    fe = np.empty(2)
    cdot = np.zeros(5)
    _sim_kernel.measure(0.0, x, P, fe)
    wc = _sim_kernel.control(1 if ctrl == "C1" else 2, 0.0, x, c, np.asarray(r, float), fe, P,
                             cdot)
    out = np.empty(5)
    _sim_kernel.plant_rhs_d(0.0, x, wc if w is None else w, 0.0, P, out)
    return np.r_[out, cdot[:2], cdot[2:3] if n == 8 else []], wc


@pytest.mark.parametrize("controller,variant", [("C1", "consistent"), ("C1", "backstepping"),
                                                ("C2", "consistent")])
@pytest.mark.parametrize("K_e", [1e4, 1e6])
def test_analytic_jacobian_matches_finite_differences(controller, variant, K_e):
    loop = full_order_loop(P0, controller, K_e=K_e, variant=variant, F_op=60.0)
    P = pack(P0, K_e=K_e, drc_variant=variant, d1_on=False)
    X0 = loop.x_op
    r0 = np.array([loop.F_op, 0, 0, 0])
    f0, wc0 = _numeric_rhs(controller, P, X0, r0)
    scale_f = np.abs(f0).max() + 1.0
    assert np.abs(f0).max() < 1e-8 * scale_f * 1e3, f0  # an equilibrium of the nonlinear loop
    assert wc0 == pytest.approx(loop.w_op, rel=1e-9)
    n = len(X0)
    steps = np.array([1e-7, 1e-7, 1e-6, 1e-6, 1e-3, 1e-7, 1e-6, 1e-8])[:n]
    A_fd = np.empty((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = steps[j]
        A_fd[:, j] = (_numeric_rhs(controller, P, X0 + e, r0)[0]
                      - _numeric_rhs(controller, P, X0 - e, r0)[0]) / (2 * steps[j])
    np.testing.assert_allclose(loop.A, A_fd, rtol=1e-5, atol=1e-6 * np.abs(A_fd).max())
    B_fd = np.empty((n, 4))
    for k, h in enumerate((1e-3, 1e-2, 1e-1, 1.0)):
        e = np.zeros(4)
        e[k] = h
        B_fd[:, k] = (_numeric_rhs(controller, P, X0, r0 + e)[0]
                      - _numeric_rhs(controller, P, X0, r0 - e)[0]) / (2 * h)
    np.testing.assert_allclose(loop.B_derivs, B_fd, rtol=1e-5, atol=1e-6 * np.abs(B_fd).max())
    # open loop at the pump input: plant rhs w.r.t. w and the law w.r.t. the state
    hw = 1e-3
    Jw_fd = (_numeric_rhs(controller, P, X0, r0, w=loop.w_op + hw)[0]
             - _numeric_rhs(controller, P, X0, r0, w=loop.w_op - hw)[0]) / (2 * hw)
    np.testing.assert_allclose(loop.loop_B[:, 0], Jw_fd, rtol=1e-7, atol=1e-9)


def test_operating_point_places_the_piston():
    X, w, x_e = operating_point(P0, "C1", F_op=50.0, x_cyl=0.01)
    assert X[1] == pytest.approx(0.01, rel=1e-12)
    with pytest.raises(ValueError, match="outside the stroke"):
        operating_point(P0, "C1", F_op=1e4)


def test_dc_gain_gives_zero_force_error_with_a_known_environment():
    """Theorem 1 with K_es_hat = K_es: E/F_r -> 0, F_s/F_r -> 1 at s -> 0 (linear loop)."""
    for c in ("C1", "C2"):
        loop = full_order_loop(P0, c, D_p=1e-8)
        H = loop.frequency_response([1e-8])[0]
        assert abs(H[0] - 1) < 1e-6 and abs(H[1]) < 1e-6


def test_small_signal_response_of_the_nonlinear_loop_matches_the_linear_model():
    """C1, continuous control, d1 off, a 1 N ramp on top of the 0 N operating point."""
    p = P0.replace("reference", F_max=1.0, t_start=0.02, t_rise=0.2)
    res = simulate(p, "C1", "known", continuous=True, d1_on=False, t_final=0.5, dt=1e-3,
                   substeps=10)
    loop = full_order_loop(p, "C1", F_op=0.0)

    def f(t, xi):
        r = force_reference(t, p.reference)
        return loop.A @ xi + loop.B_derivs @ r

    sol = solve_ivp(f, (0, 0.5), np.zeros(len(loop.x_op)), t_eval=res.t, rtol=1e-10,
                    atol=1e-13, method="DOP853")
    F_s_lin = loop.C[0] @ sol.y
    err = np.max(np.abs(res.F_s - F_s_lin))
    assert err < 2e-3 * 1.0, err  # 0.2 % of the step; the nonlinearity is second order


def test_printed_sign_pid_has_an_unstable_pole_and_the_corrected_one_not():
    """Quantitative criterion for (37): max Re(eig) > 0 with sign=+1, < 0 with sign=-1 at a
    displacement where the corrected loop is stable."""
    good = full_order_loop(P0, "C2", K_e=1e6, D_p=1e-8)
    bad = full_order_loop(P0.replace("pid_position", sign=1.0), "C2", K_e=1e6, D_p=1e-8)
    assert max(good.eigenvalues().real) < -0.1
    assert max(bad.eigenvalues().real) > 0.1


def test_linear_instability_of_c2_matches_the_nonlinear_end_stop():
    """Assumed D_p, rigid environment: the linear C2 loop is unstable and the simulator hits the
    end-stop."""
    loop = full_order_loop(P0, "C2", K_e=P0.environment.K_e_rigid, F_op=P0.reference.F_max)
    lam = max(loop.eigenvalues(), key=lambda z: z.real)
    assert lam.real > 0
    res = simulate(P0, "C2", "rigid", on_failure="flag")
    assert res.failed and "end-stop" in res.message


def test_slow_linear_instability_of_c2_shows_in_the_nonlinear_run_with_the_same_rate():
    """Assumed D_p, K_e = 1e4 N/m known: the linear C2 loop has a weakly unstable pair
    (Re ~ 0.2 1/s at ~15 rad/s); the envelope of |E| in the nonlinear run grows at that rate."""
    loop = full_order_loop(P0, "C2", F_op=P0.reference.F_max)
    lam = max(loop.eigenvalues(), key=lambda z: z.real)
    assert 0.05 < lam.real < 1.0 and 10 < abs(lam.imag) < 20
    res = simulate(P0, "C2", "known", t_final=30.0)
    peaks = []
    for a in np.arange(15.0, 29.0, 1.0):
        sel = (res.t >= a) & (res.t < a + 1)
        peaks.append(np.max(np.abs(res.E[sel])))
    rate = np.polyfit(np.arange(15.0, 29.0, 1.0) + 0.5, np.log(peaks), 1)[0]
    assert rate == pytest.approx(lam.real, rel=0.15), (rate, lam)


def test_sampled_data_stability_boundary_in_k2_matches_the_simulator():
    """The linearised 1 kHz ZOH loop and the nonlinear simulator agree on where C1 goes unstable."""
    from hsea_analysis.linear import sampled_loop_eigenvalues

    for k2, stable in ((9e3, True), (1e4, False), (5e4, False)):
        p = P0.replace("drc", k2=k2)
        rho = max(abs(sampled_loop_eigenvalues(p, "C1", K_e=P0.environment.K_e_rigid,
                                               F_op=50.0)))
        res = simulate(p, "C1", "rigid", on_failure="flag", t_final=2.0)
        assert (rho < 1) == stable
        assert (not res.failed and res.metrics["max_force_error_N"] < 1.0) == stable, res.message
    # the exact discretisation tends to the continuous poles as dt -> 0
    from hsea_analysis.linear import full_order_loop as fol

    lam_c = fol(P0, "C1", K_e=1e4).eigenvalues()
    z = sampled_loop_eigenvalues(P0, "C1", K_e=1e4, dt=1e-6)
    lam_d = np.log(z.astype(complex)) / 1e-6
    for lc in lam_c:
        assert np.min(np.abs(lam_d - lc)) < 1e-2 * abs(lc) + 1e-3


def test_batched_study_loops_equal_the_loops_built_one_by_one():
    """study_batch (one loop_batch over several parameter sets, both readings of k3s2, both
    controllers) against the per-point scalar oracle (tests/oracles/loop_scalar.py) at every
    study point: the same loops fail, and every array agrees to 1e-13 relative (the batch is
    built to give the same floats: elementwise + - * /, powers by Python's float power)."""
    from oracles.loop_scalar import scalar_loop

    from hsea_analysis.frequency.full_order import study_batch, study_points
    from hsea_analysis.model.equilibrium import x_e_for

    sets = [P0, P0.replace(**{"plant.beta_e": 3e8}), P0.replace(**{"plant.D_p": 1.5e-6}),
            P0.replace(**{"reference.F_max": 3 * P0.reference.F_max}),
            P0.replace(**{"drc.k3s2": -abs(P0.drc.k3s2)}),
            P0.replace(**{"pid_position.ki": 0.0})]
    n_ok = n_fault = 0
    for ctrl, robust in (("C1", "corrected"), ("C1", "printed"), ("C2", "corrected")):
        owner, K, F, x = study_points(sets)
        B = np.array([p.environment.B_e for p in sets])[owner]
        batch = study_batch(sets, ctrl, owner, K, B, F, x, [robust] * len(sets))
        for i, j in enumerate(owner):
            p = sets[j]
            x_e = x_e_for(x[i], F[i], K[i], p.plant.K_s)
            outside = robust == "corrected" and not (abs(x[i]) < p.plant.x_lim1
                                                     and abs(x_e) < p.plant.x_lim2)
            try:
                want = None if outside else scalar_loop(p, ctrl, F[i], K[i], B[i], x_e,
                                                        robust=robust)
            except (ValueError, RuntimeError):
                want = None
            assert (want is None) == (i in batch.faults), (ctrl, robust, i)
            if want is None:
                n_fault += 1
                with pytest.raises(ValueError):
                    batch.loop(i)
                continue
            n_ok += 1
            lo = batch.loop(i)
            got = {"X": lo.x_op, "w_op": lo.w_op, "J_X": lo.J_X, "J_w": lo.J_w, "J_r": lo.J_r,
                   "L_X": lo.L_X, "L_r": lo.L_r, "A": lo.A, "B_derivs": lo.B_derivs,
                   "G0": lo.B, "C": lo.C, "D": lo.D}
            for name, v in want.items():
                np.testing.assert_allclose(got[name], v, rtol=1e-13, atol=0,
                                           err_msg=f"{ctrl} {robust} loop {i} {name}")
    assert n_ok >= 200 and n_fault >= 20, (n_ok, n_fault)
