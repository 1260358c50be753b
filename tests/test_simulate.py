"""The simulator against solve_ivp, its RK4 convergence order, bad-run reporting and batch runs."""

from __future__ import annotations

import numpy as np
import pytest

from hsea_analysis import _sim_kernel as K
from hsea_analysis.controllers._layout import pack
from hsea_analysis.params import paper_params
from hsea_analysis.plant import plant_model, rhs
from hsea_analysis.simulate import (SimulationError, convergence_study, reference_run, simulate,
                                    simulate_batch)

P0 = paper_params()
# a short, fast ramp so that tests cover the whole reference in 0.3 s
FAST = P0.replace("reference", t_start=0.05, t_rise=0.2)
# DRC with k2 reduced to a value that is stable with 1 kHz sampling (the paper's 5e4 N s/m is not)
FAST_SAMPLED = FAST.replace("drc", k2=5000.0)


def _F_e(T, X, P):
    return P[4] * X[:, 0] + P[5] * X[:, 2]


def test_compiled_plant_equals_plant_module():
    rng = np.random.default_rng(1)
    for form in ("derived", "printed"):
        m = plant_model(P0, form=form)
        P = pack(P0, form=form)
        out = np.empty(5)
        for _ in range(10):
            x = rng.normal(size=5) * [1e-3, 1e-2, 1e-2, 1e-2, 100]
            t, w = rng.uniform(0, 10), rng.normal() * 50
            K.plant_rhs(t, x, w, P, out)
            np.testing.assert_allclose(out, rhs(t, x, w, m), rtol=1e-13, atol=1e-12)


@pytest.mark.parametrize("controller", ["C1", "C2"])
def test_sampled_data_run_matches_solve_ivp(controller):
    res = simulate(FAST_SAMPLED, controller, "known", t_final=0.3)
    T, X = reference_run(FAST_SAMPLED, controller, "known", t_final=0.3)
    P = pack(FAST_SAMPLED)
    dF = np.max(np.abs(res.F_e - _F_e(T, X, P)))
    assert dF <= 1e-5, dF
    np.testing.assert_allclose(res.c[:, :2], X[:, 5:7], rtol=1e-4, atol=1e-9)


def test_continuous_run_with_the_papers_gains_matches_solve_ivp():
    res = simulate(FAST, "C1", "known", continuous=True, t_final=0.3, substeps=10)
    T, X = reference_run(FAST, "C1", "known", t_final=0.3, continuous=True)
    dF = np.max(np.abs(res.F_e - _F_e(T, X, pack(FAST))))
    assert dF <= 1e-5, dF


def test_rk4_converges_with_order_four():
    conv = convergence_study(FAST_SAMPLED, "C1", "known", substeps=(2, 4, 8, 16), t_final=0.3)
    orders = np.array(conv["observed_order"])
    assert np.all((orders > 3.6) & (orders < 4.6)), conv
    assert conv["max_abs_dF_e_N"][-1] < 1e-6


def test_end_stop_is_reported_with_time_and_state():
    # C2 with the paper's gains against the rigid environment runs into the piston end-stop
    with pytest.raises(SimulationError) as err:
        simulate(P0, "C2", "rigid")
    msg = str(err.value)
    assert "piston end-stop" in msg and "t = " in msg and "x_cyl=" in msg and "V1 =" in msg
    res = err.value.result
    assert res.failed and abs(res.x[-1, 1]) < P0.plant.x_lim1 <= abs(float(msg.split("x_cyl=")[1].split(",")[0]))
    flagged = simulate(P0, "C2", "rigid", on_failure="flag")
    assert flagged.failed and flagged.message == msg


def test_nan_is_reported():
    with pytest.raises(SimulationError, match="non-finite state .* at t = 0 s"):
        simulate(P0, "C1", "known", x0=[0, np.nan, 0, 0, 0], t_final=0.01)


def test_divergence_of_the_papers_drc_gains_at_1khz_is_reported():
    """k2/m_cyl = 2500 1/s with 1 ms sampling: the DRC diverges; at 5 kHz it tracks."""
    res = simulate(P0, "C1", "rigid", on_failure="flag", t_final=1.0)
    assert res.failed and "divergence" in res.message
    fast = simulate(P0, "C1", "rigid", dt=2e-4, substeps=2, t_final=3.0)
    assert fast.metrics["max_force_error_N"] < 1e-3


