"""Fit MathML into a column: long rows become left-aligned ``<mtable>`` rows at operators.

Browsers do not break MathML across lines, so a formula wider than the page overflows it.
:func:`fit_mathml` estimates each element's width from its tokens (in em, a deliberate
over-estimate of a serif math font) and, where a row is wider than the limit, breaks it
before its relations and ``+``/``-`` at the outermost level that has them: the top row
first, then inside fences (the fences stretch over the rows), numerators and denominators,
roots, script bases and the cells of matrices (each cell gets its share of the width).
Nothing is scaled or hidden; a row that has no break point is left as it is.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

__all__ = ["estimate_width", "fit_mathml"]

_NS = "http://www.w3.org/1998/Math/MathML"
ET.register_namespace("", _NS)
_SCRIPT = 0.71  # size of a sub/superscript relative to its base
# operators before which a row may break: relations first, then + and -
_RELATIONS = set("=<>≤≥≈≠≡∼≃∝→⇒⇔↦≪≫∈⊂⊆≺≻≼≽≔")
_ADDITIVE = set("+-−±∓")
_SPACED = _RELATIONS | _ADDITIVE | set("×·⋅÷∘")
_ROWS = {"math", "mrow", "mtd", "mstyle", "mpadded", "mphantom", "menclose", "semantics"}


def _tag(el: ET.Element) -> str:
    return el.tag.rsplit("}", 1)[-1]


def _el(tag: str, children=(), **attrs) -> ET.Element:
    e = ET.Element(f"{{{_NS}}}{tag}", {k.replace("_", "-"): v for k, v in attrs.items()})
    e.extend(children)
    return e


def _text_width(el: ET.Element) -> float:
    text = (el.text or "").strip()
    tag = _tag(el)
    if tag == "mo":
        return 0.6 * max(len(text), 1) + (0.56 if text in _SPACED else 0.17)
    if tag == "mspace":
        w = el.get("width", "0.3em")
        try:
            return float(w.removesuffix("em"))
        except ValueError:
            return 0.3
    per = 0.62 if tag == "mi" and len(text) == 1 else 0.55
    return per * len(text)


def estimate_width(el: ET.Element) -> float:
    """Estimated width of a MathML element in em (at the element's own font size)."""
    tag = _tag(el)
    kids = list(el)
    if tag in ("mi", "mn", "mo", "mtext", "ms", "mspace"):
        return _text_width(el)
    if tag in ("msub", "msup") and len(kids) == 2:
        return estimate_width(kids[0]) + _SCRIPT * estimate_width(kids[1]) + 0.1
    if tag == "msubsup" and len(kids) == 3:
        return (estimate_width(kids[0]) + 0.1 +
                _SCRIPT * max(estimate_width(kids[1]), estimate_width(kids[2])))
    if tag in ("munder", "mover", "munderover") and kids:
        return max([estimate_width(kids[0])] + [_SCRIPT * estimate_width(k) for k in kids[1:]])
    if tag == "mfrac" and len(kids) == 2:
        return max(estimate_width(kids[0]), estimate_width(kids[1])) + 0.4
    if tag == "msqrt":
        return sum(estimate_width(k) for k in kids) + 1.0
    if tag == "mroot" and len(kids) == 2:
        return estimate_width(kids[0]) + 1.0 + 0.5 * estimate_width(kids[1])
    if tag == "mtable":
        cols: list[float] = []
        for tr in kids:
            for j, td in enumerate(tr):
                w = estimate_width(td)
                if j < len(cols):
                    cols[j] = max(cols[j], w)
                else:
                    cols.append(w)
        return sum(cols) + 0.8 * len(cols)
    return sum(estimate_width(k) for k in kids)


def _fence(el: ET.Element, form: str) -> bool:
    return _tag(el) == "mo" and el.get("form") == form and el.get("fence") == "true"


def _breakable(el: ET.Element) -> int:
    """0 for a relation, 1 for + or -, -1 when a row cannot break before ``el``."""
    if _tag(el) != "mo":
        return -1
    text = (el.text or "").strip()
    return 0 if text in _RELATIONS else 1 if text in _ADDITIVE else -1


def _segments(kids: list[ET.Element], level: int) -> list[list[ET.Element]]:
    """``kids`` cut before each operator of priority ``level`` (not at the start and not
    right after another operator, where it is a sign)."""
    segs: list[list[ET.Element]] = [[]]
    for i, k in enumerate(kids):
        prev = kids[i - 1] if i else None
        if (segs[-1] and _breakable(k) == level and prev is not None
                and (_tag(prev) != "mo" or _fence(prev, "postfix"))):
            segs.append([])
        segs[-1].append(k)
    return segs


def _rows(kids: list[ET.Element], limit: float) -> list[list[ET.Element]]:
    """Greedy rows of at most ``limit`` em, cut before relations and before + and -; a short
    first row (a left-hand side) stays with the next one."""
    segs = [p for s in _segments(kids, 0) for p in _segments(s, 1)]
    rows: list[list[ET.Element]] = [[]]
    width = 0.0
    for s in segs:
        w = sum(map(estimate_width, s))
        if rows[-1] and width + w > limit:
            rows.append([])
            width = 0.0
        rows[-1].extend(s)
        width += w
    if len(rows) > 1 and sum(map(estimate_width, rows[0])) < 0.2 * limit:
        rows[1] = rows[0] + rows[1]
        del rows[0]
    return rows


def _table(rows: list[list[ET.Element]], display: bool) -> ET.Element:
    trs = []
    for i, r in enumerate(rows):
        lead = [_el("mspace", width="1em")] if i else []
        row = _el("mrow", lead + r, displaystyle="true") if display else _el("mrow", lead + r)
        trs.append(_el("mtr", [_el("mtd", [row], columnalign="left", style="text-align:left")]))
    return _el("mtable", trs, columnalign="left", rowspacing="0.3em")


def _fit_row(kids: list[ET.Element], limit: float, display: bool) -> list[ET.Element]:
    """The children of a row, rearranged to fit ``limit`` em."""
    if sum(map(estimate_width, kids)) <= limit:
        return kids
    if len(kids) > 2 and _fence(kids[0], "prefix") and _fence(kids[-1], "postfix"):
        pad = estimate_width(kids[0]) + estimate_width(kids[-1])
        return [kids[0], *_fit_row(kids[1:-1], limit - pad, display), kids[-1]]
    rows = _rows(kids, limit - 1.0)
    if len(rows) > 1:
        return [_table([_fit_widest(r, limit - 1.0, display) for r in rows], display)]
    return _fit_widest(kids, limit, display)


def _fit_widest(kids: list[ET.Element], limit: float, display: bool) -> list[ET.Element]:
    """A row without break points: its widest child fitted into what the others leave."""
    widths = [estimate_width(k) for k in kids]
    if sum(widths) <= limit or not kids:
        return kids
    j = max(range(len(kids)), key=widths.__getitem__)
    kids = list(kids)
    kids[j] = _fit(kids[j], limit - (sum(widths) - widths[j]), display)
    return kids


def _fit(el: ET.Element, limit: float, display: bool = False) -> ET.Element:
    if estimate_width(el) <= limit or limit <= 2:
        return el
    tag = _tag(el)
    kids = list(el)
    if tag in _ROWS or tag == "msqrt":
        new = _fit_row(kids, limit - (1.0 if tag == "msqrt" else 0.0), display)
        for k in kids:
            el.remove(k)
        el.extend(new)
    elif tag == "mfrac" and len(kids) == 2:
        for k in kids:
            _fit_in_place(el, k, limit - 0.4)
    elif tag in ("msub", "msup", "msubsup", "munder", "mover", "munderover", "mroot") and kids:
        rest = estimate_width(el) - estimate_width(kids[0])
        _fit_in_place(el, kids[0], limit - max(rest, 0.0), display)
    elif tag == "mtable":
        ncols = max((len(tr) for tr in kids), default=1)
        for tr in kids:
            for td in list(tr):
                _fit(td, limit / ncols - 0.8)
    return el


def _fit_in_place(parent: ET.Element, child: ET.Element, limit: float,
                  display: bool = False) -> None:
    i = list(parent).index(child)
    new = _fit(child, limit, display)
    if new is not child:
        parent.remove(child)
        parent.insert(i, new)


def fit_mathml(mathml: str, limit: float) -> str:
    """``mathml`` (one ``<math>`` element) rearranged so that no row is wider than about
    ``limit`` em; returned unchanged when it fits already.

    Examples
    --------
    >>> from latex2mathml.converter import convert
    >>> out = fit_mathml(convert("a+b+c+d"), 3.0)
    >>> out.count("<mtr>"), "<mtable" in fit_mathml(convert("a+b"), 30.0)
    (4, False)
    """
    root = ET.fromstring(mathml)
    if estimate_width(root) <= limit:
        return mathml
    return ET.tostring(_fit(root, limit, root.get("display") == "block"), encoding="unicode")
