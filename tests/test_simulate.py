"""The simulator against solve_ivp, its RK4 convergence order, bad-run reporting and batch runs."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from oracles.solve_ivp_run import convergence_study, reference_run

from hsea_analysis.model.layout import pack
from oracles.plant_python import plant_model, rhs
from hsea_analysis.params import paper_params
from hsea_analysis.sim import SimulationError, simulate, simulate_batch
from hsea_analysis.sim import kernel as K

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
    # the raised message is the flagged one plus advice on what to pass instead
    assert flagged.failed and msg.startswith(flagged.message) and "on_failure='flag'" in msg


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

    from hsea_analysis.sim import analyse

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
        c1 = an.runs[(mode, "rigid", "C1")]
        if c1.failed:
            assert checks[f"sim-c1-beats-c2-{mode}"].verdict == "not-reproduced"
    est = checks["sim-estimates-converge-continuous"]
    run = an.runs[("continuous", "adaptive", "C1")]
    env = P0.environment
    assert (est.verdict == "confirmed") == (abs(run.K_e_hat[-1] - env.K_e) < 0.05 * env.K_e and
                                            abs(run.B_e_hat[-1] - env.B_e) < 0.05 * env.B_e)
    # a failed run's row carries no tracking metrics (they would read as good tracking)
    for row in s["scenarios"]:
        run = an.runs[(row["mode"], row["name"], row["controller"])]
        if run.failed:
            assert row["rms_force_error_N"] is None and row["K_e_hat_final"] is None
            # the kernel stops inside the period after the last stored sample
            assert run.t[-1] <= row["t_failed_s"] <= run.t[-1] + P0.run.dt * (1 + 1e-9)
        else:
            assert row["rms_force_error_N"] == run.metrics["rms_force_error_N"]
    # sim-drc-gains-sampled and the simulated runs agree on the criterion
    r = an.runs[("sampled", "rigid", "C1")]
    works = (not r.failed) and r.metrics["steady_state_error_N"] < 0.05 * P0.reference.F_max
    assert (checks["sim-drc-gains-sampled"].verdict == "confirmed") == works
    def works(r):
        return (not r.failed) and r.metrics["steady_state_error_N"] < 0.05 * P0.reference.F_max

    pr, co = an.sign_runs[("C4", 1.0)], an.sign_runs[("C4", -1.0)]
    assert (checks["sim-eq37-error-sign"].verdict == "erratum") == (not works(pr) and works(co))
    assert checks["sim-eq37-error-sign"].printed == "e = x_{cyl} - x_{r}"  # read from paper_eqs
    # figures: a failed run is drawn and labelled as failed, never dropped
    from hsea_analysis.plots.simulation import figures

    figs = figures(an)
    assert len({f.slug for f in figs}) == len(figs) >= 9
    fig = {f.slug: f.figure for f in figs}["sim-rigid-force-sampled-paper"]
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    for c in ("C1", "C2", "C3", "C4"):
        failed = an.runs[("sampled", "rigid", c)].failed
        assert any(lab.startswith(c) and (("FAILED" in lab) == failed) for lab in labels), labels


# ------------------------------------------------------------ verdict logic on synthetic metrics


def _fake_run(ctrl, rms=1.0, ss=0.1, settle=1.0, failed=False):
    from types import SimpleNamespace

    msg = (f"{ctrl}/rigid: piston end-stop |x_cyl| >= x_lim1 (6)-(7) at t = 1 s; state: x_cyl=0.05"
           if failed else "ok")
    return SimpleNamespace(controller=ctrl, failed=failed, message=msg, metrics={
        "rms_force_error_N": rms, "max_force_error_N": 3 * rms, "steady_state_error_N": ss,
        "settling_time_s": settle, "K_e_hat_final": 1e4, "B_e_hat_final": 200.0,
        # the contact-force error's metrics (shown beside, not deciding under reading F_s)
        "rms_contact_force_error_N": rms, "max_contact_force_error_N": 3 * rms,
        "steady_state_contact_force_error_N": ss, "settling_time_contact_s": settle})


def _fake_analysis(runs_by_ctrl, mode="continuous", scenarios=("rigid", "adaptive")):
    from types import SimpleNamespace

    runs = {}
    for scen in scenarios:
        for ctrl, r in runs_by_ctrl.get(scen, runs_by_ctrl.get("*", {})).items():
            runs[(mode, scen, ctrl)] = r
    return SimpleNamespace(params=P0, runs=runs, D_p_alt=1e-8, sweeps={})


def _c1c2(rigid, adaptive):
    from hsea_analysis.sim.claims import _c1_beats_c2

    an = _fake_analysis({"rigid": dict(zip(("C1", "C2"), rigid)),
                         "adaptive": dict(zip(("C1", "C2"), adaptive))})
    return _c1_beats_c2(an, "continuous")


def test_c1_beats_c2_needs_two_working_runs_and_a_clear_margin():
    good, bad = _fake_run("C1", rms=1.0, settle=2.0), _fake_run("C2", rms=2.0, settle=5.0)
    assert _c1c2((good, bad), (good, bad)).verdict == "confirmed"
    # C2 failing is not a win for C1: the claim compares two working controllers
    c = _c1c2((good, _fake_run("C2", rms=1e-3, failed=True)), (good, bad))
    assert c.verdict == "not-reproduced" and "C2 failed" in c.consequence
    assert c.extra["per_scenario"] == {"rigid": None, "adaptive": True}
    # a near tie (5 % on RMS, 3 % on settling, equal steady-state) does not count as "beats"
    tie = _fake_run("C2", rms=1.05, ss=0.1, settle=2.06)
    c = _c1c2((good, bad), (good, tie))
    assert c.verdict == "not-reproduced" and c.extra["per_scenario"]["adaptive"] is False
    # exactly the 10 % margin on the settling time alone is enough ...
    c = _c1c2((good, bad), (good, _fake_run("C2", rms=1.0, settle=2.0 / 0.9)))
    assert c.verdict == "confirmed"
    # ... unless C1 is clearly worse on another metric (steady-state error 2x)
    c = _c1c2((good, bad), (good, _fake_run("C2", rms=2.0, ss=0.05, settle=5.0)))
    assert c.verdict == "not-reproduced"
    # never settling (nan) is worse than any settling time
    c = _c1c2((good, bad), (good, _fake_run("C2", rms=1.0, settle=float("nan"))))
    assert c.verdict == "confirmed"


def _c4(c1, c2, c3, c4):
    from hsea_analysis.sim.claims import _c4_worst

    return _c4_worst(_fake_analysis({"rigid": dict(C1=c1, C2=c2, C3=c3, C4=c4)},
                                    scenarios=("rigid",)), "continuous")


def test_c4_worst_needs_every_other_controller_working_and_clearly_better():
    ok = [_fake_run(c, rms=r) for c, r in (("C1", 0.1), ("C2", 5.0), ("C3", 6.0))]
    assert _c4(*ok, _fake_run("C4", rms=60.0)).verdict == "confirmed"
    assert _c4(*ok, _fake_run("C4", failed=True)).verdict == "confirmed"
    # C4 failed but so did C1: not-reproduced, and the check says which failed
    c = _c4(_fake_run("C1", failed=True), *ok[1:], _fake_run("C4", failed=True))
    assert c.verdict == "not-reproduced" and c.extra["failed_others"] == ["C1"]
    assert "C1" in c.consequence and "end-stop" in c.consequence
    # C3 within 10 % of C4: not clearly the worst
    c = _c4(*ok[:2], _fake_run("C3", rms=58.0), _fake_run("C4", rms=60.0))
    assert c.verdict == "not-reproduced" and "C3" in c.consequence


def test_drc_gains_check_rejects_a_run_that_completes_with_a_large_error():
    from hsea_analysis.sim.claims import _drc_gains

    sweep = {"grid": [1e-4, 1e-3], "ok": [True, False], "ok_ranges": [[1e-4, 1e-4]]}
    for ss, verdict in ((0.2 * P0.reference.F_max, "not-reproduced"),
                        (0.01 * P0.reference.F_max, "confirmed")):
        an = _fake_analysis({"*": {"C1": _fake_run("C1", ss=ss)}},
                            scenarios=("rigid",), mode="sampled")
        an.runs[("continuous", "rigid", "C1")] = _fake_run("C1")
        an.sweeps = {"k2/C1/rigid": sweep, "beta_p/C1/rigid": sweep, "dt/C1/rigid": sweep}
        c = _drc_gains(an)
        assert c.verdict == verdict, c.evidence
    assert "steady-state error" in _drc_gains_consequence_for(0.2 * P0.reference.F_max)


def _drc_gains_consequence_for(ss):
    from hsea_analysis.sim.claims import _drc_gains

    sweep = {"grid": [1e-4, 1e-3], "ok": [True, False], "ok_ranges": [[1e-4, 1e-4]]}
    an = _fake_analysis({"*": {"C1": _fake_run("C1", ss=ss)}}, scenarios=("rigid",),
                        mode="sampled")
    an.runs[("continuous", "rigid", "C1")] = _fake_run("C1")
    an.sweeps = {"k2/C1/rigid": sweep, "beta_p/C1/rigid": sweep, "dt/C1/rigid": sweep}
    return _drc_gains(an).consequence


# ------------------------------------------------------------ RK4 stability and failed-run rows


def test_too_stiff_environment_names_the_rk4_substeps_needed():
    """K_e = 1e13 N/m: load mode ~ sqrt((K_e + K_s)/m_load) = 3.16e5 rad/s, nearly undamped, so
    RK4 needs h |lambda| <= 2 sqrt(2) (imaginary-axis limit): substeps >= dt |lambda| / 2.83."""
    K_e = 1e13
    lam = np.sqrt((K_e + P0.plant.K_s) / P0.plant.m_load)
    closed_form = int(np.ceil(P0.run.dt * lam / (2 * np.sqrt(2))))
    res = simulate(P0, "C1", "rigid", continuous=True, K_e=K_e, t_final=0.02, on_failure="flag")
    rk = res.options["rk4"]
    assert res.failed and not rk["ok"]
    assert abs(rk["substeps_needed"] - closed_form) <= 1, (rk, closed_form)
    assert abs(np.hypot(*rk["lambda_fastest"]) - lam) < 1e-3 * lam
    assert "run.substeps = 10" in res.message and f">= {rk['substeps_needed']}" in res.message
    assert res.message.index("RK4") < res.message.index("end-stop")  # the cause comes first
    # with the substeps it names, the same run is stable and tracks
    ok = simulate(P0, "C1", "rigid", continuous=True, K_e=K_e, t_final=0.02,
                  substeps=rk["substeps_needed"])
    assert ok.options["rk4"]["ok"] and not ok.failed
    assert ok.metrics["max_force_error_N"] < 1e-3
    # the paper's set is far inside the region
    assert simulate(P0, "C1", "known", t_final=0.01).options["rk4"]["h_lambda_max"] < 0.5


def test_failed_run_rows_have_null_metrics_and_pass_the_schema():
    import json
    from pathlib import Path

    import jsonschema

    from hsea_analysis.sim import SimulationAnalysis

    bad = simulate(P0, "C1", "adaptive", continuous=True, K_e=1e13, t_final=0.02,
                   on_failure="flag")
    good = simulate(FAST_SAMPLED, "C1", "adaptive", t_final=0.3)
    an = SimulationAnalysis(params=P0, runs={("continuous", "adaptive", "C1"): bad,
                                             ("sampled", "adaptive", "C1"): good},
                            sweeps={}, sign_runs={}, D_p_alt=1e-8)
    s = an.summary()
    json.dumps(s, allow_nan=False)
    rows = {r["mode"]: r for r in s["scenarios"]}
    fr = rows["continuous"]
    for k in ("rms_force_error_N", "max_force_error_N", "steady_state_error_N",
              "K_e_hat_final", "B_e_hat_final"):
        assert fr[k] is None, k
    assert fr["failed"] and "RK4" in fr["message"]
    assert fr["t_failed_s"] == pytest.approx(bad.t_failed_s)
    assert fr["partial_metrics_until_failure"]["K_e_hat_final"] == bad.metrics["K_e_hat_final"]
    gr = rows["sampled"]
    assert gr["t_failed_s"] is None and "partial_metrics_until_failure" not in gr
    assert gr["K_e_hat_final"] == pytest.approx(good.K_e_hat[-1], rel=1e-12)
    schema = json.loads((Path(__file__).parents[1] / "hsea_analysis" / "report" /
                         "summary.schema.json").read_text())
    jsonschema.validate(s, schema["properties"]["simulation"])


def test_a_controller_without_a_declared_colour_gets_a_spare_one(monkeypatch):
    """plots.simulation: a new controller (C5) is drawn in a colour of its own, not a KeyError."""
    import matplotlib.colors as mcolors

    from hsea_analysis.plots import simulation as ps

    monkeypatch.setattr(ps, "CONTROLLERS", ("C1", "C2", "C3", "C4", "C5", "C6"))
    assert [ps._color(c) for c in ("C1", "C2", "C3", "C4")] == [
        "tab:blue", "tab:orange", "tab:green", "tab:red"]
    c5, c6 = ps._color("C5"), ps._color("C6")
    assert (c5, c6) == ("tab:purple", "tab:brown") and ps._color("C5") == c5
    declared = {mcolors.to_hex(v) for v in ps._COLORS.values()}
    assert all(mcolors.to_hex(ps._color(c)) not in declared for c in ("C5", "C6", "zz"))


def test_pump_speed_balances_the_oracles_flow_equation():
    """``w_op`` of the equilibrium against ``-phi F / alpha`` of the oracle's hydraulics."""
    from oracles.plant_python import hydraulic_coefficients

    from hsea_analysis.model.equilibrium import pump_speed

    rng = np.random.default_rng(5)
    m = plant_model(P0, form="derived")
    P = pack(P0)
    for _ in range(50):
        x2, F = rng.uniform(-0.02, 0.02), rng.uniform(-3000.0, 3000.0)
        alpha, _, phi = hydraulic_coefficients(x2, m)
        assert pump_speed(x2, F, P) == pytest.approx(-phi * F / alpha, rel=1e-13, abs=1e-300)


