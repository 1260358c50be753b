"""Tests of the ledger: coverage, computed verdicts, mutation sensitivity, error handling."""

from __future__ import annotations

import json

import pytest
import sympy as sp

from hsea_analysis import cli, ledger
from hsea_analysis.symbolic import paper_eqs as pe
from hsea_analysis import symbolic as sy
from hsea_analysis.symbolic import symbols as S
from hsea_analysis.checks import VERDICTS
from hsea_analysis.params import paper_params


@pytest.fixture(scope="module")
def checks(stage_result):
    """The full ledger of the paper's set: the report's ledger stage (``run_checks(params)``)
    of this run, computed once for the report and these tests."""
    return {c.id: c for c in stage_result("paper", "ledger")}


def _verdict(pid):
    (c,) = ledger.run_checks(paper_params(), ids=[pid])
    assert not c.error, c.error
    return c.verdict


def test_every_check_ran_and_ids_unique(checks):
    cs = list(checks.values())
    assert len(cs) == len({c.id for c in cs})
    assert all(not c.error for c in cs), [(c.id, c.error) for c in cs if c.error]
    assert all(c.verdict in VERDICTS for c in cs)
    assert all(c.evidence for c in cs)


def test_covers_every_numbered_equation_and_the_propositions(checks):
    covered = {e for c in checks.values() for e in c.equations}
    assert set(range(1, 40)) <= covered
    assert {"prop1", "prop2", "theorem1"} <= set(checks)


def test_known_findings(checks):
    expect = {
        "eq3-alpha": "erratum", "eq4-beta": "erratum", "eq5-varphi": "erratum",
        "eq7-volume-range": "erratum", "eq8-states": "erratum", "eq11-x5eq": "erratum",
        "eq12-z3dot": "erratum", "eq13-law": "confirmed", "eq14-conditions": "erratum",
        "eq16-cross-terms": "gap", "eq17-bound": "confirmed", "eq24-Vdot": "erratum",
        "prop2": "gap", "eq31-Fs": "erratum", "eq34-ess": "erratum", "theorem1": "gap",
        "eq33-char-poly": "confirmed", "eq37-pid-sign": "erratum", "eq38-pid-sign": "erratum",
        "eq36-k3s2": "erratum", "units-eq3": "erratum", "units-eq11": "erratum",
        "units-eq36": "erratum", "units-eq4": "confirmed", "eq18-28-29-static": "confirmed",
    }
    got = {k: checks[k].verdict for k in expect}
    assert got == expect
    for k, v in expect.items():
        if v == "erratum":
            assert checks[k].derived, k


