"""The envelope criteria that recompute a deciding check (envelopes.check_criteria): boundaries
against independent computations on both sides, the conditional proviso, check --json."""

from __future__ import annotations

import json
import math

import control
import numpy as np
import pytest

from hsea_analysis.envelopes import ALL_CRITERIA, bisect_batched, enveloped_claims
from hsea_analysis.envelopes.criteria import Point
from hsea_analysis.frequency.study import GM_LIMIT_DB, PM_LIMIT_DEG
from hsea_analysis.frequency.sweeps import ideal_sweep
from hsea_analysis.ledger import ENVELOPE_NOT_EVALUATED
from hsea_analysis.ledger.verdicts import apply_envelopes, judge
from hsea_analysis.params import paper_params
from hsea_analysis.sim import simulate_batch
from hsea_analysis.sim.study import WORKS_SS_FRACTION

CRIT = {c.name: c for c in ALL_CRITERIA}


def _boundary(crit, key, lo, hi, log=True):
    """Bisect ``crit`` over ``key`` in [lo, hi] (it must differ at the ends); the boundary
    and the points 1 % on either side of it."""
    p = paper_params()

    def at(v):
        return Point(p.replace(**{key: v}))

    h_lo, h_hi = crit.evaluate([at(lo), at(hi)])
    assert h_lo != h_hi, (crit.name, key, lo, hi)
    (b,) = bisect_batched([(lo, hi, h_lo, log, hi - lo)],
                          lambda batch: crit.evaluate([at(v) for _, v in batch]))
    below, above = crit.evaluate([at(b * (1 - 1e-2)), at(b * (1 + 1e-2))])
    assert below != above, (crit.name, key, b)
    return p, b, below, above


def test_drc_works_boundary_in_k2_agrees_with_the_soa_batch_kernel():
    """drc-works (simulate + the check's drc_works) against the vectorised SoA kernel of
    simulate_batch (another loop) at k2 = b(1 -+ 1 %)."""
    p, b, below, above = _boundary(CRIT["drc-works"], "drc.k2", 2000.0, 20000.0)
    assert 5000 < b < 15000
    ks = [b * (1 - 1e-2), b * (1 + 1e-2)]
    br = simulate_batch(p, "C1", "rigid", values={"k2": ks})
    works = [(s == 0) and m < WORKS_SS_FRACTION * p.reference.F_max
             for s, m in zip(br.status, br.metrics["mean_abs_E_last_s"])]
    assert works == [below, above]


def test_prop1_inner_loop_boundary_in_k2_is_where_the_sampled_radius_crosses_one():
    """prop1-inner-loop (sampled radius, then the continuous poles): at k2 = b(1 -+ 1 %) the
    largest |z| of the sampled loop is below 1, then above, and the continuous C1 loop is
    stable on both sides (so the sampled loop decides).  A nonlinear run cannot confirm this
    boundary: the paper's C1 runs complete on both sides (|z| = 0.999 vs 1.004 at one
    operating point, a growth too slow for a 10 s run)."""
    from hsea_analysis.envelopes.check_criteria import c1_continuous_stable
    from hsea_analysis.envelopes.criteria import c1_sampled_radius

    p, b, below, above = _boundary(CRIT["prop1-inner-loop"], "drc.k2", 2000.0, 20000.0)
    assert below and not above
    qs = [p.replace(**{"drc.k2": b * f}) for f in (1 - 1e-2, 1 + 1e-2)]
    rb = [c1_sampled_radius(q) for q in qs]
    assert rb[0] < 1.0 < rb[1]
    assert all(c1_continuous_stable(q) for q in qs)


def test_stiffness_margins_boundary_in_B_t_agrees_with_python_control():
    """stiffness-margins (the project's margins on the ideal loop) against python-control's
    stability_margins on the same transfer functions, at B_t = b(1 -+ 1 %)."""
    p, b, below, above = _boundary(CRIT["stiffness-margins"], "impedance.B_t", 30.0, 1000.0)
    for f, holds in ((1 - 1e-2, below), (1 + 1e-2, above)):
        sw = ideal_sweep(p.replace(**{"impedance.B_t": b * f}))
        L = sw.loop.L
        worst_pm, worst_gm = math.inf, math.inf
        for i in range(L.num.shape[0]):
            gm, pm, *_ = control.stability_margins(control.tf(L.num[i], L.den[i]))
            if np.isfinite(pm):
                worst_pm = min(worst_pm, pm)
            if np.isfinite(gm) and gm > 0:
                worst_gm = min(worst_gm, 20 * math.log10(gm))
        ok = worst_pm >= PM_LIMIT_DEG and worst_gm >= GM_LIMIT_DB
        assert bool(ok) is holds, (f, worst_pm, worst_gm)


