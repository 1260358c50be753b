"""Deterministic SVG output of figures and formulas for both report formats.

Figures are saved with matplotlib's SVG backend, glyphs as paths (no fonts needed), a
fixed ``svg.hashsalt`` and no date, so the same figure gives the same bytes on every run.
Formulas for the PDF are typeset with matplotlib's mathtext into the same kind of SVG.
"""

from __future__ import annotations

import io
import re

import matplotlib

__all__ = ["figure_to_svg", "latex_to_svg", "strip_svg_prolog", "prefix_svg_ids",
           "reference_figure", "SVG_RC"]

SVG_RC = {
    "svg.hashsalt": "hsea_analysis",
    "svg.fonttype": "path",
    "svg.image_inline": True,
    "path.simplify": True,
}


def figure_to_svg(fig) -> str:
    """SVG text of a matplotlib Figure (deterministic); closes it if pyplot manages it."""
    buf = io.StringIO()
    with matplotlib.rc_context(SVG_RC):
        fig.savefig(buf, format="svg", metadata={"Date": None}, bbox_inches="tight")
    try:
        import matplotlib.pyplot as plt

        if fig.number in plt.get_fignums():  # type: ignore[attr-defined]
            plt.close(fig)
    except AttributeError:
        pass
    return buf.getvalue()


def latex_to_svg(latex: str, fontsize: float = 10.0) -> str | None:
    """Typeset ``latex`` with mathtext to an SVG string; None when mathtext cannot parse it."""
    from matplotlib.figure import Figure

    text = latex.strip()
    if not text:
        return None
    fig = Figure()
    fig.text(0, 0, f"${text}$", fontsize=fontsize)
    buf = io.StringIO()
    try:
        with matplotlib.rc_context({**SVG_RC, "mathtext.fontset": "cm"}):
            fig.savefig(buf, format="svg", metadata={"Date": None}, bbox_inches="tight",
                        pad_inches=0.02, transparent=True)
    except (ValueError, RuntimeError):
        return None
    return buf.getvalue()


_PROLOG = re.compile(r"^\s*<\?xml[^>]*\?>\s*(<!DOCTYPE[^>]*>\s*)?", re.S)
_METADATA = re.compile(r"<metadata>.*?</metadata>\s*", re.S)


def strip_svg_prolog(svg: str) -> str:
    """Drop the XML declaration, DOCTYPE and RDF metadata so the SVG can sit inside HTML."""
    return _METADATA.sub("", _PROLOG.sub("", svg, count=1), count=1).strip()


_ID = re.compile(r'\bid="([^"]+)"')


def prefix_svg_ids(svg: str, prefix: str) -> str:
    """Make every id of ``svg`` unique inside a page by prefixing it (and its references)."""
    ids = set(_ID.findall(svg))
    if not ids:
        return svg

    def ref(m: re.Match) -> str:
        name = m.group(2)
        return f"{m.group(1)}{prefix}{name}" if name in ids else m.group(0)

    svg = _ID.sub(lambda m: f'id="{prefix}{m.group(1)}"', svg)
    svg = re.sub(r'((?:xlink:)?href="#)([^"]+)', ref, svg)
    svg = re.sub(r"(url\(#)([^)]+)", ref, svg)
    return svg


def reference_figure(t, F):
    """Fig. 3: F_r and its first three derivatives (arrays computed by the caller).

    Parameters
    ----------
    t : numpy.ndarray
        Time, s.
    F : numpy.ndarray, shape (4, len(t))
        F_r [N], dF_r/dt [N/s], d2F_r/dt2 [N/s^2], d3F_r/dt3 [N/s^3].
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 4.6))
    axes = fig.subplots(4, 1, sharex=True)
    labels = [r"$F_r$ [N]", r"$\dot F_r$ [N/s]", r"$\ddot F_r$ [N/s$^2$]",
              r"$\dddot F_r$ [N/s$^3$]"]
    for ax, y, lab in zip(axes, F, labels):
        ax.plot(t, y, lw=1.2, color="C0")
        ax.set_ylabel(lab, fontsize=8)
        ax.grid(True, lw=0.3)
        ax.tick_params(labelsize=7)
    axes[-1].set_xlabel("t [s]", fontsize=8)
    fig.align_ylabels(axes)
    fig.tight_layout()
    return fig