MUTATIONS = [
    # (attribute, new value (callable on the old), check id, verdict before, verdict after)
    ("eq3_alpha", lambda old: sy.derive_hydraulics().alpha, "eq3-alpha", "erratum", "confirmed"),
    ("eq4_beta", lambda old: -old, "eq4-beta", "erratum", "confirmed"),
    ("eq5_varphi", lambda old: -old, "eq5-varphi", "erratum", "confirmed"),
    ("eq7_V_Bmax", lambda old: old.subs(S.x_lim2, S.x_lim1), "eq7-volume-range", "erratum",
     "confirmed"),
    ("eq8_rhs", lambda old: tuple(e.subs(pe.B_load, S.B_e) for e in old), "eq8-states",
     "erratum", "confirmed"),
    ("eq12_z3dot", lambda old: old.subs(S.x_v, S.x4), "eq12-z3dot", "erratum", "confirmed"),
    ("eq13_w_a", lambda old: old.subs(S.beta, -S.beta), "eq13-law", "confirmed", "erratum"),
    ("eq9_x4eq", lambda old: old.subs(S.k1, -S.k1), "eq9-z2", "confirmed", "erratum"),
    ("eq17_bound", lambda old: old.subs(S.eps3, -S.eps3), "eq17-bound", "confirmed", "erratum"),
    ("eq29_K_es", lambda old: S.K_e + S.K_s, "eq18-28-29-static", "confirmed", "erratum"),
    ("eq24_relation", lambda old: sp.LessThan(old.lhs, 0), "eq24-Vdot", "erratum", "confirmed"),
    ("prop2_pe_signal", lambda old: sp.Matrix([S.x_load - S.x_e, S.xdot_load]), "prop2", "gap",
     "confirmed"),
    ("eq31_F_s", lambda old: old.subs(S.X_e, -S.X_e).subs(S.k_e, S.K_e), "eq31-Fs", "erratum",
     "confirmed"),
    ("eq34_e_ss", lambda old: old.subs(S.x_e, -S.x_e), "eq34-ess", "erratum", "confirmed"),
    ("eq34_e_ss", lambda old: old.subs(S.x_e, -S.x_e), "theorem1", "gap", "confirmed"),
    ("eq37_error", lambda old: -old, "eq37-pid-sign", "erratum", "confirmed"),
    ("eq38_error", lambda old: -old, "eq38-pid-sign", "erratum", "confirmed"),  # p(0) ~ k_i e
    ("eq22_theta_tilde_dot", lambda old: -old, "eq22-gradient", "confirmed", "erratum"),
    ("eq29_K_es", lambda old: S.K_e * S.K_s / (S.K_e - S.K_s), "eq18-28-29-static", "confirmed",
     "erratum"),
    ("eq15_V3", lambda old: old - S.z3**2, "eq15-V3", "confirmed", "erratum"),
    ("eq1_load", lambda old: sp.Eq(old.lhs + S.K_e * S.x_load, 0), "eq1-newton", "confirmed",
     "erratum"),
    ("eq3_alpha", lambda old: sy.derive_hydraulics().alpha, "units-eq3", "erratum", "confirmed"),
    ("eq36_k3s2", lambda old: S.k3s2, "units-eq36", "erratum", "confirmed"),
    ("eq26_Z_t", lambda old: old.subs(S.B_t, -S.B_t), "eq25-27-impedance", "confirmed", "erratum"),
    ("eq35_Z_t", lambda old: old.subs(S.s, -S.s), "eq35-loop", "confirmed", "erratum"),
    # the sign of B_t in (35): 100 s -> -100 s
    ("eq35_Z_t", lambda old: old - 2 * old.coeff(S.s, 1) * S.s, "eq35-loop", "confirmed",
     "erratum"),
    ("eq10_z2dot", lambda old: -old, "eq10-z2dot", "confirmed", "erratum"),
    ("eq32_E", lambda old: old.subs(S.X_e, -S.X_e), "eq32-E", "erratum", "confirmed"),
    ("eq33_E", lambda old: old.subs(S.X_e, -S.X_e), "eq33-E", "erratum", "confirmed"),
    ("eq20_rhs", lambda old: -old, "eq19-21-error", "confirmed", "erratum"),
    ("eq23_V", lambda old: old.subs(S.Gamma_B, -S.Gamma_B), "eq23-V", "confirmed", "erratum"),
    ("eq17_lambda", lambda old: sp.Min(S.k1, S.k2 / S.m_cyl, S.k3), "eq16-lambda", "erratum",
     "confirmed"),
    # the standard rule k3s2 = h^2/(4 eps3) with h = 1100 N/s >= sup|d1| of (39)
    ("eq36_k3s2", lambda old: sp.Integer(1100)**2 / (4 * S.eps3), "eq36-k3s2", "erratum",
     "confirmed"),
    ("eq11_x5eqa", lambda old: sy.minimal_laws()[1] - pe.eq11_x5eqs1, "eq11-x5eq", "erratum",
     "confirmed"),
    ("eq39_d1", lambda old: 2 * old, "eq39-d1", "confirmed", "untestable"),
    ("eq16_line1", lambda old: old + S.z1 * S.z2 + S.z2 * S.z3 / S.m_cyl
     + (S.k2 - S.k2 / S.m_cyl) * S.z2**2 + 2 * S.d1 * S.z3 - S.k3s2 * S.z3**2 - S.k3s2 * S.z3,
     "eq16-cross-terms", "gap", "confirmed"),
]


@pytest.mark.parametrize("attr, mutate, cid, before, after", MUTATIONS,
                         ids=[f"{m[0]}->{m[2]}" for m in MUTATIONS])
def test_mutation_changes_verdict(monkeypatch, checks, attr, mutate, cid, before, after):
    assert checks[cid].verdict == before
    monkeypatch.setattr(pe, attr, mutate(getattr(pe, attr)))
    assert _verdict(cid) == after


@pytest.mark.parametrize("attr, mutate, cid, before, after", MUTATIONS,
                         ids=[f"{m[0]}->{m[2]}" for m in MUTATIONS])
def test_consequence_follows_the_verdict(monkeypatch, checks, attr, mutate, cid, before, after):
    """Every mutation that changes a verdict also changes its consequence text."""
    monkeypatch.setattr(pe, attr, mutate(getattr(pe, attr)))
    (c,) = ledger.run_checks(paper_params(), ids=[cid])
    assert not c.error, c.error
    assert c.verdict != checks[cid].verdict
    assert c.consequence and c.consequence != checks[cid].consequence, (cid, c.consequence)


def test_mutation_of_both_pid_terms_confirms_38(monkeypatch):
    monkeypatch.setattr(pe, "eq38_error", -pe.eq38_error)
    monkeypatch.setattr(pe, "eq38_error_rate", -pe.eq38_error_rate)
    assert _verdict("eq38-pid-sign") == "confirmed"


def test_verdicts_follow_the_parameter_file():
    p = paper_params().replace("environment", x_e=0.005)
    cs = {c.id: c for c in ledger.run_checks(p, ids=["eq1-newton", "theorem1"])}
    assert cs["eq1-newton"].verdict == "erratum"
    assert "= 0 N" not in cs["theorem1"].evidence
    p2 = paper_params().replace("drc", k3s2=3.0e8)
    assert _verdict_p(p2, "eq36-values") == "untestable"