@pytest.mark.parametrize("ctrl", ["C1", "C2"])
def test_port_passivity_agrees_with_python_control_at_every_envelope_end(ctrl):
    """port-passivity (the project's Re Y grid and poles) against python-control: the poles of
    the port's state space (control.poles) and Re Y(jw) from control's own frequency response
    on a dense grid, at both ends of each assumption it reads.

    control.ispassive is not used: at D_p = 1.59e-6 m^3/rad it calls the C2 port passive
    although the port is unstable and Re Y < 0 on 9.8-260 rad/s (see the notes)."""
    from hsea_analysis.frequency.full_order import _full_order_points, study_loop
    from hsea_analysis.frequency.passivity import PASSIVITY_REL_TOL

    crit = CRIT[f"port-passivity-{ctrl.lower()}"]
    p = paper_params()
    declared = {a.key: a for a in p.assumptions()}
    w = np.geomspace(1e-2, 1e6, 4000)
    n = 0
    for key in crit.reads:
        a = declared[key]
        for v in (a.range if a.range is not None else a.readings):
            q = p.replace(**{key: v})
            ops, _ = _full_order_points(q)
            fo = study_loop(q, ctrl, q.environment.K_e, q.environment.B_e, *ops[1])
            sys = fo.port_admittance().to_control(0)
            stable = bool(np.all(np.real(control.poles(sys)) < 0))
            Y = np.asarray(control.frequency_response(sys, w).complex).ravel()
            ok = stable and Y.real.min() >= -PASSIVITY_REL_TOL * np.abs(Y).max()
            assert crit.evaluate([Point(q)]) == [bool(ok)], (ctrl, key, v)
            n += 1
    assert n >= 6


def _fake(cid, verdict):
    from hsea_analysis.checks import Check

    return Check(id=cid, equations=(1,), claim="c", verdict=verdict, evidence="e",
                 section="test")


@pytest.mark.parametrize("other, expect", [("confirmed", "conditional"), ("gap", "gap")])
def test_a_flip_is_conditional_only_when_the_other_primary_checks_are_confirmed(other, expect):
    """remark3 has three primary checks; a flip of the margins criterion makes it
    conditional only if the two checks no criterion recomputes are confirmed."""
    checks = [_fake("freq-robust-stiffness-margins", "gap"),
              _fake("thm1-robust-stability", "confirmed"),
              _fake("freq-port-passivity-c1", other)]
    verdicts, _ = judge(checks)
    env = {"criteria": [{
        "criterion": "stiffness-margins", "check": "freq-robust-stiffness-margins",
        "claims": ["remark3"], "decides": True, "all_hold": False, "none_hold": False,
        "corners": [], "envelope": [{"assumption": "impedance.B_t", "unit": "N*s/m",
                                     "range": [30.0, 1000.0], "scale": "log",
                                     "points": [[30.0, False], [1000.0, True]],
                                     "holds_for": [[300.0, 1000.0]], "boundary": [300.0]}]}]}
    v = {x.claim.id: x for x in apply_envelopes(verdicts, env, checks)}["remark3"]
    assert v.verdict == expect
    assert (v.condition is not None) is (expect == "conditional")
    assert "300" in v.reason


def test_the_chosen_point_of_each_new_criterion_is_its_check_on_the_golden(golden_summary):
    """At the file's values every criterion gives its deciding check's verdict (golden)."""
    checks = {c["id"]: c["verdict"] for c in golden_summary["checks"]}
    p = paper_params()
    for crit in ALL_CRITERIA:
        if crit.check not in checks:
            continue
        assert crit.holds(p) is (checks[crit.check] == "confirmed"), crit.name


@pytest.fixture(scope="module")
def golden_summary():
    from pathlib import Path

    return json.loads((Path(__file__).parent / "golden" / "paper.summary.json").read_text())


def test_check_json_marks_the_enveloped_claims_and_agrees_with_the_report(report, tmp_path):
    """check --json: every claim an envelope criterion decides says so; where check runs all
    of a claim's evidence and no envelope applies, its verdict is the report's."""
    from hsea_analysis.cli import main

    out = tmp_path / "check.json"
    assert main(["check", "--json", str(out)]) == 0
    got = json.loads(out.read_text())["claims"]
    summary = {c["id"]: c for c in json.loads((report / "summary.json").read_text())["claims"]}
    env = enveloped_claims()
    compared = 0
    for c in got:
        assert c["envelope"] == (ENVELOPE_NOT_EVALUATED if c["id"] in env else None)
        if not c["not_run"]:
            s = summary[c["id"]]
            if c["envelope"] is None or s["verdict"] != "conditional":
                assert c["verdict"] == s["verdict"], c["id"]
                compared += 1
    assert compared >= 30