def test_printed_sign_position_pid_diverges_and_the_corrected_one_does_not():
    """Criterion: with sign=+1 |x_cyl - x_r| grows exponentially (fitted rate > 0.1 1/s) and the
    run ends at an end-stop; with sign=-1 the run completes and |E| < 1 N over the last second."""
    printed = P0.replace("pid_position", sign=1.0)
    res = simulate(printed, "C4", "known", on_failure="flag")
    assert res.failed and "end-stop" in res.message
    Kes = P0.K_es
    e = np.abs(res.x[:, 1] - res.F_r / Kes)
    sel = (e > 1e-6) & (res.t > 0.6)
    rate = np.polyfit(res.t[sel], np.log(e[sel]), 1)[0]
    assert rate > 0.1, rate
    ok = simulate(P0, "C4", "known")
    assert not ok.failed and ok.metrics["steady_state_error_N"] < 1.0


@pytest.mark.parametrize("continuous", [False, True])  # vectorised and per-run kernels
def test_batch_reproduces_single_runs(continuous):
    K_e = np.array([5e3, 1e4, 3e4])
    b = simulate_batch(FAST_SAMPLED, "C1", "known", values={"K_e": K_e}, t_final=0.3,
                       continuous=continuous)
    for j, ke in enumerate(K_e):
        r = simulate(FAST_SAMPLED, "C1", "known", t_final=0.3, K_e=ke, K_e_hat0=ke,
                     continuous=continuous)
        assert b.status[j] == 0
        assert b.metrics["rms_E"][j] == pytest.approx(r.metrics["rms_force_error_N"], rel=1e-12)
        assert b.metrics["max_E"][j] == pytest.approx(r.metrics["max_force_error_N"], rel=1e-12)
    # failures inside a batch are reported per run, not dropped
    bad = simulate_batch(P0, "C2", "rigid", values={"D_p": [1e-8, 3.18e-7]})
    assert list(bad.status) == [0, 1]


def test_sampled_control_tends_to_continuous_control_as_dt_shrinks():
    cont = simulate(FAST_SAMPLED, "C1", "known", continuous=True, t_final=0.3, dt=1e-4, substeps=1)
    errs = []
    for dt in (4e-4, 2e-4, 1e-4):
        s = simulate(FAST_SAMPLED, "C1", "known", t_final=0.3, dt=dt, substeps=1)
        step = int(round(dt / 1e-4))
        errs.append(np.max(np.abs(s.F_e - cont.F_e[::step])))
    # zero-order hold is first order in dt
    assert errs[0] > 1.6 * errs[1] > 1.6 * 1.6 * errs[2] > 0, errs


def test_bad_arguments_raise_value_errors():
    with pytest.raises(ValueError, match="controller must be one of"):
        simulate(P0, "C9")
    with pytest.raises(ValueError, match="scenario must be one of"):
        simulate(P0, "C1", "soft")
    with pytest.raises(ValueError, match="on_failure"):
        simulate(P0, "C1", on_failure="ignore")


def test_analysis_summary_and_verdicts_follow_from_the_traces():
    import json

    from hsea_analysis.simulate import analyse

    an = analyse(P0)
    s = an.summary()
    json.dumps(s, allow_nan=False)
    names = {(r["mode"], r["name"], r["controller"]) for r in s["scenarios"]}
    assert {("sampled", n, c) for n in ("rigid", "adaptive", "variable")
            for c in ("C1", "C2", "C3", "C4")} <= names
    for key, run in an.runs.items():
        # metrics are what the traces say (independent recomputation)
        assert run.metrics["max_force_error_N"] == pytest.approx(np.max(np.abs(run.E)), rel=1e-9)
        assert run.metrics["rms_force_error_N"] == pytest.approx(np.sqrt(np.mean(run.E ** 2)),
                                                                 rel=1e-9)
    checks = {c.id: c for c in an.checks()}
    for mode in ("sampled", "continuous"):
        c1, c2 = an.runs[(mode, "rigid", "C1")], an.runs[(mode, "rigid", "C2")]
        if c1.failed:
            assert checks[f"sim-c1-beats-c2-{mode}"].verdict == "not-reproduced"
    est = checks["sim-estimates-converge-continuous"]
    K = an.runs[("continuous", "adaptive", "C1")].K_e_hat[-1]
    assert (est.verdict == "confirmed") == (abs(K - 1e4) < 500 and
                                            abs(an.runs[("continuous", "adaptive", "C1")].B_e_hat[-1] - 200) < 10)
    pr = an.sign_runs[("C4", 1.0)]
    assert (checks["sim-eq37-error-sign"].verdict == "erratum") == (
        pr.failed and not an.sign_runs[("C4", -1.0)].failed)
    # figures: a failed run is drawn and labelled as failed, never dropped
    from hsea_analysis.plots.simulation import figures

    figs = figures(an)
    assert len({slug for slug, _, _ in figs}) == len(figs) >= 9
    fig = dict((slug, f) for slug, _, f in figs)["sim-rigid-force-sampled-paper"]
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    for c in ("C1", "C2", "C3", "C4"):
        failed = an.runs[("sampled", "rigid", c)].failed
        assert any(lab.startswith(c) and (("FAILED" in lab) == failed) for lab in labels), labels
