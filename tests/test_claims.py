"""One verdict per claim of the paper: summary.json ``claims`` against the register, the rule
against a second implementation of it (here), the report's counts against summary.json, the
toolkit validations kept apart, and ``hsea-report check --json`` giving the claims it covers."""

from __future__ import annotations

import dataclasses
import html as _html
import json
import re

import pytest

from hsea_analysis.checks import VERDICTS, Check
from hsea_analysis.ledger.register import Claim, load_register
from hsea_analysis.ledger.verdicts import CLAIM_VERDICTS, claim_verdict, judge


def oracle(claim: dict, checks: dict[str, dict]) -> str:
    """The rule, written again: primary checks only; None marks a check not computed."""
    if claim.get("untestable") or not claim["checks"]:
        return "untestable"
    got = [checks[k]["verdict"] if k in checks and not checks[k]["error"] else None
           for k in claim["checks"]]
    for v in ("erratum", "not-reproduced", "gap"):
        if v in got:
            return v
    return "confirmed" if all(v == "confirmed" for v in got) else "untestable"


@pytest.fixture(scope="module")
def register():
    return load_register()


@pytest.fixture(scope="module")
def summary(report) -> dict:
    return json.loads((report / "summary.json").read_text(encoding="utf-8"))


def _checks(summary) -> list[Check]:
    return [Check(**{**c, "equations": tuple(c["equations"])}) for c in summary["checks"]]


# ----------------------------------------------------------------------------- summary.json


def test_every_claim_of_the_register_appears_once_with_one_verdict(register, summary):
    ids = [c["id"] for c in summary["claims"]]
    assert ids == [c.id for c in register.claims]  # each once, in register order
    assert len(set(ids)) == len(ids) == len(register.claims) == 80
    for c in summary["claims"]:
        assert isinstance(c["verdict"], str) and c["verdict"] in CLAIM_VERDICTS, c
        # the envelope (issue 12 part 3): a condition exactly when the verdict is conditional
        assert (c["condition"] is not None) == (c["verdict"] == "conditional"), c["id"]
        for e in c["envelope"]:
            assert {"assumption", "range", "holds_for", "boundary"} <= set(e), (c["id"], e)
        reg = register.claim(c["id"])
        assert (c["quote"], c["where"], c["kind"]) == (reg.quote, reg.where, reg.kind)
        assert (c["checks"], c["supporting"]) == (list(reg.checks), list(reg.supporting))


def test_each_claim_verdict_is_the_rule_over_its_primary_checks(register, summary):
    checks = {c["id"]: c for c in summary["checks"]}
    assert len(checks) == len(summary["checks"])  # one verdict per check id as well
    for c, reg in zip(summary["claims"], register.claims):
        want = oracle({"checks": c["checks"], "untestable": reg.untestable}, checks)
        assert c["verdict"] == want, (c["id"], c["verdict"], want)
        if want in ("erratum", "not-reproduced", "gap"):
            assert c["decided_by"] and all(checks[k]["verdict"] == want
                                           for k in c["decided_by"]), c
        if reg.untestable:
            assert c["reason"] == reg.untestable
        elif not reg.checks:
            assert c["reason"] == f"not yet checked: {reg.todo}"


def test_toolkit_validation_holds_the_self_checks_and_is_not_counted(register, summary):
    tools = summary["toolkit_validation"]
    assert [t["id"] for t in tools] == [t.id for t in register.toolkit_validation]
    assert len(tools) == 9
    checks = {c["id"]: c for c in summary["checks"]}
    evidence = {k for c in summary["claims"] for k in c["checks"] + c["supporting"]}
    for t in tools:
        assert t["id"] not in evidence
        assert t["verdict"] == checks[t["id"]]["verdict"]
        assert t["passed"] == (t["verdict"] == "confirmed" and not checks[t["id"]]["error"])
    # every check of the report is a claim's evidence or a toolkit validation
    assert set(checks) == evidence | {t["id"] for t in tools}


