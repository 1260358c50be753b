"""The appendix's data tables read as tables for people: human headings with units, complete
lists (or a count of what is shown), every status code explained.

The scan runs over the generated report.html (the session's paper report): every heading,
column header and row label of the appendix; a key spelled as in Python (``ideal_extremes``,
``min_phase_margin_deg``) or a truncated list fails it.
"""

from __future__ import annotations

import html as _html
import re

import pytest

from hsea_analysis.report.datatables import MAX_LIST, fmt_value, json_blocks, label
from hsea_analysis.report.document import Para, Table

_TAG = re.compile(r"<[^>]+>")


def snake_case(text: str) -> list[str]:
    """Tokens of ``text`` that are dict keys rather than symbols: at least two parts of
    three or more letters joined by ``_`` (``full_order``; not ``x_cyl``, ``K_e_hat``)."""
    out = []
    for tok in re.findall(r"[A-Za-z][A-Za-z0-9]*(?:_[A-Za-z0-9]+)+", text):
        if sum(len(re.sub(r"[^A-Za-z]", "", p)) >= 3 for p in tok.split("_")) >= 2:
            out.append(tok)
    return out


def test_snake_case_rule():
    assert snake_case("ideal_extremes and min_phase_margin_deg") == [
        "ideal_extremes", "min_phase_margin_deg"]
    assert snake_case("x_cyl, K_e_hat, beta_p, e_ss, D_p (m^3/rad), m_load") == []


def test_labels_carry_the_parameter_units():
    from dataclasses import fields

    from hsea_analysis.params import SECTIONS

    units = {f.name: f.metadata.get("unit") for c in SECTIONS.values() for f in fields(c)}
    assert label("K_e") == f"K_e ({units['K_e']})"
    assert label("grid", "D_p/C2/rigid") == f"D_p ({units['D_p']})"
    assert label("values", "m_load") == f"m_load ({units['m_load']})"
    assert label("phase_margin_deg") == "phase margin (deg)"
    assert label("crossover_rad_s") == "crossover (rad/s)"
    assert label("steady_state_error_N") == "steady state error (N)"
    assert label("D_p/C3/adaptive") == "D_p sweep: C3, adaptive scenario"
    assert label("wrong_estimate_sampled_dt=0.001") == \
        f"K_e estimate frozen (wrong), sampled, dt = 0.001 {units['dt']}"


def test_lists_whole_or_counted():
    xs = [float(i) for i in range(MAX_LIST)]
    assert fmt_value(xs) == ", ".join(str(i) for i in range(MAX_LIST))
    long = fmt_value(xs + [99.0])
    assert f"of {MAX_LIST + 1} shown, full list in summary.json" in long
    assert fmt_value([[1.0, 2.0], [3.0, 4.0]]) == "1 to 2; 3 to 4"
    assert fmt_value(True) == "yes" and fmt_value(None) == "\u2014"


def test_status_codes_get_a_legend():
    from hsea_analysis.sim.kernel import STATUS_MESSAGES

    sweep = {"grid": [1.0, 2.0, 3.0], "status": [0, 4, 1], "ok": [True, False, False],
             "steady_state_error_N": [0.1, 5.0, 7.0]}
    blocks = json_blocks({"D_p/C2/rigid": sweep}, path="simulation.sweeps")
    legend = " ".join(b.text for b in blocks if isinstance(b, Para))
    for code in (0, 1, 4):
        assert f"{code} = {STATUS_MESSAGES[code]}" in legend
    assert f"2 = {STATUS_MESSAGES[2]}" not in legend  # only the codes shown
    table = next(b for b in blocks if isinstance(b, Table))
    assert table.header[0] == "D_p (m^3/rad)"
    assert table.caption == "summary.json: simulation.sweeps.D_p/C2/rigid"


def _appendix(html_text: str) -> str:
    return html_text[html_text.index('class="appendix"'):]


def _text(fragment: str) -> str:
    return _html.unescape(_TAG.sub("", fragment)).strip()


def test_report_appendix_reads_as_tables(report):
    from hsea_analysis.sim.kernel import STATUS_MESSAGES

    app = _appendix((report / "report.html").read_text(encoding="utf-8"))
    bad: list[str] = []
    for level, inner in re.findall(r"<h([3-5])[^>]*>(.*?)</h\1>", app, re.S):
        text = _text(inner)
        if text.startswith("["):  # a check block's heading: its id is a name, not a key
            continue
        bad += [f"heading {text!r}: {t}" for t in snake_case(text)]
    n_status = 0
    for table in re.findall(r"<table>.*?</table>(?:\s*<p[^>]*>.*?</p>)*", app, re.S):
        heads = [_text(h) for h in re.findall(r"<th>(.*?)</th>", table, re.S)]
        assert heads != ["field", "value"], "a 'field | value' table of raw keys"
        bad += [f"column {h!r}: {t}" for h in heads for t in snake_case(h)]
        rows = re.findall(r"<tr[^>]*>(.*?)</tr>", table.split("</thead>", 1)[-1], re.S)
        cells = [[_text(c) for c in re.findall(r"<td[^>]*>(.*?)</td>", r, re.S)] for r in rows]
        if heads[:1] == ["quantity"]:
            bad += [f"row {r[0]!r}: {t}" for r in cells for t in snake_case(r[0])]
        for r in cells:
            bad += [f"truncated cell {c!r}" for c in r if re.search(r"\(\d+ items\)", c)]
        if any(h.startswith("status") for h in heads):
            j = next(i for i, h in enumerate(heads) if h.startswith("status"))
            codes = {int(r[j]) for r in cells if re.fullmatch(r"\d+", r[j])}
            after = _text(table.split("</table>", 1)[1])
            for code in codes:
                n_status += 1
                if f"{code} = {STATUS_MESSAGES[code]}" not in after:
                    bad.append(f"status code {code} not explained under {heads}")
    assert not bad, "\n".join(bad[:40])
    assert n_status > 0, "no status column found: the scan did not reach the sweep tables"


@pytest.mark.parametrize("key", ["ideal_extremes", "wrong_estimate_no_d1_matched_beta",
                                 "min_normalised_re_Y", "sampled_filter_comparison"])
def test_issue_keys_are_worded(key):
    assert not snake_case(label(key))


def test_html_and_pdf_number_the_sections_alike(report):
    """HTML section headings carry the numbers (body) and letters (appendix) of the PDF's
    outline, read from the PDF with pypdf."""
    from pypdf import PdfReader

    reader = PdfReader(str(report / "report.pdf"))
    pdf = [o.title for o in reader.outline if not isinstance(o, list)
           and not o.title.startswith("Appendix")]
    page = (report / "report.html").read_text(encoding="utf-8")
    html = [_text(h).replace(". ", " ", 1)
            for h in re.findall(r'<section id="[^"]+">\s*<h2>(.*?)</h2>', page, re.S)]
    assert html == pdf
    assert any(t.startswith("A ") for t in html) and html[0].startswith("1 ")
