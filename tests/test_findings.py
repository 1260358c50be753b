"""The findings of the first page are generated from the claims: a changed verdict changes them."""

from __future__ import annotations

import html as _html
import json
import re
import tomllib
from dataclasses import replace
from html.parser import HTMLParser
from importlib import resources

import pytest

from hsea_analysis.checks import Check
from hsea_analysis.ledger.verdicts import judge
from hsea_analysis.report.findings import (MAX_FINDINGS, _is_latex, claim_part, findings,
                                           plain_quote, quote_markup, readable)
from hsea_analysis.report.texmath import inline_spans

_CLAIM_QUOTES = {c["id"]: c.get("quote", "") for c in tomllib.loads(
    resources.files("hsea_analysis.ledger").joinpath("claims.toml").read_text("utf-8"))["claim"]}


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


# ------------------------------------------------------- no "*" / "**" in the report's prose

class _ProseText(HTMLParser):
    """The text of an HTML page outside formulas: <math>, <code>, <pre>, <svg>, <style>
    and monospace (class "mono") id cells are skipped."""

    SKIP = frozenset({"math", "code", "pre", "svg", "style", "script"})
    VOID = frozenset({"br", "img", "hr", "meta", "link", "input", "col", "wbr"})

    def __init__(self):
        super().__init__()
        self.stack: list[tuple[str, bool]] = []
        self.text: list[str] = []

    def handle_starttag(self, tag, attrs):
        if tag not in self.VOID:
            cls = (dict(attrs).get("class") or "").split()
            self.stack.append((tag, tag in self.SKIP or "mono" in cls))

    def handle_endtag(self, tag):
        while tag not in self.VOID and self.stack and self.stack.pop()[0] != tag:
            pass

    def handle_data(self, data):
        if not any(skip for _, skip in self.stack):
            self.text.append(data)


def stars_in_prose(page: str) -> list[str]:
    """The pieces of prose text of ``page`` holding ``*`` (or ``**``)."""
    p = _ProseText()
    p.feed(page)
    return [t.strip() for t in p.text if "*" in t]


def test_stars_in_prose_rule():
    page = ("<p>a z_1*z_2 b</p><math><mi>x</mi><mo>*</mo></math><code>k**2</code>"
            "<table><tr><td class=\"mono\">sim-*</td><td>N*s/m</td></tr></table>"
            "<p>x<br>y ** z</p><svg><text>a*b</text></svg><p>1 \u00b7 2</p>")
    assert stars_in_prose(page) == ["a z_1*z_2 b", "N*s/m", "y ** z"]


def test_report_prose_has_no_python_operators(report):
    """Issue 13 item 4: products and powers in the page's prose are typeset or written with
    "\u00b7" / superscripts, never as Python's ``*`` / ``**``."""
    page = (report / "report.html").read_text(encoding="utf-8")
    assert "<td" in page and "<math" in page  # the page has the tables and formulas scanned
    assert stars_in_prose(page) == []


# ------------------------------------------- the paper's words: formula or prose with math

@pytest.mark.parametrize("cid", ["eq6-stroke-bound", "fig3-derivatives", "s42-kes-rigid",
                                 "remark1-d1-bounded", "prop1-ultimate-bound"])
def test_word_quotes_are_prose(cid):
    q = _CLAIM_QUOTES[cid]
    assert not _is_latex(q)
    spans = inline_spans(quote_markup(q))
    words = " ".join(x for m, x in spans if not m)
    maths = [x for m, x in spans if m]
    # the words stay words, every TeX piece of the quote is in a math span
    assert "are physically bound as" in words or "used in controller design" in words \
        or "environment stiffness is infinite" in words or "is also bounded since" in words \
        or "arbitrarily small domain" in words
    assert maths and not re.search(r"[\\{}]|_\w", words), (words, maths)


@pytest.mark.parametrize("cid", ["eq1-newton", "eq14-conditions", "eq36-k3s2", "eq11-x5eq"])
def test_formula_quotes_stay_math(cid):
    assert _is_latex(_CLAIM_QUOTES[cid])


def test_quote_markup_examples():
    assert quote_markup(r"The $d_1$ holds") == r"The $d_1$ holds"
    assert quote_markup(r"including F_r , \dot{F}_r , and x_{cyl}.") == \
        r"including $F_r$ , $\dot{F}_r$ , and $x_{cyl}$."
    assert quote_markup("E = F_r - F_s.") == "E = $F_r$ - $F_s$."


def test_quote_rendered_with_words_apart(report):
    """eq6-stroke-bound's quote: the words are text between the inline formulas."""
    page = (report / "report.html").read_text(encoding="utf-8")
    i = page.index('id="claim-eq6-stroke-bound"')
    block = page[i:page.index("<h", i + 10)]
    text = _html.unescape(re.sub(r"<math.*?</math>", "", block, flags=re.DOTALL))
    assert "\u201c and  are physically bound as:\u201d" in re.sub(r"<[^>]+>", "", text)
    assert block.count("<math") >= 2 and "arephysicallyboundas" not in page
