"""The findings of the first page are generated from the claims: a changed verdict changes them."""

from __future__ import annotations

import html as _html
import json
import re
from dataclasses import replace

import pytest

from hsea_analysis.checks import Check
from hsea_analysis.ledger.verdicts import judge
from hsea_analysis.report.findings import (MAX_FINDINGS, claim_part, findings, plain_quote,
                                           readable)


@pytest.fixture(scope="module")
def summary(report) -> dict:
    return json.loads((report / "summary.json").read_text(encoding="utf-8"))


def _checks(summary) -> list[Check]:
    return [Check(**{**c, "equations": tuple(c["equations"])}) for c in summary["checks"]]


def test_findings_follow_the_rule(summary):
    checks = _checks(summary)
    verdicts, _ = judge(checks)
    items = findings(verdicts, checks)
    assert 5 <= len(items) <= MAX_FINDINGS + 1
    by_id = {v.claim.id: v for v in verdicts}
    for text, ids in items[:-1]:
        lead = by_id[ids[0]]
        assert lead.claim.kind in ("stability", "performance", "comparison")
        assert lead.verdict != "untestable" and f"is {lead.verdict}," in text
        assert plain_quote(lead.claim.quote) in text
        # the deciding check's evidence (its numbers) is in the sentence
        for k in lead.decided_by:
            ev = next(c.evidence for c in checks if c.id == k)
            assert readable(ev)[:40] in text, (k, text)
    n_err = sum(v.claim.kind == "derivation" and v.verdict == "erratum" for v in verdicts)
    assert items[-1][0].startswith(f"{n_err} of ")


def test_a_changed_verdict_changes_the_findings(summary):
    checks = _checks(summary)
    verdicts, _ = judge(checks)
    before = findings(verdicts, checks)
    text, ids = before[0]
    lead = next(v for v in verdicts if v.claim.id == ids[0])
    assert lead.verdict != "confirmed" and lead.decided_by
    # the deciding checks now confirm: the claim becomes confirmed and its finding moves
    flipped = [replace(c, verdict="confirmed") if c.id in lead.decided_by else c
               for c in checks]
    v2, _ = judge(flipped)
    after = findings(v2, flipped)
    assert after != before
    assert (text, ids) not in after
    new = [t for t, i in after if ids[0] in i]
    assert all("is confirmed," in t for t in new), new


def test_first_screen_shows_the_findings(report, summary):
    html = (report / "report.html").read_text(encoding="utf-8")
    sect = html[html.index('<section id="summary">'):html.index('<section id="parameters">')]
    ol = re.search(r'<ol class="findings">(.*?)</ol>', sect, re.DOTALL)
    assert ol, "no findings in the summary"
    checks = _checks(summary)
    verdicts, _ = judge(checks)
    items = findings(verdicts, checks)
    lis = re.findall(r"<li>(.*?)</li>", ol.group(1), re.DOTALL)
    assert len(lis) == len(items)
    for li, (_, ids) in zip(lis, items):
        assert re.findall(r'href="#claim-([^"]+)"', li) == list(ids)
    first = _html.unescape(re.sub(r"<[^>]+>", "", sect[:sect.index('<ol class="findings">')]))
    assert "Parameter set:" in first


@pytest.mark.parametrize("where, part", [
    ("eq. (5)", "model"), ("Fig. 2", "model"), ("eq. (14)", "drc"), ("Proposition 1", "drc"),
    ("Remark 2", "drc"), ("eqs. (19), (20), (21)", "adaptation"), ("Proposition 2", "adaptation"),
    ("eq. (33)", "impedance"), ("Theorem 1", "impedance"), ("Remark 3", "impedance"),
    ("eq. (37)", "simulation"), ("Fig. 9", "simulation"), ("section 4.3, eq. (22)", "simulation"),
    ("section 1", "intro"), ("section 5", "intro")])
def test_claim_parts_follow_the_paper(where, part):
    assert claim_part(where) == part


_RAW = ("[", "{", "array(", "np.float", "True", "False", "state:")


def test_findings_are_sentences_not_reprs(summary):
    """No Python repr reaches a finding (lists, dicts, numpy scalars, booleans, a state dump)."""
    verdicts, _ = judge(_checks(summary))
    texts = [t for t, _ in findings(verdicts, _checks(summary))]
    bad = [(raw, t) for t in texts for raw in _RAW if raw in t]
    assert not bad, bad
    # numbers rounded: no float repr such as 6.069390621816553 (at most 6 significant digits)
    sig = [len(n.replace(".", "").lstrip("0")) for t in texts
           for n in re.findall(r"\d+\.\d+", t)]
    assert sig and max(sig) <= 6, max(sig)


