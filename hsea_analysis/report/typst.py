"""Render the report's sections to Typst and compile them to PDF, offline.

Every piece of text enters the Typst source as a string literal (``#"..."``, with ``\\``
and ``"`` escaped), never as markup, so ``#set``, ``$``, ``*``, ``_``, ``<`` or ``@`` in a
parameter file cannot change the document.  Figures are SVG files next to the source;
each LaTeX formula is typeset by matplotlib's mathtext into an SVG image (the source is
shown in monospace when mathtext cannot parse it).  The compiler is the ``typst`` Python
package with its embedded fonts only; no packages from the Typst registry are used.
"""

from __future__ import annotations

import hashlib
import re
from functools import lru_cache
from pathlib import Path

from .document import (Cell, CheckBlock, Figure, Findings, Heading, Math, Notice, Para, Section,
                       Table, anchors)
from .figures import latex_to_svg
from .texmath import inline_spans, prose

__all__ = ["typst_string", "render_typst", "compile_pdf", "MathImages"]

_STYLE_FILL = {"assumed": 'rgb("#fff3c4")'}
_STYLE_TEXT = {"re": 'rgb("#0a6b1f")', "nre": 'rgb("#a1120f")', "unknown": 'rgb("#6b5a00")'}


def typst_string(text: str) -> str:
    """A Typst string literal holding ``text`` verbatim."""
    s = str(text)
    s = (s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
         .replace("\r", "\\r").replace("\t", "\\t"))
    return f'"{s}"'


_BREAK = re.compile(r"(?<=[_.])(?=[^\s_.])")


def _breakable(text: str) -> str:
    """Markup of ``text`` in which identifiers may break after ``_`` and ``.``: each such
    word is a row of boxes (a line may break between boxes), so the PDF's text holds no
    invisible characters."""
    out: list[str] = []
    for tok in re.split(r"(\s+)", str(text)):
        parts = _BREAK.split(tok) if tok and not tok.isspace() else [tok]
        if len(parts) > 1:
            out.append("".join(f"#box({typst_string(x)})" for x in parts))
        elif tok:
            out.append(f"#{typst_string(tok)}")
    return "".join(out) or '#""'


def _t(text: str) -> str:
    """Content block holding ``text`` as plain text."""
    return f"[#{typst_string(text)}]"


class MathImages:
    """LaTeX formulas for the PDF: native Typst math when the converter handles the formula
    and it compiles on its own, else a mathtext SVG image, else the source in monospace.

    Each decision is cached (content-addressed by the formula and the tool versions).
    """

    def __init__(self, root: Path, cache=None):
        self.root = Path(root)
        self.cache = cache
        self.done: dict[str, tuple[str, str | None]] = {}
        self._converter: str | None = None   # the converter's source hash, once per build

    def _decide(self, latex: str) -> tuple[str, str | None]:
        import matplotlib
        import typst

        from .texmath import UnsupportedLatex, latex_to_typst

        if self._converter is None:
            self._converter = _converter_hash()
        parts = ("formula", latex, matplotlib.__version__, typst.__version__, self._converter)
        key = None
        if self.cache is not None:
            key = self.cache.key(*parts)
            hit, value = self.cache.get(key, kind="math")
            if hit:
                return value
        value: tuple[str, str | None] | None = _DECIDED.get(parts)
        if value is None:
            try:
                src = latex_to_typst(latex)
                _formula_compiler().compile(input=f"$ {src} $".encode())
                value = ("typst", src)
            except (UnsupportedLatex, RuntimeError, ValueError, Exception):
                svg = latex_to_svg(latex)
                value = ("svg", svg) if svg is not None else ("raw", None)
            _DECIDED[parts] = value
        if self.cache is not None:
            self.cache.put(key, value, kind="math")
        return value

    def get(self, latex: str) -> tuple[str, str | None]:
        """``("typst", math source)``, ``("svg", file name)`` or ``("raw", None)``."""
        if latex not in self.done:
            kind, payload = self._decide(latex)
            if kind == "svg":
                name = f"math-{hashlib.sha256(latex.encode()).hexdigest()[:24]}.svg"
                (self.root / name).write_text(payload, encoding="utf-8")
                payload = name
            self.done[latex] = (kind, payload)
        return self.done[latex]


