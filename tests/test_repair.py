"""hsea_analysis.repair: the repairs of the paper's set rebuilt from the TOMLs they write,
a known-answer search (Routh-Hurwitz boundary of a third-order loop), and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hsea_analysis.cli import main
from hsea_analysis.envelopes.criteria import CRITERIA, Point, batch_metrics, c1_sampled_radius
from hsea_analysis.lmi.prop1 import ultimate_bounds
from hsea_analysis.params import load_params, paper_params
from hsea_analysis.repair import write_repairs
from hsea_analysis.repair.run import QUICK, _repair_pid
from hsea_analysis.repair.search import boundary_on_ray, local_multistart
from hsea_analysis.repair.space import DesignSpace
from hsea_analysis.sim import kernel as _k
from hsea_analysis.sim.study import WORKS_SS_FRACTION


@pytest.fixture(scope="module")
def repaired(tmp_path_factory, stage_result):
    """The repairs of the paper's set as the report's repairs stage computes them in this run
    (``repair_all(params, QUICK)``: the quick search effort, PID gains searched jointly with
    adaptation.gain_K at once; the PID-only attempt first and its fallback are tested in
    :func:`test_pid_alone_falls_back_to_the_joint_answer`): how hard the search looks is not
    what these tests check, that what it writes rebuilds and holds is."""
    out = tmp_path_factory.mktemp("repairs")
    p = paper_params()
    analysis = stage_result("paper", "repairs")
    assert analysis.params == p
    write_repairs(p, analysis.repairs, out)
    return p, {r.claim: r for r in analysis.repairs}, out


def _plant_unchanged(p, q):
    for sec in ("plant", "environment", "disturbance", "run", "controller"):
        assert getattr(p, sec) == getattr(q, sec), sec


def test_c1_repair_rebuilt_from_toml_is_stable_at_1khz_and_tracks(repaired):
    p, reps, out = repaired
    r = reps["c1-sampled"]
    assert r.found and r.holds == "across the envelope"
    q = load_params(out / r.file)
    _plant_unchanged(p, q)
    assert q.run.dt == 1e-3
    assert set(r.changed) <= {"drc.k1", "drc.k2", "drc.k3"}
    for key, (_, new) in r.changed.items():
        assert getattr(q.drc, key.split(".")[1]) == new
    # the claim's own criterion, re-run on the loaded file; the paper's set fails it
    crit = next(c for c in CRITERIA if c.name == "c1-sampled")
    assert not crit.holds(p) and crit.holds(q)
    assert c1_sampled_radius(q) < 1.0
    # across the envelope of plant values: each declared end of beta_e, D_p, F_max, x_lim1
    declared = {a.key: a for a in q.assumptions()}
    for key in ("plant.beta_e", "plant.D_p", "reference.F_max", "plant.x_lim1"):
        for end in declared[key].range:
            assert c1_sampled_radius(q.replace(**{key: end})) < 1.0, (key, end)
    # and it tracks: the paper's C1 scenarios complete with a small force error
    for scen in ("rigid", "adaptive", "variable"):
        M, S = batch_metrics([Point(q)], "C1", scen)
        assert S[0] == 0
        assert M[0, _k.METRIC_NAMES.index("mean_abs_E_last_s")] < WORKS_SS_FRACTION * 100.0


def test_c1_margin_to_failure_is_a_boundary(repaired):
    """k2 multiplied by its stated up-margin: holds 2 % inside it, fails 2 % beyond it."""
    p, reps, out = repaired
    r = reps["c1-sampled"]
    q = load_params(out / r.file)
    m = r.margins_to_failure["drc.k2"]
    assert not m["up_open"]
    k2 = q.drc.k2
    assert c1_sampled_radius(q.replace(**{"drc.k2": k2 * m["up"] / 1.02})) < 1.0
    assert c1_sampled_radius(q.replace(**{"drc.k2": k2 * m["up"] * 1.02})) >= 1.0


def test_robust_repair_meets_corrected_14_and_keeps_1khz_stable(repaired):
    p, reps, out = repaired
    r = reps["prop1-robust-gain"]
    assert r.found
    q = load_params(out / r.file)
    _plant_unchanged(p, q)
    b = ultimate_bounds(q, with_lmi=False)   # independent: the lmi module's (14) numbers
    assert q.drc.k3s2 >= 0.0                  # (14)(ii)
    assert q.drc.k3s2 >= b.k_s2_arc           # (14)(i): k3s2 >= h^2 / (4 eps3)
    assert c1_sampled_radius(q, "printed") < 1.0
    assert not (p.drc.k3s2 >= ultimate_bounds(p, with_lmi=False).k_s2_arc)


def test_pid_alone_falls_back_to_the_joint_answer(repaired):
    """With the PID-only attempt first (``pid_alone``, as ``hsea-report repair``): PID gains
    alone are not verified (C4 adaptive), so the joint search with adaptation.gain_K runs,
    and its answer is the report's joint-at-once one (the searches are seeded), the attempt
    kept in ``search["pid_only"]``.  Margins are left out here (``with_margins=False``):
    they are a function of the claim, the repaired set and the changed keys compared below,
    and the joint repair's are the report's."""
    p, reps, _ = repaired
    at_once = reps["pid-works"]
    assert "pid_only" not in at_once.search
    r = _repair_pid(p, {**QUICK, "pid_alone": True}, with_margins=False)
    assert r.found, r.why
    alone = r.search["pid_only"]
    assert "C4 adaptive" in alone["why_not_verified"]
    assert set(alone["changed"]) <= {"pid_position.kp", "pid_position.ki", "pid_position.kd",
                                     "pid_force.kp", "pid_force.ki", "pid_force.kd"}
    assert {k: v for k, v in r.search.items() if k != "pid_only"} == at_once.search
    assert r.params == at_once.params
    for f in ("claim", "check", "what", "found", "changed", "objective", "verified", "holds",
              "why", "file", "note"):
        assert getattr(r, f) == getattr(at_once, f), f
    assert r.margins_to_failure == {} != at_once.margins_to_failure


def test_pid_joint_repair_rebuilt_from_toml(repaired):
    """PID gains alone are not verified (C4 adaptive: the test above); jointly with
    adaptation.gain_K the six runs work: rebuilt from the TOML, each run re-run and the
    claim's criterion re-checked."""
    p, reps, out = repaired
    r = reps["pid-works"]
    assert r.found, r.why
    q = load_params(out / r.file)
    _plant_unchanged(p, q)
    assert q.plant.D_p == p.plant.D_p
    assert set(r.changed) <= {"pid_position.kp", "pid_position.ki", "pid_position.kd",
                              "pid_force.kp", "pid_force.ki", "pid_force.kd",
                              "adaptation.gain_K"}
    assert q.adaptation.gain_K == r.changed["adaptation.gain_K"][1] != p.adaptation.gain_K
    thr = WORKS_SS_FRACTION * q.reference.F_max
    for c, s in (("C2", "rigid"), ("C2", "adaptive"), ("C3", "rigid"), ("C3", "adaptive"),
                 ("C4", "rigid"), ("C4", "adaptive")):
        M, S = batch_metrics([Point(q)], c, s)
        assert S[0] == 0 and M[0, _k.METRIC_NAMES.index("mean_abs_E_last_s")] < thr, (c, s)
    crit = next(c for c in CRITERIA if c.name == "pid-works")
    assert crit.holds(q) and not crit.holds(p)
    # the joint change is needed: the same PID gains at the file's gain_K fail C4 adaptive
    q0 = q.replace(**{"adaptation.gain_K": p.adaptation.gain_K})
    M, S = batch_metrics([Point(q0)], "C4", "adaptive")
    assert S[0] != 0 or M[0, _k.METRIC_NAMES.index("mean_abs_E_last_s")] >= thr


