"""The text of a PDF's pages as a reader copies it (poppler's pdftotext, else pypdf)."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest


def pdf_pages(path: Path, stop: int | None = None) -> list[str]:
    """The text of every page of the PDF at ``path`` (of its first ``stop`` pages), as a
    reader copies it.

    poppler's ``pdftotext`` (Debian's poppler-utils, which .ci/run installs: ~0.5 s for the
    paper's 80 pages) when it is installed, its pages checked against pypdf's page count,
    else pypdf's text (~12 s).  In CI a missing pdftotext
    fails the caller instead of falling back, as the browser test does without Chromium.
    """
    from pypdf import PdfReader

    reader = PdfReader(str(path))
    exe = shutil.which("pdftotext")
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("CI: pdftotext is not installed (.ci/run installs poppler-utils)")
        return [p.extract_text() for p in reader.pages[:stop]]
    last = [] if stop is None else ["-l", str(stop)]
    r = subprocess.run([exe, "-enc", "UTF-8", *last, str(path), "-"], capture_output=True,
                       timeout=120, check=True)
    pages = r.stdout.decode("utf-8").split("\f")
    if pages and pages[-1] == "":  # a form feed ends every page, the last one too
        pages.pop()
    # a form feed in the text itself would shift every later page: the count must be the PDF's
    n = len(reader.pages) if stop is None else min(stop, len(reader.pages))
    assert len(pages) == n, f"pdftotext gave {len(pages)} pages of {path}'s {n}"
    return pages