def test_readable_turns_reprs_into_words():
    ev = ("[sampled at 1000 Hz, D_p = 3.18e-07 m^3/rad] C1 run failed at t = 0.019 s; "
          "state: x_load=5.73e-08, x_cyl=-0.0075, F_1=1.2e+06. Second sentence.")
    assert readable(ev) == ("C1 run failed at t = 0.019 s (sampled at 1000 Hz, "
                            "D_p = 3.18e-07 m^3/rad).")
    assert readable("bands: [(6.069390621816553, 150.93958643272524)]; stable = False") == \
        "bands: 6.069 to 150.9; stable = no"
    assert readable("gains {'k1': 100.0, 'k2': 2500.123456}") == "gains k1 = 100, k2 = 2500"


def test_plain_quote():
    assert plain_quote(r"achieved, i.e., $x_{cyl} \approx x_c$") == "achieved, i.e., x_cyl \u2248 x_c"
    assert plain_quote(r"as $t \rightarrow +\infty$") == "as t \u2192 +\u221e"


# Python output in an evidence text: the rule is strict where a repr cannot be prose (quotes or
# brackets inside brackets, a dict, numpy, a truth value) and lets a two-number bracket pass
# (an interval such as K_e in [100, 1e+09] N/m is mathematics, not a repr).
_REPR = (
    (r"(?<![_^\\])\{\s*['\"A-Za-z_]", "a dict"),
    (r"\[\s*[\[('\"]", "a list of lists, tuples or strings"),
    (r"\[[^\[\]\s,]+(?:,\s*[^\[\]\s,]+){2,}\]", "a list of three or more"),
    (r"\[-?\d[\d.e+-]*\]|\[[A-Za-z]\w*_\w*\]", "a one-element list"),  # not a unit [Pa]
    (r"\[[A-Za-z_][^\[\]\s,]*(?:,\s*[^\[\]\s,]+)+\]", "a list of names"),
    (r"\b(?:True|False|None)\b", "a Python truth value or None"),
    (r"np\.\w+\(|array\(", "a numpy repr"),
)


def python_output(text: str) -> list[tuple[str, str]]:
    """The pieces of ``text`` that are Python's output, with what each one is."""
    found = [(why, m.group(0)) for pat, why in _REPR for m in re.finditer(pat, text)]
    found += [("a float repr", n) for n in re.findall(r"\d+\.\d+(?:e[-+]\d+)?", text)
              if len(re.sub(r"e.*|\.", "", n).lstrip("0")) > 11]
    return found


def test_python_output_rule():
    assert python_output("a {'z_1*z_2': 1} b") == [("a dict", "{'")]
    assert ("a list of three or more", "[0.0, 49900.0, 500.0]") in python_output(
        "k_i - lambda = [0.0, 49900.0, 500.0]")
    assert python_output("symbols [x_v], row [3]") == [("a one-element list", "[x_v]"),
                                                       ("a one-element list", "[3]")]
    assert python_output("depends on [F_1, P_2]") == [("a list of names", "[F_1, P_2]")]
    assert python_output("stable = True") == [("a Python truth value or None", "True")]
    assert ("a numpy repr", "np.float64(") in python_output("np.float64(1.5), array([1])")
    assert python_output("= 0.015151515151515152") == [("a float repr", "0.015151515151515152")]
    for prose in ("K_e in [100, 1e+09] N/m", "[sampled at 1000 Hz, D_p = 3.18e-07 m^3/rad]",
                  "x_{cyl} = 0.000512482 m", "rows 1, 2 and 3: yes", "99.999896 1/s",
                  "beta_e ranges [Pa]: 7e+07 to 3.936e+08"):
        assert python_output(prose) == [], prose


def test_no_claim_block_evidence_holds_python_output(report):
    """Every claim block's evidence in report.html reads as prose (the source writes it so)."""
    page = (report / "report.html").read_text(encoding="utf-8")
    evidence = [_html.unescape(re.sub(r"<[^>]+>", "", e))
                for e in re.findall(r"<p><b>Evidence\.</b> (.*?)</p>", page, re.DOTALL)]
    summary = json.loads((report / "summary.json").read_text(encoding="utf-8"))
    assert len(evidence) == sum(bool(c["evidence"]) for c in summary["checks"])
    bad = [(e[:80], python_output(e)) for e in evidence if python_output(e)]
    assert not bad, bad
