"""The stiffness-change reading 'ramp' (reading.stiffness_change): kernels against closed forms.

Truths: the linear ramp K_e(t) = K_e + (K_e_final - K_e)(t - t_switch)/T written out by hand
(numpy, not the kernel's ramp_stiffness), the contact force recomputed from the returned
trajectories, the single run for a batch row, and the step reading's jump ΔK_e (x_load - x_e).
"""

from __future__ import annotations

import numpy as np
import pytest

from hsea_analysis.model.reference import force_reference
from hsea_analysis.params import paper_params
from hsea_analysis.sim import simulate, simulate_batch

P0 = paper_params()
FAST = P0.replace("reference", t_start=0.05, t_rise=0.2).replace("drc", k2=5000.0)
T_FINAL, T_SWITCH, RAMP = 2.0, 0.7, 0.5
RAMPED = FAST.replace(**{"reading.stiffness_change": "ramp",
                         "reading.stiffness_change_duration": RAMP})


def _by_hand(t, P):
    K0, K1, ts, T = P["K_e"], P["K_e_final"], P["t_switch"], P["K_e_ramp"]
    f = np.clip((t - ts) / T, 0.0, 1.0)
    return K0 + (K1 - K0) * f


def _run(p, continuous):
    return simulate(p, "C1", "variable", continuous=continuous, t_final=T_FINAL,
                    t_switch=T_SWITCH)


@pytest.mark.parametrize("continuous", [False, True])
def test_ramp_contact_metrics_equal_the_hand_written_ramp(continuous):
    """The kernel's contact-force metrics (its F_e uses the compiled stiffness) equal numpy's
    from the trajectories with the ramp written out by hand."""
    r = _run(RAMPED, continuous)
    assert not r.failed, r.message
    P = r.options["P"]
    assert P["K_e_ramp"] == RAMP
    K = _by_hand(r.t, P)
    assert np.allclose(r.K_e, K, rtol=1e-14, atol=0)
    mid = np.argmin(np.abs(r.t - (T_SWITCH + 0.4 * RAMP)))
    assert K[mid] == pytest.approx(P["K_e"] + (P["K_e_final"] - P["K_e"])
                                   * (r.t[mid] - T_SWITCH) / RAMP, rel=1e-14)
    F_e = K * (r.x[:, 0] - P["x_e"]) + P["B_e"] * r.x[:, 2]
    ec = force_reference(r.t, RAMPED.reference, order=0)[0] - F_e
    last = r.t >= r.t[-1] - 1.0 - 1e-12
    m = r.metrics
    assert m["rms_contact_force_error_N"] == pytest.approx(np.sqrt(np.mean(ec ** 2)), rel=1e-12)
    assert m["max_contact_force_error_N"] == pytest.approx(np.max(np.abs(ec)), rel=1e-12)
    assert m["steady_state_contact_force_error_N"] == pytest.approx(
        np.mean(np.abs(ec[last])), rel=1e-12)


def test_ramp_has_no_contact_force_jump_and_the_step_has_one():
    """At t_switch the step's contact error jumps by -ΔK_e (x_load - x_e); the ramp's changes
    by less than 5 % of that from one sample to the next."""
    step, ramp = _run(FAST, False), _run(RAMPED, False)
    k = int(np.searchsorted(step.t, T_SWITCH))
    P = step.options["P"]
    jump = -(P["K_e_final"] - P["K_e"]) * (step.x[k, 0] - P["x_e"])
    assert step.E_contact[k] - step.E_contact[k - 1] == pytest.approx(jump, rel=0.05)
    d = np.abs(np.diff(ramp.E_contact[k - 5:k + int(RAMP / RAMPED.run.dt) + 5]))
    assert d.max() < 0.05 * abs(jump)


def test_ramp_batch_row_equals_the_single_run():
    """The vectorised SoA batch (its own inlined stiffness) gives the single run's metrics."""
    Kf = np.array([1.1e4, 1.3e4])
    b = simulate_batch(RAMPED, "C1", "variable", values={"K_e_final": Kf}, t_final=T_FINAL,
                       t_switch=T_SWITCH)
    for j, K in enumerate(Kf):
        r = simulate(RAMPED.replace("environment", K_e_final=float(K)), "C1", "variable",
                     t_final=T_FINAL, t_switch=T_SWITCH)
        # (K_e_hat_final is left out: batch and single run differ by ~0.4 N/m there with the
        # step reading as well, a difference that predates the ramp)
        for name, key in (("rms_E", "rms_force_error_N"), ("max_E", "max_force_error_N"),
                          ("rms_E_contact", "rms_contact_force_error_N"),
                          ("max_E_contact", "max_contact_force_error_N")):
            assert b.metrics[name][j] == pytest.approx(r.metrics[key], rel=1e-12), name