def test_estimates_repair_rebuilt_from_toml(repaired):
    """Adaptation gains and t_rise (on the C1 repair's gains): the C1 adaptive run's final
    estimates within 5 % of [K_e; B_e], re-run from the TOML; the initial estimates and the
    plant untouched; the ramp still ends by t_switch; the envelope failures are real."""
    p, reps, out = repaired
    r = reps["estimates-converge"]
    assert r.found, r.why
    q = load_params(out / r.file)
    _plant_unchanged(p, q)
    assert (q.adaptation.K_e_hat0, q.adaptation.B_e_hat0) == (p.adaptation.K_e_hat0,
                                                              p.adaptation.B_e_hat0)
    assert q.reference.t_start + q.reference.t_rise <= q.environment.t_switch
    crit = next(c for c in CRITERIA if c.name == "estimates-converge")
    assert "s43-estimates-follow" in crit.claims
    assert crit.holds(q) and not crit.holds(p)
    M, S = batch_metrics([Point(q)], "C1", "adaptive")
    Kf = M[0, _k.METRIC_NAMES.index("K_e_hat_final")]
    Bf = M[0, _k.METRIC_NAMES.index("B_e_hat_final")]
    assert S[0] == 0
    assert abs(Kf - q.environment.K_e) < 0.05 * q.environment.K_e
    assert abs(Bf - q.environment.B_e) < 0.05 * q.environment.B_e
    assert r.holds in ("across the envelope", "at the chosen point only")
    fails = r.verified["envelope"]["fails_at"]
    assert (r.holds == "at the chosen point only") == bool(fails)
    for f in fails[:2]:
        assert not crit.holds(q.replace(**{f["assumption"]: f["value"]})), f


def test_known_answer_routh_hurwitz_boundary():
    """s^3 + a2 s^2 + a1 s + K: stable iff K < a1 a2 (Routh-Hurwitz); start at 4 a1 a2.

    The search's boundary in the one gain K (here carried by drc.k1) lands within 1 %."""
    a2, a1 = 30.0, 200.0
    K_star = a1 * a2
    p = paper_params().replace(**{"drc.k1": 4.0 * K_star})
    space = DesignSpace(p, ("drc.k1",), span=100.0)

    def margin(x):
        K = math.exp(x[0])
        return -float(np.max(np.roots([1.0, a2, a1, K]).real))

    f = local_multistart(space, margin, n_starts=3)
    assert f.feasible
    assert math.exp(f.x[0]) == pytest.approx(K_star, rel=0.01)
    x, t_b = boundary_on_ray(space, f.x, lambda xs: [margin(v) > 0 for v in xs])
    K_b = math.exp(space.x0[0] + t_b * (f.x[0] - space.x0[0]))
    assert K_b == pytest.approx(K_star, rel=0.01)
    assert math.exp(x[0]) < K_star and margin(x) > 0       # the repair is inside


def test_cli_repair_bad_input_exit_2(tmp_path, capsys):
    assert main(["repair", "--params", str(tmp_path / "none.toml"), "--out",
                 str(tmp_path / "o")]) == 2
    assert "none.toml" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text('base = "paper"\n[drc]\nk2 = "-5 N*s/m"\n', encoding="utf-8")
    assert main(["repair", "--params", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "bad.toml" in err and "drc.k2" in err
