"""Render the report's sections as ONE self-contained HTML file.

Figures are inline SVG, math is MathML from latex2mathml (no scripts, no network), styles
are inline; the file refers to nothing outside itself.  All text is escaped with
:func:`html.escape`.  The output is a pure function of the sections: byte-identical for
identical inputs.
"""

from __future__ import annotations

import hashlib
import html as _html
import re
from functools import lru_cache

from .document import (Cell, CheckBlock, Figure, Findings, Heading, Math, Notice, Para, Section,
                       Table, anchors)
from .figures import prefix_svg_ids, strip_svg_prolog
from .texmath import inline_spans, prose

__all__ = ["render_html", "latex_to_mathml"]

_CSS = """
body{font-family:Georgia,'Times New Roman',serif;max-width:64rem;margin:2rem auto;padding:0 1rem;
 line-height:1.45;color:#1a1a1a}
h1{font-size:1.7rem;margin-bottom:.2rem}h2{border-bottom:1px solid #999;margin-top:2.2rem}
h3{margin-top:1.4rem}h4{margin:1rem 0 .3rem}
table{border-collapse:collapse;margin:.6rem 0;font-size:.86rem;width:100%}
th,td{border:1px solid #bbb;padding:.2rem .4rem;vertical-align:top;text-align:left;
 overflow-wrap:anywhere}caption{overflow-wrap:anywhere}p,li,h3,h4,h5{overflow-wrap:anywhere}
th{background:#eee}tr.assumed td{background:#fff3c4}
.re{color:#0a6b1f;font-weight:bold}.nre{color:#a1120f;font-weight:bold}
.unknown{color:#6b5a00;font-weight:bold}.mono{font-family:'DejaVu Sans Mono',monospace;
 font-size:.82rem;word-break:break-all}
.notice{border-left:5px solid #888;background:#f3f3f3;padding:.5rem .8rem;margin:.8rem 0}
.notice.unavailable{border-color:#b8860b;background:#fdf6e3}
.notice.warning{border-color:#a1120f;background:#fbeaea}
figure{margin:1rem 0}figure svg{max-width:100%;height:auto}
figcaption{font-size:.9rem;color:#333}
.check{border:1px solid #ccc;border-radius:4px;padding:.4rem .8rem;margin:.8rem 0}
.check h4{margin:.2rem 0}.check .pd{display:grid;
 grid-template-columns:1fr;gap:.3rem}
.check .pd div{min-width:0}.mathsvg svg{max-width:100%;height:auto}
math{max-width:100%}.small{font-size:.85rem;color:#444}
details{margin:.6rem 0}summary{cursor:pointer;font-weight:bold}
ol.findings li{margin:.4rem 0}
code.latex{font-size:.8rem}.lead{font-size:1.1rem;font-weight:bold}nav ul{columns:2;list-style:none;padding-left:1rem}footer{margin-top:3rem;font-size:.85rem;color:#444}
"""


def _e(text: str) -> str:
    return _html.escape(str(text), quote=True)


_LONG = 48  # characters of LaTeX beyond which a displayed formula is broken into lines
# widths (em) a formula may take: a displayed one in the 1000 px column of a check block,
# an inline one in a table cell (wider formulas are broken into rows, see .mathlayout)
FIT_EM = {"block": 44.0, "inline": 18.0}


@lru_cache(maxsize=4096)  # a pure function of its arguments; reports repeat their formulas
def latex_to_mathml(latex: str, display: str = "block") -> str:
    """MathML for ``latex``.

    The formula must lie in the LaTeX subset of :mod:`.texmath` (the same test the PDF
    applies; latex2mathml would silently print unknown commands as text).  Outside it, the
    mathtext rendering is inlined as SVG, and failing that the escaped source in <code>.
    """
    from latex2mathml.converter import convert

    from .figures import latex_to_svg
    from .mathlayout import fit_mathml
    from .texmath import latex_to_typst, split_latex

    if not latex.strip():
        return '<span class="small">—</span>'
    if display == "block" and len(latex) > _LONG:
        pieces = split_latex(latex, _LONG)
        if len(pieces) > 1:
            return "".join(latex_to_mathml(x, display) for x in pieces)
    try:
        latex_to_typst(latex)
        mathml = convert(latex, display=display)
    except Exception:  # UnsupportedLatex, or latex2mathml's assorted parse errors
        mathml = None
    if mathml is not None:
        return fit_mathml(mathml, FIT_EM[display])
    svg = latex_to_svg(latex)
    if svg is not None:
        digest = hashlib.sha256(latex.encode()).hexdigest()[:10]
        return (f'<span class="mathsvg" title="{_e(latex)}">'
                f"{prefix_svg_ids(strip_svg_prolog(svg), f'm{digest}-')}</span>")
    return f'<code class="latex" title="not typeset">{_e(latex)}</code>'


def _cell(c: Cell, tag: str = "td", known: frozenset = frozenset()) -> str:
    cls = f' class="{_e(c.style)}"' if c.style and c.style != "assumed" else ""
    ident = f' id="{_e(c.anchor)}"' if c.anchor else ""
    text = c.text if c.style == "mono" else prose(c.text)  # as the PDF's cells
    body = latex_to_mathml(c.latex, "inline") if c.latex else _e(text)
    links = [f'<a href="#{_e(target)}">{_e(text)}</a>' if target in known else _e(text)
             for text, target in c.links]
    if links:
        body = (body + " " if body else "") + ", ".join(links)
    return f"<{tag}{ident}{cls}>{body}</{tag}>"