def test_the_soa_rk4_step_is_classical_rk4_of_the_oracle_plant():
    """One ``_soa_rk4`` step of several runs against RK4 on the oracle's rhs, run by run."""
    from hsea_analysis.model.plant import NPC, plant_consts
    from hsea_analysis.sim import kernel_soa as KS

    rng = np.random.default_rng(6)
    sets = [P0.replace("plant", D_p=P0.plant.D_p * f) for f in (0.7, 1.0, 1.3)]
    Ps = [pack(p) for p in sets]
    ms = [plant_model(p, form="derived", d1_on=False) for p in sets]
    nrun = len(Ps)
    c = np.empty((NPC, nrun))
    for j, P in enumerate(Ps):
        c[:, j] = plant_consts(P)
    xs = (rng.normal(size=(5, nrun)) * np.array([1e-3, 1e-2, 1e-2, 1e-2, 100])[:, None])
    w, ke = rng.normal(size=nrun) * 50, rng.uniform(1e4, 1e5, nrun)
    da, dm, de, h = 3.0, -2.0, 1.0, 1e-4
    expect = np.empty_like(xs)
    for j in range(nrun):
        mj = dataclasses.replace(ms[j], K_e=float(ke[j]))

        def f(x, d, mj=mj, j=j):
            out = rhs(0.0, x, w[j], mj)
            out[4] += d  # the tabulated d1 enters the flow equation (off in the oracle model)
            return out

        x = xs[:, j]
        k1 = f(x, da)
        k2 = f(x + 0.5 * h * k1, dm)
        k3 = f(x + 0.5 * h * k2, dm)
        k4 = f(x + h * k3, de)
        expect[:, j] = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    got = xs.copy()
    KS._soa_rk4(got, w, ke, da, dm, de, c, h)
    np.testing.assert_allclose(got, expect, rtol=1e-12, atol=1e-15)
    assert not np.array_equal(got, xs)


