"""Both force errors (issue 12): E = F_r - F_s and the contact-force error F_r - F_e.

Truths: numpy recomputed from the returned trajectories (F_e = K_e(t) (x_load - x_e) +
B_e xdot_load with the packed K_e, K_e_final, t_switch, x_e, B_e), the single run for a batch
row, the closed-form jump Delta K_e (x_load - x_e) at the stiffness step, and the deciding
definition named by ``reading.force_error``.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from hsea_analysis.model.reference import force_reference
from hsea_analysis.params import paper_params
from hsea_analysis.sim import simulate, simulate_batch
from hsea_analysis.sim import claims as sim_claims

P0 = paper_params()
FAST = P0.replace("reference", t_start=0.05, t_rise=0.2)
FAST_SAMPLED = FAST.replace("drc", k2=5000.0)  # stable at 1 kHz (the paper's 5e4 is not)
T_FINAL, T_SWITCH = 1.5, 0.7


def _variable(continuous):
    p = FAST if continuous else FAST_SAMPLED
    return simulate(p, "C1", "variable", continuous=continuous, t_final=T_FINAL,
                    t_switch=T_SWITCH)


def _numpy_contact_error(r, params):
    P = r.options["P"]
    t, x = r.t, r.x
    K_e = np.where(t >= P["t_switch"], P["K_e_final"], P["K_e"])
    F_e = K_e * (x[:, 0] - P["x_e"]) + P["B_e"] * x[:, 2]
    F_r = force_reference(t, params.reference, order=0)[0]
    return t, F_r - F_e


def _settle(t, e, band, t_from):
    """Settling time by a plain loop: last sample after t_from outside the band."""
    last = None
    for k in range(len(t)):
        if t[k] >= t_from and abs(e[k]) > band:
            last = k
    if last is None:
        return 0.0
    return math.nan if last == len(t) - 1 else t[last + 1] - t_from


@pytest.mark.parametrize("continuous", [False, True])
def test_contact_metrics_equal_numpy_from_trajectories(continuous):
    p = FAST if continuous else FAST_SAMPLED
    r = _variable(continuous)
    assert not r.failed, r.message
    t, ec = _numpy_contact_error(r, p)
    m = r.metrics
    last = t >= t[-1] - 1.0 - 1e-12
    truth = {
        "rms_contact_force_error_N": float(np.sqrt(np.mean(ec ** 2))),
        "max_contact_force_error_N": float(np.max(np.abs(ec))),
        "steady_state_contact_force_error_N": float(np.mean(np.abs(ec[last]))),
    }
    for k, v in truth.items():
        assert m[k] == pytest.approx(v, rel=1e-12, abs=1e-12), k
    band = 0.01 * p.reference.F_max
    st = _settle(t, ec, band, p.reference.t_start + p.reference.t_rise)
    if math.isnan(st):
        assert math.isnan(m["settling_time_contact_s"])
    else:
        assert m["settling_time_contact_s"] == pytest.approx(st, rel=1e-12, abs=1e-12)
    assert np.allclose(r.E_contact, ec, rtol=0, atol=1e-12 * max(1.0, np.max(np.abs(ec))))
    # E = F_r - F_s is unchanged and different from the contact error
    assert m["rms_force_error_N"] == pytest.approx(float(np.sqrt(np.mean(r.E ** 2))), rel=1e-12)
    assert abs(m["max_contact_force_error_N"] - m["max_force_error_N"]) > 1e-3


@pytest.mark.parametrize("continuous", [False, True])  # vectorised (SoA) and per-run kernels
def test_batch_row_equals_single_run(continuous):
    p = FAST if continuous else FAST_SAMPLED
    K_f = np.array([1.1e4, 1.5e4])
    b = simulate_batch(p, "C1", "variable", values={"K_e_final": K_f}, continuous=continuous,
                       t_final=T_FINAL, t_switch=T_SWITCH)
    for j, kf in enumerate(K_f):
        r = simulate(p, "C1", "variable", continuous=continuous, t_final=T_FINAL,
                     t_switch=T_SWITCH, K_e_final=float(kf))
        assert b.status[j] == 0 and not r.failed
        for bk, sk in (("rms_E_contact", "rms_contact_force_error_N"),
                       ("max_E_contact", "max_contact_force_error_N"),
                       ("mean_abs_E_contact_last_s", "steady_state_contact_force_error_N"),
                       ("rms_E", "rms_force_error_N")):
            assert b.metrics[bk][j] == pytest.approx(r.metrics[sk], rel=1e-12, abs=1e-12), bk


@pytest.mark.parametrize("continuous", [False, True])
def test_stiffness_step_jumps_contact_error_only(continuous):
    """At t_switch F_e jumps by (K_e_final - K_e)(x_load - x_e) while F_s is continuous."""
    r = _variable(continuous)
    P = r.options["P"]
    k = int(np.argmax(r.t >= P["t_switch"]))
    dK = P["K_e_final"] - P["K_e"]
    jump = -dK * (r.x[k, 0] - P["x_e"])  # the change of F_r - F_e the step implies
    d_contact = r.E_contact[k] - r.E_contact[k - 1]
    d_smooth = abs(r.E_contact[k - 1] - r.E_contact[k - 2])  # one sample without the step
    assert abs(jump) > 1.0  # N: a real jump at this state
    assert abs(d_contact - jump) <= 3 * d_smooth + 1e-9 * abs(jump)
    assert abs(d_contact - jump) < 0.05 * abs(jump)
    # E = F_r - F_s moves by a smooth one-sample amount, far below the jump
    dE = abs(r.E[k] - r.E[k - 1])
    assert dE <= 3 * abs(r.E[k - 1] - r.E[k - 2]) + 1e-9 * abs(jump)
    assert dE < 0.05 * abs(jump)


def _light_analysis(params):
    """The four runs :func:`sim_claims._variable` reads, continuous control, short."""
    runs = {("continuous", "variable", c): simulate(params, c, "variable", continuous=True,
                                                    t_final=T_FINAL, t_switch=T_SWITCH,
                                                    on_failure="flag")
            for c in ("C1", "C2", "C3", "C4")}
    return SimpleNamespace(params=params, runs=runs, D_p_alt=params.plant.D_p)


def test_reading_force_error_picks_the_deciding_definition():
    out = {}
    for d in ("F_s", "F_e"):
        p = FAST.replace("reading", force_error=d).replace("environment", t_switch=T_SWITCH)
        an = _light_analysis(p)
        c = sim_claims._judged(sim_claims._variable, an, "continuous")
        out[d] = c
        fe = c.extra["force_error"]
        assert fe["judged_on"] == d and fe["other"] == {"F_s": "F_e", "F_e": "F_s"}[d]
        label = sim_claims.FORCE_ERRORS[d]["label"]
        assert c.evidence.startswith(f"[judged on {label} (reading.force_error = {d})")
        # the verdict is the criterion re-checked on the deciding metric
        r = an.runs[("continuous", "variable", "C1")]
        ss = r.metrics[sim_claims.FORCE_ERRORS[d]["ss"]]
        dK = abs(r.metrics["K_e_hat_final"] - p.environment.K_e_final) / p.environment.K_e_final
        want = (not r.failed) and dK < 0.05 and ss < 0.01 * p.reference.F_max
        assert c.verdict == ("confirmed" if want else "not-reproduced")
        assert f"mean |{label}| last second {ss:.3g} N" in c.evidence
    # each names the other's verdict
    assert out["F_s"].extra["force_error"]["verdict_other"] == out["F_e"].verdict
    assert out["F_e"].extra["force_error"]["verdict_other"] == out["F_s"].verdict
    assert out["F_s"].evidence != out["F_e"].evidence