_DECIDED: dict[tuple, tuple[str, str | None]] = {}
"""The decisions made in this process, by everything the cache key is made of: a second
report in the same process (``hsea-report compare`` builds two; a test run builds many, each
with its own cache) decides each formula once.  The analysis cache is still read first and
written after, as without it; a decision is a pure function of these parts."""


@lru_cache(maxsize=1)
def _formula_compiler():
    """One Typst compiler (embedded fonts only) for the formulas' trial compiles: it loads the
    fonts once, where ``typst.compile`` loaded them for each formula (about 5 ms against
    0.7 ms of CPU per formula); each formula is still compiled on its own, with the same
    errors."""
    import typst

    return typst.Compiler(ignore_system_fonts=True)


def _converter_hash() -> str:
    from .cache import module_source_hash

    return module_source_hash("hsea_analysis.report.texmath", "hsea_analysis.report.figures")


_SVG_WIDTH = re.compile(r'<svg[^>]*\bwidth="([0-9.]+)pt"')


def _math(latex: str, images: MathImages, max_width_pt: float, display: bool = True) -> str:
    """Markup (not a content block) showing ``latex``."""
    if not latex.strip():
        return "—"
    kind, payload = images.get(latex)
    if kind == "typst":
        return f"#fit[$ {payload} $][${payload}$]" if display else f"${payload}$"
    if kind == "raw":
        return f"#raw({typst_string(latex)})"
    width = ""
    m = _SVG_WIDTH.search((images.root / payload).read_text(encoding="utf-8")[:2000])
    if m and float(m.group(1)) > max_width_pt:
        width = ", width: 100%"
    return f'#box(image("{payload}"{width}))'


def _cell(c: Cell, images: MathImages, width_pt: float,
          known: frozenset = frozenset()) -> str:
    body = _cell_body(c, images, width_pt)  # a content block "[...]"
    if c.links:
        links = [f"#link(<{target}>)[#{typst_string(text)}]" if target in known
                 else f"#{typst_string(text)}" for text, target in c.links]
        body = f"[{'#' + body + ' ' if c.text else ''}{', '.join(links)}]"
    if c.anchor:
        body = f"[#{body}<{c.anchor}>]"
    return body


def _cell_body(c: Cell, images: MathImages, width_pt: float) -> str:
    if c.latex:
        return f"[{_math(c.latex, images, width_pt, display=False)}]"
    if c.style == "mono":
        return f"[#text(font: \"DejaVu Sans Mono\", size: 6.5pt)[{_breakable(c.text)}]]"
    if c.style in _STYLE_TEXT:
        return f"[#text(fill: {_STYLE_TEXT[c.style]}, weight: \"bold\", {typst_string(c.text)})]"
    return f"[{_breakable(prose(c.text))}]"  # long identifiers may break after "_" and "."


def _table(t: Table, images: MathImages, known: frozenset = frozenset()) -> str:
    n = len(t.header)
    widths = t.widths if len(t.widths) == n else (1,) * n
    total = sum(widths)
    cols = "(" + ", ".join(f"{w / total * 100:.2f}%" for w in widths) + ",)"
    parts = [f"#block(width: 100%, breakable: true)[#text(size: 7.5pt)[#table(columns: {cols}, "
             "inset: 3pt, stroke: 0.4pt + luma(170), "
             "table.header(" + ", ".join(f"[*{_breakable(h)}*]"
                                         for h in t.header) + "),"]
    for i, row in enumerate(t.rows):
        style = t.row_styles[i] if i < len(t.row_styles) else ""
        fill = _STYLE_FILL.get(style)
        cells = []
        for j, c in enumerate(row):
            body = _cell(c, images, 440 * widths[j] / total, known)
            cells.append(f"table.cell(fill: {fill}){body}" if fill else body)
        parts.append(", ".join(cells) + ",")
    parts.append(")]]")
    if t.caption:
        parts.append(f"#text(size: 8pt, style: \"italic\")[#{typst_string(t.caption)}]")
    return "\n".join(parts)


