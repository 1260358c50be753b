"""Assumption envelopes: batched bisection, holds_for, the verdict step and the report's claims."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest

from hsea_analysis.envelopes import (
    ALL_CRITERIA,
    Criterion,
    bisect_batched,
    evaluate_criterion,
    sig3,
)
from hsea_analysis.envelopes.analysis import assumption_point
from hsea_analysis.envelopes.criteria import batch_metrics
from hsea_analysis.ledger.verdicts import apply_envelopes, judge
from hsea_analysis.params import paper_params


def test_bisection_matches_a_closed_form_boundary_in_one_call_per_round():
    """Two brackets (log and linear) of f(v) = v < b, bisected together."""
    b_log, b_lin = math.sqrt(2) * 1e-7, -math.pi * 1e-3
    calls = []

    def ev(batch):
        calls.append(len(batch))
        return [v < (b_log if i == 0 else b_lin) for i, v in batch]

    found = bisect_batched([(1e-8, 1e-5, True, True, 1e-5 - 1e-8),
                            (-5e-3, 5e-3, True, False, 1e-2)], ev)
    assert sig3(found[0]) == sig3(b_log)
    assert sig3(found[1]) == sig3(b_lin)
    assert max(calls) == 2 and len(calls) < 40


def _synthetic(fn, name="synthetic"):
    return Criterion(name, ("eq37-pid-gains",), "sim-pid-gains-displacement", "test",
                     ("plant.D_p",), False, lambda pts: [fn(p.params) for p in pts])


def test_envelope_boundary_interval_and_conditional_verdict():
    p = paper_params()
    b = 4.2137e-7
    res = evaluate_criterion(p, _synthetic(lambda q: q.plant.D_p <= b))
    (e,) = res["envelope"]
    assert e["boundary"] == [sig3(b)]
    lo = e["range"][0]
    assert e["holds_for"] == [[lo, sig3(b)]]
    verdicts, _ = judge([])
    by = {v.claim.id: v for v in apply_envelopes(verdicts, {"criteria": [res]})}
    v = by["eq37-pid-gains"]
    assert v.verdict == "conditional"
    assert "plant.D_p in [" in v.condition and "4.21e-07" in v.condition


@pytest.mark.parametrize("value", [True, False])
def test_criterion_everywhere_or_nowhere_keeps_the_rule_verdict(value):
    p = paper_params()
    res = evaluate_criterion(p, _synthetic(lambda q: value))
    assert res["all_hold"] is value and res["none_hold"] is (not value)
    verdicts, _ = judge([])
    before = {v.claim.id: v.verdict for v in verdicts}
    after = {v.claim.id: v for v in apply_envelopes(verdicts, {"criteria": [res]})}
    assert after["eq37-pid-gains"].verdict == before["eq37-pid-gains"]
    assert after["eq37-pid-gains"].condition is None
    assert after["eq37-pid-gains"].envelope[0]["holds_for"] == (
        [list(res["envelope"][0]["range"])] if value else [])


@pytest.fixture(scope="module")
def summary(report):
    return json.loads((report / "summary.json").read_text())


def _inside(v, ivs):
    return any(lo <= v <= hi for lo, hi in ivs)


def test_holds_for_agrees_with_every_evaluated_point(summary):
    n = 0
    for c in summary["envelopes"]["criteria"]:
        for e in c["envelope"]:
            for v, r in e["points"]:
                if "range" in e:
                    # a point on a boundary (3 s.f.) is not decided by the intervals
                    if any(math.isclose(v, b, rel_tol=1e-3) for b in e["boundary"]):
                        continue
                    assert _inside(v, e["holds_for"]) is r, (c["criterion"], e, v)
                else:
                    assert (v in e["holds_for"]) is r
                n += 1
    assert n > 50


def test_each_boundary_confirmed_on_both_sides_by_criterion_and_simulation(summary):
    """boundary x (1 -+ 1e-2): the criterion differs, and so does a nonlinear batch run."""
    p = paper_params()
    declared = {a.key: a for a in p.assumptions()}
    crits = {c.name: c for c in ALL_CRITERIA}
    seen = 0
    for c in summary["envelopes"]["criteria"]:
        crit = crits[c["criterion"]]
        for e in c["envelope"]:
            a = declared[e["assumption"]]
            for b in e["boundary"]:
                pts = [assumption_point(p, a, b * f) for f in (1 - 1e-2, 1 + 1e-2)]
                below, above = crit.evaluate(pts)
                assert below != above, (c["criterion"], e["assumption"], b)
                if crit.name == "c1-sampled":  # the linear C1 loop: the nonlinear run must agree
                    _, S = batch_metrics(pts, "C1", "rigid")
                    assert [s == 0 for s in S] == [below, above]
                seen += 1
    assert seen >= 1


def test_report_claims_carry_their_envelopes(summary):
    claims = {c["id"]: c for c in summary["claims"]}
    crit_names = {c["criterion"]: c for c in summary["envelopes"]["criteria"]}
    for crit in ALL_CRITERIA:
        c = crit_names[crit.name]
        # the criterion at the chosen values reproduces the deciding check's verdict
        chk = [k for k in summary["checks"] if k["id"] == crit.check]
        assert chk and (chk[0]["verdict"] == "confirmed") is c["holds_chosen"]
        for cid in crit.claims:
            env = [e for e in claims[cid]["envelope"] if e["criterion"] == crit.name]
            assert {e["assumption"] for e in env} == {e["assumption"] for e in c["envelope"]}
            for e in env:
                assert set(e) >= {"assumption", "range", "holds_for", "boundary"}
    verdicts = {k["id"]: k["verdict"] for k in summary["checks"]}
    for cl in summary["claims"]:
        deciding = [c for c in summary["envelopes"]["criteria"]
                    if cl["id"] in c["claims"] and c["decides"]]
        flipping = {c["check"] for c in deciding if not (c["all_hold"] or c["none_hold"])}
        others_ok = all(verdicts[k] == "confirmed" for k in cl["checks"] if k not in flipping)
        mixed = bool(flipping) and others_ok
        assert (cl["verdict"] == "conditional") is mixed
        assert (cl["condition"] is not None) is mixed


def test_the_check_criteria_share_runs_only_inside_an_analysis(monkeypatch):
    """Inside shared_runs() a sampled run is computed once per parameter set and shared;
    outside, nothing is kept (a run's logs are about 1.4 MB), and evaluate_criterion and
    analyse leave nothing behind."""
    from hsea_analysis.envelopes import analysis as ea
    from hsea_analysis.envelopes import check_criteria as cc

    calls = []
    real = cc.simulate

    def counting(*args, **kw):
        calls.append(args[:3])
        return real(*args, **kw)

    monkeypatch.setattr(cc, "simulate", counting)
    p = paper_params()
    q = p.replace(**{"plant.D_p": 1.1 * p.plant.D_p})
    run = ("C1", "rigid", "corrected")  # the paper's DRC gains diverge at once: a short run
    cc._sampled_run(p, *run)
    cc._sampled_run(p, *run)
    assert len(calls) == 2 and cc._SHARED is None
    calls.clear()
    with cc.shared_runs():
        first = cc._sampled_run(p, *run)
        with cc.shared_runs():  # a nested block shares the outer memo
            assert cc._sampled_run(p, *run) is first
        assert cc._sampled_run(p, *run) is first
        cc._sampled_run(q, *run)  # another parameter set: its own run
    assert len(calls) == 2 and cc._SHARED is None
    crit = next(c for c in cc.CHECK_CRITERIA if c.name == "drc-works")
    calls.clear()
    ea.evaluate_criterion(p, dataclasses.replace(crit, reads=("plant.D_p",)), n=3)
    assert calls and len(calls) == len(set(calls)) and cc._SHARED is None
    monkeypatch.setattr(ea, "ALL_CRITERIA", ())
    assert ea.analyse(p).results == [] and cc._SHARED is None
