"""The report's document model: format-neutral blocks that html.py and typst.py both render.

Every section function returns a :class:`Section` made of these blocks, so the HTML and
the PDF hold the same content by construction.  Text is plain text (never markup); each
renderer escapes it for its own format.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = [
    "Block",
    "Cell",
    "CheckBlock",
    "Figure",
    "Findings",
    "Heading",
    "Math",
    "Notice",
    "Para",
    "Section",
    "Table",
    "anchors",
]


@dataclass(frozen=True)
class Cell:
    """One table cell: plain ``text``, or LaTeX ``latex`` (typeset), with an optional style.

    ``style`` is one of ``""``, ``"re"`` (confirmed), ``"nre"`` (not confirmed),
    ``"unknown"``, ``"assumed"``, ``"mono"``.  ``anchor`` makes the cell a link target;
    ``links`` (``(text, target)`` pairs, shown comma-separated after ``text``) link to other
    targets: a check block's is ``check-<id>``.  A target absent from the document is shown
    as plain text.
    """

    text: str = ""
    latex: str | None = None
    style: str = ""
    anchor: str = ""
    links: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class Heading:
    """A sub-heading inside a section (level 2 or 3; level 1 is the section title)."""

    text: str
    level: int = 2
    anchor: str = ""   # a link target (e.g. ``claim-<id>``)


@dataclass(frozen=True)
class Para:
    """A paragraph of plain text; with ``math`` set, ``$...$`` spans of ``text`` are
    inline LaTeX (typeset)."""

    text: str
    style: str = ""
    math: bool = False


@dataclass(frozen=True)
class Findings:
    """A numbered list of findings: ``items`` are ``(text, targets)``, each target a link
    (e.g. ``claim-<id>``) shown after the text."""

    items: tuple[tuple[str, tuple[str, ...]], ...]


@dataclass(frozen=True)
class Notice:
    """A highlighted box; ``kind`` is ``"unavailable"``, ``"warning"`` or ``"info"``."""

    text: str
    kind: str = "info"


@dataclass(frozen=True)
class Math:
    """A displayed formula in LaTeX (the subset sympy's ``latex()`` and the ledger use)."""

    latex: str


@dataclass(frozen=True)
class Table:
    """A table of cells; ``row_styles[i]`` styles the whole row i (e.g. ``"assumed"``)."""

    header: tuple[str, ...]
    rows: tuple[tuple[Cell, ...], ...]
    caption: str = ""
    row_styles: tuple[str, ...] = ()
    widths: tuple[float, ...] = ()  # relative column widths (typst); empty = auto


@dataclass(frozen=True)
class Figure:
    """A figure as a complete, deterministic SVG document, with its caption."""

    slug: str
    caption: str
    svg: str


@dataclass(frozen=True)
class CheckBlock:
    """One ledger entry: claim, printed and derived forms side by side, verdict, evidence."""

    id: str
    equations: tuple[int, ...]
    claim: str
    verdict: str
    mark: str          # "[Re]", "[¬Re]", "[?]" or "[error]"
    printed: str       # LaTeX, may be ""
    derived: str       # LaTeX, may be ""
    evidence: str
    consequence: str
    error: str = ""


Block = Heading | Para | Notice | Math | Table | Figure | CheckBlock | Findings


@dataclass(frozen=True)
class Section:
    """One numbered section of the report.

    ``status`` is ``"available"`` or ``"not-available"`` (its analysis module is not part
    of this version).  ``json_key`` / ``json_value`` give its part of ``summary.json``
    (``json_key`` empty: the section adds nothing there); ``json_more`` holds further
    ``(key, value)`` pairs it adds.  ``appendix``: the section is data behind the body (HTML:
    collapsed; PDF: after the body, under "Appendix").
    """

    id: str
    title: str
    blocks: tuple = ()
    status: str = "available"
    json_key: str = ""
    json_value: object = None
    checks: tuple = field(default=(), repr=False)
    json_more: tuple = field(default=(), repr=False)
    appendix: bool = False


def anchors(sections) -> set[str]:
    """Every link target of ``sections``: ``check-<id>`` of each check block shown once, and
    each cell anchor (a target shown twice is left out: it would be ambiguous)."""
    seen: dict[str, int] = {}
    for s in sections:
        for b in s.blocks:
            names = [f"check-{b.id}"] if isinstance(b, CheckBlock) else \
                [c.anchor for row in b.rows for c in row if c.anchor] if isinstance(b, Table) \
                else [b.anchor] if isinstance(b, Heading) and b.anchor else []
            for n in names:
                seen[n] = seen.get(n, 0) + 1
    return {n for n, k in seen.items() if k == 1}
