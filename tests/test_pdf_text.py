"""The PDF read as text (pdftotext, tests/conftest.py): body <= 30 pages, every claim id findable, no control characters."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
#: the body's page budget, issue 13's bound (measured: 28 of 80 pages after issue 12 added its
#: checks and p13b/p13c tightened the layout)
MAX_BODY_PAGES = 30
APPENDIX = "Appendix: the data behind the claims"
# a control character other than newline and tab
CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f-\x9f\u200b-\u200d\u2060\ufeff]")
#: the word joiner typst's outline puts between an entry's leader dots and its page number
#: (pdftotext shows it; it keeps the number on the dots' line): the one allowed, on the
#: outline's pages
OUTLINE_JOINER = re.compile(r"(?<=\. )\u2060(?=\d+$)", re.M)


@pytest.fixture(scope="module")
def pages(report_pages) -> list[str]:
    return report_pages


def _joined(text: str) -> str:
    """Text with line breaks inside identifiers undone (after -, _ or .), as a viewer's search."""
    return re.sub(r"(?<=[-_.])\n", "", text)


def test_body_is_at_most_30_pages(pages):
    starts = [i for i, t in enumerate(pages) if APPENDIX in re.sub(r"\s+", " ", t)]
    assert starts, "no appendix heading found"
    body = starts[-1]  # the outline on page 1 names it too
    assert 1 <= body <= MAX_BODY_PAGES, f"body {body} pages of {len(pages)}"


def test_every_claim_id_is_found(pages, report):
    summary = json.loads((report / "summary.json").read_text(encoding="utf-8"))
    text = _joined("\n".join(pages))
    missing = [c["id"] for c in summary["claims"] if c["id"] not in text]
    assert missing == []


def test_no_control_characters_in_outputs(pages, report):
    from pypdf import PdfReader

    reader = PdfReader(str(report / "report.pdf"))
    body = min(reader.get_destination_page_number(o) for o in reader.outline
               if not isinstance(o, list))  # the outline ends on the body's first page
    for i, t in enumerate(pages):
        if i <= body:
            t = OUTLINE_JOINER.sub("", t)
        assert not CONTROL.search(t), (i + 1, CONTROL.search(t))
    for name in ("summary.json", "report.html"):
        raw = (report / name).read_text(encoding="utf-8")
        data = json.loads(raw) if name.endswith(".json") else raw
        bad = CONTROL.search(json.dumps(data, ensure_ascii=False) if name.endswith(".json")
                             else data)
        assert not bad, (name, bad)
        if name.endswith(".json"):  # the strings themselves, not their JSON escapes
            def walk(x):
                if isinstance(x, str):
                    assert not CONTROL.search(x), (name, x[:80])
                elif isinstance(x, dict):
                    for v in x.values():
                        walk(v)
                elif isinstance(x, list):
                    for v in x:
                        walk(v)
            walk(data)


def test_no_control_characters_in_sources():
    files = [p for p in REPO.rglob("*") if p.is_file() and p.suffix in
             (".py", ".toml", ".json", ".md", ".typ", ".css", ".cfg", ".txt", ".sh") and
             not any(part.startswith(".") or part in ("hsea_report_out", "out", "__pycache__")
                     for part in p.relative_to(REPO).parts)]
    assert len(files) > 50
    bad = [str(p.relative_to(REPO)) for p in files
           if CONTROL.search(p.read_text(encoding="utf-8", errors="replace"))]
    assert bad == []