def _check(c: CheckBlock, images: MathImages, known: frozenset = frozenset()) -> str:
    color = _STYLE_TEXT[{"[Re]": "re", "[¬Re]": "nre"}.get(c.mark, "unknown")]
    eqs = ", ".join(f"({e})" for e in c.equations)
    head = f"{c.id}{' — eqs. ' + eqs if eqs else ''} — {c.verdict}"
    out = ["#block(width: 100%, stroke: 0.4pt + luma(190), inset: 5pt, radius: 2pt, "
           "breakable: true)[",
           f"#text(fill: {color}, weight: \"bold\", {typst_string(c.mark)}) "
           f"#text(weight: \"bold\", {typst_string(head)})\\",
           f"#text(size: 9pt)[*Claim.* {_breakable(prose(c.claim))}]"]
    if c.printed or c.derived:
        out.append("#grid(columns: (1fr, 1fr), gutter: 8pt, "
                   f"[#text(size: 8pt)[*Printed*] \\ {_math(c.printed, images, 220)}], "
                   f"[#text(size: 8pt)[*Derived*] \\ {_math(c.derived, images, 220)}])")
    if c.evidence:
        out.append(f"#text(size: 8.5pt)[*Evidence.* {_breakable(prose(c.evidence))}]")
    if c.consequence:
        out.append(f"#text(size: 8.5pt)[*Consequence.* {_breakable(prose(c.consequence))}]")
    if c.error:
        out.append(f"#text(size: 8.5pt, fill: {_STYLE_TEXT['nre']})[*Could not be computed:* "
                   f"{_breakable(prose(c.error))}]")
    out.append(f"] <check-{c.id}>" if f"check-{c.id}" in known else "]")
    return "\n\n".join(out[:2]) + "\n\n" + "\n\n".join(out[2:-1]) + "\n" + out[-1]


def _findings(f: Findings, known: frozenset) -> str:
    items = []
    for text, targets in f.items:
        links = ", ".join(f"#link(<{t}>)[#{typst_string(t.removeprefix('claim-'))}]"
                          if t in known else f"#{typst_string(t.removeprefix('claim-'))}"
                          for t in targets)
        items.append(f"[{_breakable(prose(text))} \\[{links}\\]]")
    return "#enum(" + ", ".join(items) + ")"


def _figure(b: Figure, figdir: Path, counter: list[int], width: str) -> str:
    counter[0] += 1
    name = f"fig-{counter[0]:03d}.svg"
    (figdir / name).write_text(b.svg, encoding="utf-8")
    return f'figure(image("{name}", width: {width}), caption: {_t(b.caption)})'


def _blocks(blocks, images: MathImages, figdir: Path, counter: list[int],
            known: frozenset) -> list[str]:
    """The blocks of a section; two figures in a row share it (half the page's width each)."""
    out, i = [], 0
    while i < len(blocks):
        b = blocks[i]
        if isinstance(b, Figure) and i + 1 < len(blocks) and isinstance(blocks[i + 1], Figure):
            pair = ", ".join(f"[#{_figure(f, figdir, counter, '100%')}]"
                             for f in blocks[i:i + 2])
            out.append(f"#grid(columns: (1fr, 1fr), gutter: 10pt, {pair})")
            i += 2
            continue
        out.append(_block(b, images, figdir, counter, known))
        i += 1
    return out