def test_run_custom_logs_equal_the_loop_with_nan_filled_logs_failed_runs_included():
    """run_custom allocates its logs without filling them (the loop writes the samples it
    reaches) and writes NaN after a failed run's last sample itself: bit for bit the logs of
    the compiled loop called with NaN-filled arrays, for runs that fail at different samples
    (C1 at 1 kHz diverges; C2 against the rigid environment hits the end-stop) and one that
    completes, of different lengths."""
    from hsea_analysis.model.layout import NC
    from hsea_analysis.sim import run_custom, scenario_setup

    for ctrl, scen, tf in (("C1", "rigid", (1.0, 0.3)), ("C2", "rigid", (P0.run.t_final, 0.05))):
        P, X0 = scenario_setup(P0, scen)
        Ps, t_final = np.stack([P, P]), np.array(tf)
        ts, logs, S = run_custom(P0, ctrl, Ps, X0, t_final=t_final, continuous=False)
        ns = np.round(t_final / P0.run.dt).astype(np.int64)
        nmax = int(ns.max()) + 1
        T, XL, WL = (np.full((2, nmax), np.nan), np.full((2, nmax, 5 + NC), np.nan),
                     np.full((2, nmax), np.nan))
        M, S2, FAIL = np.empty((2, K.N_METRICS)), np.zeros(2, np.int64), np.full((2, 6 + NC),
                                                                               np.nan)
        X0s = np.ascontiguousarray(np.broadcast_to(X0, (2, 5 + NC)))
        K.batch_log({"C1": 1, "C2": 2}[ctrl], Ps, X0s, P0.run.dt, ns, P0.run.substeps, False, T, XL, WL, M, S2, FAIL)
        assert S.tolist() == S2.tolist() and S[0] != 0, (ctrl, S)
        for j in range(2):
            np.testing.assert_array_equal(logs[j], XL[j, :ns[j] + 1])
            assert ts[j].shape == (ns[j] + 1,)
        last = int(np.count_nonzero(np.isfinite(logs[0][:, 0])))
        assert 0 < last < ns[0] + 1 and np.isnan(logs[0][last:]).all()