def _table(t: Table, known: frozenset = frozenset()) -> str:
    out = ["<table>"]
    if t.caption:
        out.append(f"<caption>{_e(t.caption)}</caption>")
    out.append("<thead><tr>" + "".join(f"<th>{_e(h)}</th>" for h in t.header) + "</tr></thead>")
    out.append("<tbody>")
    for i, row in enumerate(t.rows):
        style = t.row_styles[i] if i < len(t.row_styles) else ""
        cls = f' class="{_e(style)}"' if style else ""
        out.append(f"<tr{cls}>" + "".join(_cell(c, known=known) for c in row) + "</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


def _figure(f: Figure, n: int) -> str:
    svg = prefix_svg_ids(strip_svg_prolog(f.svg), f"f{n}-")
    return (f'<figure id="fig{n}-{_e(f.slug)}">{svg}\n<figcaption>Figure {n}. {_e(f.caption)}'
            f"</figcaption></figure>")


def _check(c: CheckBlock) -> str:
    style = {"[Re]": "re", "[¬Re]": "nre"}.get(c.mark, "unknown")
    eqs = ", ".join(f"({e})" for e in c.equations)
    parts = [f'<div class="check" id="check-{_e(c.id)}">',
             f'<h4><span class="{style}">{_e(c.mark)}</span> <span class="mono">{_e(c.id)}'
             f"</span>{' — eqs. ' + _e(eqs) if eqs else ''} — {_e(c.verdict)}</h4>",
             f"<p><b>Claim.</b> {_e(prose(c.claim))}</p>"]
    if c.printed or c.derived:
        parts.append('<div class="pd"><div><b>Printed</b>' + latex_to_mathml(c.printed) +
                     '</div><div><b>Derived</b>' + latex_to_mathml(c.derived) + "</div></div>")
    if c.evidence:
        parts.append(f"<p><b>Evidence.</b> {_e(prose(c.evidence))}</p>")
    if c.consequence:
        parts.append(f"<p><b>Consequence.</b> {_e(prose(c.consequence))}</p>")
    if c.error:
        parts.append(f'<p class="nre"><b>Could not be computed:</b> {_e(prose(c.error))}</p>')
    parts.append("</div>")
    return "\n".join(parts)


def _findings(f: Findings, known: frozenset) -> str:
    items = []
    for text, targets in f.items:
        links = ", ".join(f'<a href="#{_e(t)}">{_e(t.removeprefix("claim-"))}</a>'
                          if t in known else _e(t.removeprefix("claim-")) for t in targets)
        items.append(f"<li>{_e(prose(text))} [{links}]</li>")
    return '<ol class="findings">' + "".join(items) + "</ol>"


def _block(b, counter: list[int], known: frozenset = frozenset()) -> str:
    if isinstance(b, Heading):
        lvl = min(max(b.level + 1, 3), 5)
        ident = f' id="{_e(b.anchor)}"' if b.anchor else ""
        return f"<h{lvl}{ident}>{_e(b.text)}</h{lvl}>"
    if isinstance(b, Findings):
        return _findings(b, known)
    if isinstance(b, Para):
        cls = f' class="{_e(b.style)}"' if b.style else ""
        if b.math:
            return f"<p{cls}>" + "".join(
                latex_to_mathml(x, "inline") if m else _e(prose(x))
                for m, x in inline_spans(b.text)) + "</p>"
        return f"<p{cls}>{_e(prose(b.text))}</p>"
    if isinstance(b, Notice):
        return f'<div class="notice {_e(b.kind)}">{_e(b.text)}</div>'
    if isinstance(b, Math):
        return latex_to_mathml(b.latex)
    if isinstance(b, Table):
        return _table(b, known)
    if isinstance(b, Figure):
        counter[0] += 1
        return _figure(b, counter[0])
    if isinstance(b, CheckBlock):
        return _check(b)
    raise TypeError(f"unknown block {type(b).__name__}")


def render_html(title: str, subtitle: str, sections: list[Section], footer: str) -> str:
    """The complete HTML document (a str) for ``sections``.

    Parameters
    ----------
    title, subtitle : str
        Plain text (escaped here), e.g. the parameter set's title.
    sections : list of Section
        In report order; each becomes a numbered ``<section id=...>`` with an ``<h2>``.
    footer : str
        Plain text for the page footer.
    """
    counter = [0]
    known = frozenset(anchors(sections))
    body = []
    nav = []
    n_body = 0
    for i, s in enumerate(sections, 1):
        # body sections are numbered, appendix sections lettered (as in the PDF)
        n_body += not s.appendix
        number = chr(ord("A") + i - 1 - n_body) if s.appendix else str(n_body)
        nav.append(f'<li>{number}. <a href="#{_e(s.id)}">{_e(s.title)}</a>'
                   f"{' (not yet available)' if s.status != 'available' else ''}</li>")
        if s.appendix and not any(x.appendix for x in sections[:i - 1]):
            body.append('<h2 class="appendix">Appendix: the data behind the claims</h2>')
        body.append(f'<section id="{_e(s.id)}">\n<h2>{number}. {_e(s.title)}</h2>')
        inner = [_block(b, counter, known) for b in s.blocks]
        if s.appendix:
            inner = [f"<details><summary>Show {_e(s.title.lower())}</summary>", *inner,
                     "</details>"]
        body.extend(inner)
        body.append("</section>")
    css = re.sub(r"\s*\n\s*", "", _CSS)
    return "\n".join([
        "<!DOCTYPE html>",
        '<html lang="en">',
        '<head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{_e(title)}</title>",
        f"<style>{css}</style></head>",
        "<body>",
        f"<header><h1>{_e(title)}</h1><p class=\"small\">{_e(subtitle)}</p></header>",
        "<nav><ul>" + "".join(nav) + "</ul></nav>",
        *body,
        f"<footer>{_e(footer)}</footer>",
        "</body></html>",
        "",
    ])