def _block(b, images: MathImages, figdir: Path, counter: list[int],
           known: frozenset = frozenset()) -> str:
    if isinstance(b, Heading):
        label = f" <{b.anchor}>" if b.anchor and b.anchor in known else ""
        return f"#heading(level: {min(max(b.level, 2), 4)}, [{_breakable(b.text)}]){label}"
    if isinstance(b, Findings):
        return _findings(b, known)
    if isinstance(b, Para):
        text = "".join(_math(x, images, 440, display=False) if m else _breakable(prose(x))
                       for m, x in inline_spans(b.text)) if b.math else _breakable(prose(b.text))
        if b.style == "lead":
            return f"#text(weight: \"bold\", size: 11pt)[{text}]"
        return f"#text(size: 8.5pt)[{text}]" if b.style == "small" else f"#[{text}]"
    if isinstance(b, Notice):
        fill = {"unavailable": 'rgb("#fdf6e3")', "warning": 'rgb("#fbeaea")'}.get(
            b.kind, "luma(243)")
        return (f"#block(width: 100%, fill: {fill}, inset: 6pt, stroke: (left: 3pt + "
                f"rgb(\"#b8860b\")))[#{typst_string(b.text)}]")
    if isinstance(b, Math):
        return f"#align(center)[{_math(b.latex, images, 440)}]"
    if isinstance(b, Table):
        return _table(b, images, known)
    if isinstance(b, Figure):
        return "#" + _figure(b, figdir, counter, "78%")
    if isinstance(b, CheckBlock):
        return _check(b, images, known)
    raise TypeError(f"unknown block {type(b).__name__}")


def render_typst(title: str, subtitle: str, sections: list[Section], root: Path,
                 footer: str, cache=None) -> str:
    """Typst source for ``sections``; writes figure and formula SVGs into ``root``."""
    images = MathImages(root, cache)
    counter = [0]
    known = frozenset(anchors(sections))
    out = [
        f"#set document(title: {typst_string(title)}, date: none)",
        '#set page(paper: "a4", margin: (x: 1.8cm, y: 2cm), numbering: "1", '
        f"footer: context [#text(size: 7pt, fill: luma(100))[#{typst_string(footer)} "
        '#h(1fr) #counter(page).display("1")]])',
        "#set text(size: 10pt)",
        '#set heading(numbering: "1.1")',
        "#set par(justify: false, leading: 0.55em, spacing: 0.85em)",
        "#show figure: set block(breakable: false)",
        # display math that is too wide is scaled down to 60 %, below that set inline
        # (inline equations break across lines)
        "#let fit(disp, inl) = layout(size => { let w = measure(disp).width; "
        "if w <= size.width { disp } else if size.width / w >= 0.6 "
        "{ scale(size.width / w * 100%, reflow: true, disp) } "
        "else { text(size: 8.5pt, inl) } })",
        f"#align(center)[#text(size: 16pt, weight: \"bold\", {typst_string(title)})]",
        f"#align(center)[#text(size: 9pt, {typst_string(subtitle)})]",
        "#outline(depth: 1)",
    ]
    appendix = False
    for s in sections:
        if s.appendix and not appendix:
            appendix = True
            out.append("#pagebreak()")
            out.append('#heading(level: 1, numbering: none, outlined: true)[Appendix: the data '
                       'behind the claims]')
            out.append('#set heading(numbering: "A.1")')
            out.append("#counter(heading).update(0)")
        out.append(f"#heading(level: 1, {_t(s.title)}) <{s.id}>")
        out.extend(_blocks(s.blocks, images, root, counter, known))
    return "\n\n".join(out) + "\n"


def compile_pdf(source: str, root: Path) -> bytes:
    """Compile Typst ``source`` (with images under ``root``) to PDF bytes, offline."""
    import typst

    path = Path(root) / "report.typ"
    path.write_text(source, encoding="utf-8")
    return typst.compile(str(path), root=str(root), ignore_system_fonts=True,
                         timestamp=0)
