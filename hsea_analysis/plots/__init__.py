"""Figures: result objects -> matplotlib figures; plots only draw, never compute.

Each plots module's ``figures(result)`` returns :class:`PlotFigure` items: the drawing and
where the report shows it (its section, and the paper's figures it reproduces, which put it
next to the claims that cite them).  The report reads these declarations; it never guesses
from a figure's slug.
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["PlotFigure"]


class PlotFigure(NamedTuple):
    """One figure of an analysis and where the report shows it.

    Attributes
    ----------
    slug : str
        Unique name of the figure (its HTML id and file name).
    caption : str
        The caption, a full sentence.
    figure : object
        The drawing: a matplotlib ``Figure`` as returned by ``figures(result)``; the report's
        cache holds the same declaration with the rendered SVG text here.
    section : str
        Id of the report section that shows it (``"robustness"``, ``"validation"``, ...);
        ``""``: the section of its own analysis.
    paper_figures : tuple of int
        Numbers of the paper's figures it reproduces: it is shown with the first claim whose
        ``where`` cites one of them, instead of in its section.  ``()``: with no claim.
    """

    slug: str
    caption: str
    figure: object
    section: str = ""
    paper_figures: tuple[int, ...] = ()
