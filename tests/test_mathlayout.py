"""mathlayout.fit_mathml: long MathML broken into rows keeps every token, in order, and each
row fits the limit by the module's width estimate."""

from __future__ import annotations

import xml.etree.ElementTree as ET

from latex2mathml.converter import convert

from hsea_analysis.report.mathlayout import estimate_width, fit_mathml

LONG = (r"E = \frac{B_{e} F_{r} s - B_{e} K_{s} X_{r} s + F_{r} K_{e} + F_{r} K_{s} + F_{r} m s^{2}"
        r" + K_{e} K_{s} X_{e}}{B_{e} B_{t} s^{2} + B_{e} K_{s} s + B_{e} K_{t} s + B_{e} M_{t} s^{3}"
        r" + B_{t} K_{e} s + B_{t} K_{s} s + K_{e} K_{s} + K_{e} K_{t}} + \left(a + b + c + d + e"
        r" + f + g + h + i + j + k + l + m + n + o + p\right)")


def _tokens(xml: str) -> list[str]:
    return [(e.text or "").strip() for e in ET.fromstring(xml).iter()
            if e.tag.rsplit("}", 1)[-1] in ("mi", "mn", "mo", "mtext")]


def test_long_formula_is_cut_into_rows_that_fit_and_keep_every_token():
    src = convert(LONG, display="block")
    assert estimate_width(ET.fromstring(src)) > 40
    out = fit_mathml(src, 20.0)
    assert _tokens(out) == _tokens(src)
    rows = [td for td in ET.fromstring(out).iter() if td.tag.endswith("}mtd")]
    assert len(rows) >= 4
    # every row (cell of a table the layout made) fits the limit, with the 1 em indent
    for td in rows:
        assert estimate_width(td) <= 20.0 + 1.0, estimate_width(td)
    assert estimate_width(ET.fromstring(out)) <= 20.0 + 2.0


def test_short_formula_is_unchanged():
    src = convert("a + b = c", display="block")
    assert fit_mathml(src, 20.0) == src
