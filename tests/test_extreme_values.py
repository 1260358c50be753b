"""Values the parameter file accepts that used to abort the build: each analysis copes."""

import math

import numpy as np
import pytest

from hsea_analysis import frequency, validation
from hsea_analysis import sim as simulate
from hsea_analysis.frequency.full_order import _full_order, _full_order_points
from hsea_analysis.linear import full_order_loop, pid_integral_state
from hsea_analysis.params import paper_params
from hsea_analysis.sim.claims import _TOL_EST


def test_zero_environment_damping_estimate_check_is_computed():
    """B_e = 0 divided by zero in the estimates check; now B_e_hat is measured against the
    initial error |B_e_hat0|, and the verdict follows from the run's own final estimates."""
    p = paper_params().replace("environment", B_e=0.0)
    an = simulate.analyse(p, t_final=2.0)
    checks = {c.id: c for c in an.checks()}
    for mode in simulate.MODES:
        c = checks[f"sim-estimates-converge-{mode}"]
        r = an.runs[(mode, "adaptive", "C1")]
        Kf, Bf = c.extra["K_e_hat_final"], c.extra["B_e_hat_final"]
        # independent recomputation from the run's logged controller state
        assert Bf == pytest.approx(float(r.metrics["B_e_hat_final"]), rel=0, abs=0)
        dB = abs(Bf) / p.adaptation.B_e_hat0
        dK = abs(Kf - p.environment.K_e) / p.environment.K_e
        ok = not r.failed and dK < _TOL_EST and dB < _TOL_EST
        assert c.verdict == ("confirmed" if ok else "not-reproduced")
        if not r.failed:
            assert "relative to |B_e_hat0|" in c.evidence
            assert f"{100 * dB:.3g} % off" in c.evidence


def test_zero_integral_gain_has_no_c2_equilibrium_with_leakage():
    """pid_position.ki = 0: with leakage (w_op != 0) no C2 equilibrium exists at F_op != 0, a
    ValueError (not ZeroDivisionError/inf) that the studies report as the reason."""
    p = paper_params().replace("pid_position", ki=0.0)
    assert pid_integral_state(0.0, 0.0, -1.0) == 0.0
    assert pid_integral_state(2.0, 4.0, -1.0) == -0.5
    with pytest.raises(ValueError, match=r"pid_position.ki = 0"):
        pid_integral_state(1e-3, 0.0, -1.0)
    F = 0.5 * p.reference.F_max
    with pytest.raises(ValueError, match=r"pid_position.ki = 0"):
        frequency.study_loop(p, "C2", p.environment.K_e, p.environment.B_e, F, 0.0)
    with pytest.raises(ValueError, match=r"pid_position.ki = 0"):
        validation.operating_point(p, "C2", F)
    with pytest.raises(ValueError, match=r"pid_position.ki = 0"):
        full_order_loop(p, "C2", F_op=F, K_e=p.environment.K_e, B_e=p.environment.B_e,
                        x_cyl=0.0)


def test_zero_integral_gain_full_order_study_skips_with_reason():
    """The frequency analysis' full-order study runs: C2 at F_op != 0 is skipped with the
    reason; at F_op = 0 (w_op = 0) C2 is linearised, and the unused integral state is a pole
    at the origin (the Jacobian column of a state multiplied by ki = 0 is zero)."""
    p = paper_params().replace("pid_position", ki=0.0)
    st = _full_order(p)
    skipped = [s for s in st.skipped if s["controller"] == "C2"]
    ops, Ks = _full_order_points(p)
    base = _full_order(paper_params()).skipped
    # every C2 point with F_op != 0 is skipped (with the ki reason unless skipped for another)
    assert {(s["K_e"], s["F_op"], s["x_cyl"]) for s in skipped} >= {
        (K, F, x) for K in Ks for F, x in ops if F != 0.0} - {
        (s["K_e"], s["F_op"], s["x_cyl"]) for s in base if s["controller"] == "C2"}
    assert any("pid_position.ki = 0" in s["reason"] for s in skipped)
    # C1 does not use ki: the same points as with the paper's gains
    assert ([s for s in st.skipped if s["controller"] == "C1"]
            == [s for s in base if s["controller"] == "C1"])
    fo = frequency.study_loop(p, "C2", p.environment.K_e, p.environment.B_e, 0.0, 0.0)
    lam = np.abs(np.linalg.eigvals(fo.A))
    assert lam.min() < 1e-9 * lam.max()


def test_zero_leakage_and_zero_integral_gain_c2_operating_point():
    """L_p = 0 and ki = 0: w_op = 0, the integral state is 0 and the operating point exists."""
    p = paper_params().replace("plant", L_p=0.0).replace("pid_position", ki=0.0)
    _, X0 = validation.operating_point(p, "C2", 0.5 * p.reference.F_max)
    assert X0[5 + 2] == 0.0 and np.all(np.isfinite(X0))


def test_displacement_below_the_plausible_range_is_a_parameter_error():
    """D_p = 1e-12 m^3/rad (6e-6 cm^3/rev) is no pump: rejected with the range, not analysed."""
    from hsea_analysis.params import ParameterError

    with pytest.raises(ParameterError, match=r"plant\.D_p.*1e-09"):
        paper_params().replace("plant", D_p=1e-12)


@pytest.mark.parametrize("D_p", [1e-9, 3e-9])
def test_tiny_displacement_validation_operating_point(D_p):
    """The smallest plausible D_p keeps a finite operating point: w_op = -phi F / alpha grows
    as 1/D_p."""
    p0 = paper_params()
    p = p0.replace("plant", D_p=D_p)
    F = 0.5 * p.reference.F_max
    _, X0 = validation.operating_point(p0, "C2", F)
    _, X1 = validation.operating_point(p, "C2", F)
    assert math.isfinite(X1[5 + 2])
    assert X1[5 + 2] == pytest.approx(X0[5 + 2] * p0.plant.D_p / D_p, rel=1e-12)


def test_stiffness_change_after_the_run_is_untestable_not_nan():
    """Round 7 (fuzz): with the paper's t_switch = 5 s and a 3 s run (a file may shorten the
    run for studies that do not need the change), the variable-stiffness checks read 'peak
    ... nan N', 'settling C1 0 s' and said not-reproduced; now a check whose runs completed
    without reaching the change is untestable with the reason (a failed run is still the
    finding it was)."""
    p = paper_params().replace("run", t_final=3.0)
    an = simulate.analyse(p)
    checks = {c.id: c for c in an.checks()}
    pairs = {"sim-variable-stiffness": ("C1",), "sim-peaking": ("C1", "C4"),
             "sim-c1-faster-softer": ("C1", "C2")}
    untestable = 0
    for mode in simulate.MODES:
        for name, ctrls in pairs.items():
            c = checks[f"{name}-{mode}"]
            runs = [an.runs[(mode, "variable", k)] for k in ctrls]
            if any(r.failed for r in runs):
                assert c.verdict == "not-reproduced" and not c.error
                continue
            assert all(r.t[-1] < p.environment.t_switch for r in runs)  # the runs end first
            assert c.verdict == "untestable", c
            assert "t_switch = 5 s comes after the end of the run (3 s)" in c.error
            assert "nan" not in c.evidence and "n/a" not in c.evidence
            untestable += 1
    assert untestable >= 3  # the continuous runs complete