@pytest.mark.parametrize("edit", [
    lambda s: s["claims"][0].update(verdict="maybe"),
    lambda s: s["claims"][0].pop("condition"),
    lambda s: s["claims"].append(dict(s["claims"][0], id="Not Kebab")),
    lambda s: s["toolkit_validation"][0].update(passed="yes"),
    lambda s: s.pop("claims"),
])
def test_schema_refuses_a_malformed_claims_list(summary, edit):
    import jsonschema

    from hsea_analysis.report.jsonout import validate_summary

    validate_summary(summary)
    bad = json.loads(json.dumps(summary))
    edit(bad)
    with pytest.raises(jsonschema.ValidationError):
        validate_summary(bad)


# ----------------------------------------------------------------------------- the report


def _summary_section(report) -> str:
    html = (report / "report.html").read_text(encoding="utf-8")
    return html[html.index('<section id="summary">'):html.index('<section id="parameters">')]


def _text(fragment: str) -> str:
    return _html.unescape(re.sub(r"<[^>]+>", "", fragment))


def test_the_reports_counts_are_the_claims_by_verdict(report, summary):
    sect = _summary_section(report)
    counts = {v: sum(c["verdict"] == v for c in summary["claims"]) for v in CLAIM_VERDICTS}
    table = {m.group(1): int(m.group(2)) for m in re.finditer(
        r"<tr><td>([a-z-]+)</td><td[^>]*>[^<]*</td><td>(\d+)</td>", sect)}
    assert table == counts
    lead = _text(re.search(r'<p class="lead">(.*?)</p>', sect).group(1))
    n_nre = counts["erratum"] + counts["gap"] + counts["not-reproduced"]
    assert lead.startswith(f"Of {len(summary['claims'])} claims of the paper: "
                           f"{counts['confirmed']} confirmed [Re], {counts['conditional']} "
                           f"conditional, {n_nre} not confirmed"), lead
    tested = len(summary["claims"]) - counts["untestable"]
    assert f"Coverage: {len(summary['claims'])} claims, of which {tested} tested." in _text(sect)
    # one mark per claim row, plus the legend rows of the counts table (1 [Re], 3 [¬Re])
    assert sect.count('<td class="re">[Re]</td>') == counts["confirmed"] + 1
    assert sect.count('<td class="nre">[¬Re]</td>') == n_nre + 3


def test_claims_table_rows_are_anchors_and_link_to_check_blocks(report, summary):
    html = (report / "report.html").read_text(encoding="utf-8")
    for c in summary["claims"]:
        assert html.count(f'id="claim-{c["id"]}"') == 1, c["id"]
    sect = _summary_section(report)
    targets = set(re.findall(r'href="#(check-[^"]+)"', sect))
    assert targets and all(html.count(f'id="{t}"') == 1 for t in targets)
    deciding = {k for c in summary["claims"] for k in c["decided_by"]}
    assert {f"check-{k}" for k in deciding} <= targets


def test_finished_message_counts_claims(report, summary):
    from hsea_analysis.cli import finished_message

    counts = {v: sum(c["verdict"] == v for c in summary["claims"]) for v in CLAIM_VERDICTS}
    line = finished_message(report).splitlines()[-1]
    assert line.startswith(f"{len(summary['claims'])} claims of the paper: "
                           f"{counts['confirmed']} confirmed, "
                           f"{len(summary['claims']) - counts['confirmed']} not ("), line
    for v in ("erratum", "gap", "not-reproduced", "untestable"):
        assert (f"{counts[v]} {v}" in line) == bool(counts[v]), (v, line)
    assert f"from {len(summary['checks'])} checks" in line


# ----------------------------------------------------------------------------- the rule


def _claim(checks=("a", "b"), supporting=("s",), untestable=None, todo=None) -> Claim:
    return Claim(id="x", quote="q", where="eq. (1)", kind="derivation", judged_on="j",
                 checks=tuple(checks), assumptions=(), untestable=untestable, todo=todo,
                 supporting=tuple(supporting))


def _check(id_, verdict, error=""):
    return Check(id=id_, equations=(), claim="", verdict=verdict, error=error)