def test_read_only_inputs_reuse_the_compiled_loop_signature():
    """run_custom and simulate hand the compiled loop fresh writeable C arrays whatever they
    are given (a read-only broadcast view of the initial state would be another signature of
    the kernel, compiled again in each process that meets it): the loop's overloads after such
    calls have no read-only or non-C array argument, and the runs equal those of writeable input."""
    from hsea_analysis.model.layout import NC
    from hsea_analysis.sim import run_custom, scenario_setup

    P, X0 = scenario_setup(P0, "rigid")
    ro = np.broadcast_to(X0, (2, 5 + NC))  # read-only, already C-contiguous
    Ps = np.broadcast_to(P, (2, P.size))
    _, logs_ro, _ = run_custom(P0, "C2", Ps, ro, t_final=0.02, continuous=False)
    _, logs, _ = run_custom(P0, "C2", np.stack([P, P]), X0.copy(), t_final=0.02,
                            continuous=False)
    assert all(np.array_equal(a, b, equal_nan=True) for a, b in zip(logs_ro, logs))
    from numba import types

    for disp in (K.batch_log, K.run):
        for sig in disp.signatures:
            arrays = [a for a in sig if isinstance(a, types.Array)]
            assert all(a.mutable and a.layout == "C" for a in arrays), (disp.__name__, sig)