def _verdict_p(p, pid):
    (c,) = ledger.run_checks(p, ids=[pid])
    return c.verdict


def test_failing_computation_is_reported_not_raised(monkeypatch, tmp_path):
    def boom(*a, **k):
        raise RuntimeError("injected failure")
    monkeypatch.setattr(sy, "hurwitz_delta3_certificate", boom)
    cs = ledger.run_checks(paper_params(), ids=["eq33-char-poly", "theorem1", "eq3-alpha"])
    bad = [c for c in cs if c.error]
    assert {c.id for c in bad} >= {"eq33-char-poly", "theorem1"}
    assert all("injected failure" in c.error for c in bad)
    out = tmp_path / "l.json"
    assert cli.main(["check", "--json", str(out)]) == 1


def test_json_and_table(tmp_path, checks):
    path = tmp_path / "sub" / "ledger.json"
    ledger.write_ledger_json(list(checks.values()), path)
    data = json.loads(path.read_text())
    assert [c["id"] for c in data["checks"]] == list(checks)
    for c in data["checks"]:
        assert isinstance(c["equations"], list) and all(isinstance(e, int) for e in c["equations"])
        assert set(c) >= {"id", "equations", "claim", "verdict", "derived", "evidence",
                          "consequence", "printed", "section", "error"}
    text = ledger.format_ledger(list(checks.values()))
    assert "eq3-alpha" in text
    assert "eq8-states" in text and "B_load" in text   # evidence of (8): undefined B_load
    assert all(c.id[:10] in text for c in checks.values())
    assert f"{len(checks)} checks" in text


def test_cli_check_exit_zero(tmp_path):
    out = tmp_path / "l.json"
    assert cli.main(["check", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["checks"]


def test_run_checks_rejects_non_params():
    with pytest.raises(ValueError, match="Params"):
        ledger.run_checks({"plant": 1})


def test_prop1_bound_equals_dc_gain_of_the_cascade(checks):
    """The minimal-law cascade has real negative poles, so ||g||_1 = G(0) = 1/(k1 k2 (k3 + k3s2))."""
    p = paper_params()
    ex = checks["prop1"].extra
    d = p.drc
    want = ex["sup_d1"] / (d.k1 * d.k2 * (d.k3 + d.k3s2))
    assert ex["z1_ultimate_bound_m"] == pytest.approx(want, rel=2e-3)
    eig = sorted(e[0] for e in ex["eig_minimal"])
    assert eig == pytest.approx(sorted([-d.k1, -d.k2 / p.plant.m_cyl, -(d.k3 + d.k3s2)]))


def test_k3s2_requirement_closed_form(checks):
    p = paper_params()
    ex = checks["eq36-k3s2"].extra
    assert ex["k3s2_required_min"] == pytest.approx(ex["sup_d1"] ** 2 / (4 * p.drc.eps3))
    # sup |d1| of (39): the first peak near t = pi/2 dominates
    import numpy as np
    t = np.linspace(0, 3, 300001)
    d1 = (100 + 1000 * np.exp(-0.1 * (t - 1))) * np.sin(t)
    assert ex["sup_d1"] == pytest.approx(d1.max(), rel=1e-6)


def test_prop1_fails_when_the_file_destabilises_the_cascade():
    p = paper_params().replace("drc", k3s2=-700.0)   # k3 + k3s2 < 0
    (c,) = ledger.run_checks(p, ids=["prop1"])
    assert not c.error and c.verdict == "erratum"
    assert c.extra["z1_ultimate_bound_m"] == float("inf")


def test_consequence_of_beta_drops_the_sign_text(monkeypatch):
    monkeypatch.setattr(pe, "eq4_beta", -pe.eq4_beta)
    (c,) = ledger.run_checks(paper_params(), ids=["eq4-beta"])
    assert c.verdict == "confirmed"
    assert "printed sign" not in c.consequence


@pytest.mark.parametrize("section, change, cid", [
    ("drc", {"k3s2": -700.0}, "prop1"),            # k3 + k3s2 < 0: the cascade is unstable
    ("drc", {"k3s2": 3.0e8}, "eq36-values"),       # the file no longer has the printed gains
    ("drc", {"k3s2": 3.0e8}, "eq36-k3s2"),         # verdict unchanged, file-gain text changes
])
def test_consequence_follows_the_parameter_file(checks, section, change, cid):
    """Parameter-driven checks: the consequence changes with the computation behind it."""
    (c,) = ledger.run_checks(paper_params().replace(section, **change), ids=[cid])
    assert not c.error, c.error
    assert c.consequence != checks[cid].consequence


def test_latex_is_in_the_mathtext_subset(checks):
    """The report renders printed/derived with matplotlib mathtext: no environments, all parse."""
    from matplotlib.mathtext import MathTextParser
    parser = MathTextParser("path")
    for c in checks.values():
        for s in (c.printed, c.derived):
            if s:
                assert r"\begin" not in s, c.id
                parser.parse(f"${s}$")
