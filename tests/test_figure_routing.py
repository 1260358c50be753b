"""Where the report shows each figure: declared by its plots module (PlotFigure), never guessed.

The declarations are read from the source of every ``hsea_analysis/plots`` module (each
``PlotFigure(...)`` call, also those drawn only for some results); the built report is
checked against them through the session's report build and its cache.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from hsea_analysis.ledger.register import load_register
from hsea_analysis.plots import PlotFigure
from hsea_analysis.report.findings import cited_figures
from hsea_analysis.report.sections import FIGURE_SECTIONS, SECTION_ORDER

PLOTS = Path(__file__).resolve().parents[1] / "hsea_analysis" / "plots"


def _literal(node, what: str, where: str):
    try:
        return ast.literal_eval(node)
    except ValueError:
        pytest.fail(f"{where}: the {what} of a PlotFigure must be a literal, found "
                    f"{ast.unparse(node)}")


def declarations() -> list[tuple[str, str, str, tuple]]:
    """``(module, slug, section, paper_figures)`` of every PlotFigure call in plots/*.py."""
    out = []
    for path in sorted(PLOTS.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call) and getattr(node.func, "id", "") == "PlotFigure":
                where = f"{path.name}:{node.lineno}"
                kw = {k.arg: k.value for k in node.keywords}
                slug = _literal(node.args[0] if node.args else kw["slug"], "slug", where)
                section = _literal(node.args[3], "section", where) if len(node.args) > 3 else \
                    _literal(kw["section"], "section", where) if "section" in kw else ""
                figs = _literal(node.args[4], "paper_figures", where) if len(node.args) > 4 \
                    else _literal(kw["paper_figures"], "paper_figures", where) \
                    if "paper_figures" in kw else ()
                out.append((path.stem, slug, section, figs))
    return out


def test_declarations_name_report_sections_cited_figures_and_unique_slugs():
    decl = declarations()
    # every plots module with figures() declares them (the count guards the AST reading)
    assert {m for m, *_ in decl} == {"frequency", "lmi", "simulation", "uncertainty",
                                     "validation"}
    assert len(decl) >= 23
    section_ids = {sid for sid, _ in SECTION_ORDER}
    assert set(FIGURE_SECTIONS) <= section_ids
    cited = {n for c in load_register().claims for n in cited_figures(c.where)}
    slugs = [s for _, s, _, _ in decl]
    assert len(slugs) == len(set(slugs)), sorted(s for s in slugs if slugs.count(s) > 1)
    for module, slug, section, figs in decl:
        assert isinstance(slug, str) and slug, (module, slug)
        assert section == "" or section in FIGURE_SECTIONS, \
            f"plots/{module}.py: {slug} declares section {section!r}, not one of {FIGURE_SECTIONS}"
        assert isinstance(figs, tuple) and all(type(n) is int for n in figs), (slug, figs)
        assert set(figs) <= cited, \
            f"plots/{module}.py: {slug} reproduces Fig(s). {sorted(set(figs) - cited)}, " \
            f"which no claim of ledger/claims.toml cites"


def test_cited_figures_reads_the_where_of_a_claim():
    assert cited_figures("section 4.3, Figs. 9, 10") == (9, 10)
    assert cited_figures("Fig. 3") == (3,)
    assert cited_figures("section 4.2, Fig. 6") == (6,)
    assert cited_figures("eq. (3)") == ()


def test_the_default_section_is_the_analysis_own():
    f = PlotFigure("x", "caption", object())
    assert (f.section, f.paper_figures) == ("", ())


_TOKENS = re.compile(r'<section id="([^"]+)"|<h[34][^>]*id="claim-([^"]+)"|'
                     r'<figure id="fig\d+-([^"]+)"')


def _html_figures(html: str) -> list[tuple[str, str | None, str]]:
    """``(section id, claim id or None, slug)`` of every figure of a report.html, in order."""
    out, sec, claim = [], None, None
    for m in _TOKENS.finditer(html):
        if m.group(1):
            sec, claim = m.group(1), None
        elif m.group(2):
            claim = m.group(2)
        else:
            out.append((sec, claim, m.group(3)))
    return out


def test_built_sections_show_the_declared_figures(report, cache_dir, golden_params):
    """The paper's report: each figure once, in its declared place, in declaration order."""
    from hsea_analysis.report.cache import Cache
    from hsea_analysis.report.progress import Progress
    from hsea_analysis.report.stages import ANALYSES, Context

    params = golden_params("paper")
    ctx = Context(params, Cache(cache_dir), Progress(quiet=True))  # warm: the session's build
    register = {c.id: c for c in load_register().claims}
    shown = _html_figures((report / "report.html").read_text(encoding="utf-8"))
    place = {slug: (sec, claim) for sec, claim, slug in shown}
    assert len(place) == len(shown), "a figure is shown twice"
    areas = [a for a, spec in ANALYSES.items() if spec.plots]
    declared = {a: ctx.analysis(a).figures for a in areas}
    assert all(declared[a] for a in ("frequency", "lmi", "simulation", "validation"))
    in_source = {slug: section for _, slug, section, _ in declarations()}
    for a, figs in declared.items():  # the stage resolves "" to the analysis's own section
        assert [f.section for f in figs] == [in_source[f.slug] or a for f in figs], a
    cited = {n for c in register.values() for n in cited_figures(c.where)}
    for a, figs in declared.items():
        for f in figs:
            assert f.slug in place, f"{a}: {f.slug} is not in the report"
            sec, claim = place[f.slug]
            if set(f.paper_figures) & cited:
                assert sec == "claims" and claim is not None, (f.slug, sec)
                assert set(cited_figures(register[claim].where)) & set(f.paper_figures), \
                    f"{f.slug} (Figs. {f.paper_figures}) shown with {claim} " \
                    f"({register[claim].where})"
            else:
                assert sec == f.section, (f.slug, sec, f.section)
    # within each appendix section: its own analysis's figures first, then the others' in
    # stage order, each in the order its figures() returned them
    for sid in FIGURE_SECTIONS:
        got = [slug for sec, _, slug in shown if sec == sid and slug in
               {f.slug for fs in declared.values() for f in fs}]
        own = [sid] if sid in declared else []
        want = [f.slug for a in own + [a for a in areas if a != sid] for f in declared[a]
                if f.section == sid and place[f.slug][0] == sid]
        assert got == want, sid


def test_a_stale_figures_entry_is_recomputed_not_a_crash(report, cache_dir, golden_params,
                                                          tmp_path):
    """A signed figures entry of the old shape ``[(slug, caption, svg)]``: a miss, listed as
    rejected, and the figures drawn again with their declarations."""
    import shutil

    from hsea_analysis.report.cache import Cache
    from hsea_analysis.report.progress import Progress
    from hsea_analysis.report.stages import Context

    class Reads(Cache):
        """A cache that lists the (kind, key) of each read."""

        def get(self, key, kind="stage", expect=None):
            self.reads.append((kind, key))
            return super().get(key, kind, expect)

    params = golden_params("paper")
    session = Reads(cache_dir)
    session.reads = []
    ctx = Context(params, session, Progress(quiet=True))
    stage_key = ctx.stage_key("frequency")
    fresh = ctx.analysis("frequency").figures  # drawn by the session's build (its cache)
    (written,) = [k for kind, k in session.reads if kind == "data" and k != stage_key]
    for kind in ("data", "object"):  # the frequency stage from the session's build, no recompute
        (tmp_path / kind).mkdir(parents=True)
        shutil.copy(cache_dir / kind / f"{stage_key}.pkl", tmp_path / kind)
    first = Cache(tmp_path)
    assert first.put(written, [tuple(f[:3]) for f in fresh], kind="data")  # the old shape
    cache = Cache(tmp_path)
    again = Context(params, cache, Progress(quiet=True)).analysis("frequency").figures
    assert again == fresh and all(isinstance(f, PlotFigure) for f in again)
    assert [(r[0], r[1]) for r in cache.rejected] == [("data", written)]
    assert cache.rejected[0][2].startswith("wrong shape")