# round 7 (fuzz): bad keyword values of simulate() raised OverflowError / MemoryError / a
# TypeError of pack(), ran a run of zero steps, truncated substeps=1.5 to 1, or returned a NaN
# metric; each is now a ValueError naming the argument, raised before the kernel runs
BAD_SIMULATE = [
    (dict(dt=float("inf")), r"need finite dt > 0 s.*got dt=inf"),
    (dict(t_final=float("inf")), r"need finite dt > 0 s.*t_final=inf"),
    (dict(t_final=1e9), r"t_final / dt \* substeps = 1e\+09 s / 0.001 s \* 10 = 1e\+13 plant "
                        r"steps; at most 5e\+06"),
    (dict(dt=1e-12, t_final=0.01), r"= 1e\+11 plant steps; at most 5e\+06"),
    (dict(substeps=2 ** 70), r"substeps = 1.18e\+21 plant steps per control period; at most "
                             r"5e\+06"),
    (dict(t_final=0.0004), r"t_final = 0.0004 s is shorter than one control period dt = 0.001 s"),
    (dict(substeps=1.5), r"substeps must be a whole number >= 1; got 1.5"),
    (dict(substeps=True), r"substeps must be a number; got bool True"),
    (dict(dt="abc"), r"dt must be a number; got str 'abc'"),
    (dict(settle_band=float("nan")), r"settle_band must be a finite band > 0 N; got nan"),
    (dict(settle_band=-1.0), r"settle_band must be a finite band > 0 N; got -1.0"),
    (dict(foo=1), r"unknown scenario override 'foo'; did you mean 'form'\?"),
    (dict(x0=[1.0, 2.0]), r"x0 must be 5 numbers, the plant state .*got \[1.0, 2.0\]"),
    (dict(F_div=float("nan")), r"F_div must be > 0; got nan"),
]


@pytest.mark.parametrize("kw, pattern", BAD_SIMULATE, ids=[str(k) for k, _ in BAD_SIMULATE])
def test_bad_simulate_arguments_are_value_errors_naming_them(kw, pattern, monkeypatch):
    def no_kernel(*a, **k):  # the checks come first: the kernel must not be reached
        raise AssertionError("the kernel ran")

    monkeypatch.setattr(K, "run", no_kernel)
    kw = {"t_final": 0.01, **kw}
    with pytest.raises(ValueError, match=pattern):
        simulate(P0, "C1", "rigid", **kw)