@pytest.mark.parametrize("a, b, want", [
    ("confirmed", "confirmed", "confirmed"),
    ("erratum", "not-reproduced", "erratum"),
    ("gap", "erratum", "erratum"),
    ("not-reproduced", "gap", "not-reproduced"),
    ("gap", "confirmed", "gap"),
    ("confirmed", "untestable", "untestable"),
    ("untestable", "untestable", "untestable"),
    ("untestable", "gap", "gap"),
])
def test_rule_precedence(a, b, want):
    got = claim_verdict(_claim(), [_check("a", a), _check("b", b), _check("s", "erratum")])
    assert got.verdict == want
    assert oracle({"checks": ["a", "b"]}, {"a": {"verdict": a, "error": ""},
                                           "b": {"verdict": b, "error": ""}}) == want
    if want in ("erratum", "not-reproduced", "gap"):
        assert got.decided_by == tuple(k for k, v in (("a", a), ("b", b)) if v == want)


def test_rule_a_check_not_computed_or_not_run_blocks_confirmation_only():
    ok = _check("a", "confirmed")
    err = claim_verdict(_claim(), [ok, _check("b", "confirmed", error="ZeroDivisionError")])
    assert err.verdict == "untestable" and "b" in err.reason
    missing = claim_verdict(_claim(), [ok])
    assert missing.verdict == "untestable" and missing.not_run == ("b", "s")
    assert claim_verdict(_claim(), [_check("a", "gap")]).verdict == "gap"


def test_rule_untestable_and_todo_claims():
    u = claim_verdict(_claim(checks=(), supporting=(), untestable="no data in the paper"), [])
    assert (u.verdict, u.reason) == ("untestable", "no data in the paper")
    t = claim_verdict(_claim(checks=(), supporting=(), todo="run both readings"), [])
    assert (t.verdict, t.reason) == ("untestable", "not yet checked: run both readings")


def test_rule_flip_a_primary_check_changes_the_verdict_a_supporting_one_does_not(summary):
    """On the report's own checks: for every claim with checks, flipping one primary check
    moves its verdict; no verdict of a supporting check moves it."""
    base = _checks(summary)
    verdicts, _ = judge(base)
    flipped_primary = flipped_supporting = 0
    for v in verdicts:
        claim = v.claim
        if not claim.checks:
            continue
        k = v.decided_by[0] if v.decided_by else claim.checks[0]
        new = "confirmed" if v.verdict == "erratum" else "erratum"
        if v.verdict == "erratum" and len(v.decided_by) > 1:
            continue  # flipping one of several errata leaves it an erratum (by the rule)
        changed = [dataclasses.replace(c, verdict=new) if c.id == k else c for c in base]
        assert claim_verdict(claim, changed).verdict != v.verdict, (claim.id, k)
        flipped_primary += 1
        for s in claim.supporting:
            for w in VERDICTS:
                other = [dataclasses.replace(c, verdict=w) if c.id == s else c for c in base]
                assert claim_verdict(claim, other).verdict == v.verdict, (claim.id, s, w)
                flipped_supporting += 1
    assert flipped_primary >= 50 and flipped_supporting >= 100


# ----------------------------------------------------------------------------- check --json


def test_check_json_gives_the_claims_its_checks_cover(tmp_path, register):
    from hsea_analysis.cli import main

    path = tmp_path / "check.json"
    assert main(["check", "--json", str(path)]) == 0
    data = json.loads(path.read_text(encoding="utf-8"))
    checks = {c["id"]: c for c in data["checks"]}
    want = [c for c in register.claims if set(c.checks + c.supporting) & set(checks)]
    assert [c["id"] for c in data["claims"]] == [c.id for c in want] and want
    for c, reg in zip(data["claims"], want):
        assert c["not_run"] == [k for k in reg.checks + reg.supporting if k not in checks]
        assert c["verdict"] == oracle({"checks": c["checks"], "untestable": None}, checks)
    # some claims rest on checks that only the full report runs
    assert any(c["not_run"] for c in data["claims"])