def test_bad_batch_and_custom_run_lengths_are_value_errors():
    from hsea_analysis.sim import run_custom

    with pytest.raises(ValueError, match=r"= 1e\+13 plant steps; at most 5e\+06"):
        simulate_batch(P0, "C1", "known", values={"K_e": [1e4]}, t_final=1e9)
    with pytest.raises(ValueError, match=r"substeps must be a whole number >= 1; got 2.5"):
        simulate_batch(P0, "C1", "known", values={"K_e": [1e4]}, substeps=2.5)
    P, X0 = pack(P0), np.zeros(10)
    with pytest.raises(ValueError, match=r"t_final must be finite and > 0 s; got \[inf\]"):
        run_custom(P0, "C2", P, X0, t_final=float("inf"), continuous=False)


@pytest.mark.parametrize("kw, pattern", [
    # round 8: run_custom truncated substeps=1.5 to 1 and took dt=inf; it now checks dt and
    # substeps as simulate does (one function, sim.run._step)
    (dict(substeps=1.5), r"substeps must be a whole number >= 1; got 1.5"),
    (dict(substeps=0), r"need finite dt > 0 s and substeps >= 1; got dt=0.001, substeps=0"),
    (dict(dt=float("inf")), r"need finite dt > 0 s and substeps >= 1; got dt=inf"),
    (dict(dt="abc"), r"dt must be a number; got str 'abc'"),
    # t_final = 1e9 s was a MemoryError from numpy: the logs' size is named first
    # (2 runs x 1e12 samples x 12 logged values x 8 bytes)
    (dict(t_final=1e9), r"the logs of 2 run\(s\) of up to t_final / dt = 1e\+09 s / 0.001 s "
                        r"= 1e\+12 control periods need 1.79e\+05 GiB; this machine has"),
    # t_final / dt beyond any float (an OverflowError) and a substeps beyond any int64 (a
    # numba TypingError)
    (dict(t_final=1e300, dt=1e-10), r"= inf control periods need inf GiB; this machine has"),
    (dict(substeps=1e300), r"substeps = 1e\+300 plant steps per control period; at most "
                           r"5e\+06 plant steps in all"),
])
def test_bad_custom_run_steps_are_value_errors_before_the_kernel(kw, pattern, monkeypatch):
    from hsea_analysis.sim import run_custom

    def no_kernel(*a, **k):
        raise AssertionError("the kernel ran")

    monkeypatch.setattr(K, "batch_log", no_kernel)
    P = pack(P0)
    kw = {"t_final": 0.01, **kw}
    with pytest.raises(ValueError, match=pattern):
        run_custom(P0, "C2", np.stack([P, P]), np.zeros(10), continuous=False, **kw)


@pytest.mark.parametrize("values, pattern", [
    ({"K_e": [1e4, -1e4]}, r"K_e must be > 0; got -10000.0 \(run 1\)"),  # was a numba
    ({"K_e": [0.0]}, r"K_e must be > 0; got 0.0 \(run 0\)"),  # SystemError (ZeroDivisionError)
    ({"K_e": [np.nan]}, r"K_e must be > 0; got nan \(run 0\)"),
    ({"B_e": [200.0, np.inf]}, r"B_e must be finite and >= 0; got inf \(run 1\)"),
    ({"m_cyl": [np.nan]}, r"m_cyl must be finite; got nan \(run 0\)"),
    ({"K_e": []}, r"values must give at least one run"),  # was an IndexError
])
def test_bad_batch_values_are_value_errors(values, pattern):
    # round 7 (fuzz): simulate_batch's values bypassed pack's checks
    with pytest.raises(ValueError, match=pattern):
        simulate_batch(P0, "C1", "known", values=values, t_final=0.01)


def test_bad_custom_run_shapes_are_value_errors():
    from hsea_analysis.model.layout import NP
    from hsea_analysis.sim import run_custom

    P = pack(P0)
    with pytest.raises(ValueError, match=rf"Ps must have shape \(m, {NP}\).*got shape \(1, 5\)"):
        run_custom(P0, "C2", P[:5], np.zeros(10), t_final=0.01, continuous=False)  # SystemError
    with pytest.raises(ValueError, match=r"t_final must be at least one control period dt = "
                                         r"0.001 s; got 1e-05 s"):
        run_custom(P0, "C2", P, np.zeros(10), t_final=1e-5, continuous=False)  # SystemError
