"""The comparison page: compare.html, compare.pdf and compare.json from a :class:`Comparison`.

The page is made of the report's own document blocks (:mod:`.document`) and rendered by the
report's HTML and Typst renderers, findings first: the claims that change verdict, with the
parameters that cause it and the deciding checks' numbers in A and B.
"""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

from .compare import APPROXIMATE_NOTE, CheckDiff, ClaimDiff, Comparison, NumberDiff
from .document import Cell, Heading, Notice, Para, Section, Table

__all__ = ["COMPARE_FILES", "build_compare", "compare_sections", "write_compare"]

COMPARE_FILES = ("compare.html", "compare.pdf", "compare.json")
_TOP = 3  # numbers shown per check on the page (compare.json has all of them)
_STYLE = {"confirmed": "re", "erratum": "nre", "not-reproduced": "nre"}


def _g(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return "—" if v is None else str(v)


def _rel(r: float | None) -> str:
    return "—" if r is None else f"{r:+.1%}"


def _verdict(v: str | None) -> Cell:
    return Cell(v or "(absent)", style=_STYLE.get(v or "", "unknown"))


def _top(numbers: tuple[NumberDiff, ...], n: int = _TOP) -> list[NumberDiff]:
    """The ``n`` numbers that moved most (relative change; a move from 0 counts as largest)."""
    return sorted(numbers, key=lambda x: -(abs(x.rel_change) if x.rel_change is not None
                                           else float("inf")))[:n]


def _moves(numbers: tuple[NumberDiff, ...]) -> str:
    shown = [f"{x.label.replace('#', f'[{_g(x.a)} → {_g(x.b)}]')}" for x in _top(numbers)]
    more = len(numbers) - len(shown)
    return "; ".join(shown) + (f"; and {more} more" if more > 0 else "") if shown else "none"


def _decides(c: CheckDiff) -> str:
    return ", ".join(w for w, d in (("A", c.decides_a), ("B", c.decides_b)) if d) or "—"


def _causes(c: ClaimDiff) -> str:
    return "; ".join(f"{k}: {why}" for k, why in c.causes) or \
        "none of the differing parameters is read by this claim's checks (see section 6)"


def _findings(cmp: Comparison) -> Section:
    n = len(cmp.claims)
    params = ", ".join(
        f"{p.key} {_g(p.a)} → {_g(p.b)} {p.unit}".rstrip() + (f" ({_rel(p.rel_change)})"
                                                              if p.rel_change is not None else "")
        for p in cmp.parameters) or "none"
    lead = (f"{n} of {cmp.n_claims} claims of the paper change verdict between A and B."
            if n else f"No claim of the paper changes verdict between A and B: all "
                      f"{cmp.n_claims} claims keep their verdict.")
    blocks: list = [Para(lead, style="lead"),
                    Para(f"A: {cmp.label_a}. B: {cmp.label_b}."),
                    Para(f"Parameters that differ ({len(cmp.parameters)}): {params}.")]
    if n:
        rows = tuple((Cell(c.id, style="mono"), Cell(c.where), _verdict(c.verdict_a),
                      _verdict(c.verdict_b), Cell("; ".join(k for k, _ in c.causes) or "—"),
                      Cell("; ".join(f"{x.id}: {x.verdict_a} → {x.verdict_b}"
                                     for x in c.checks if x.decides_a or x.decides_b)))
                     for c in cmp.claims)
        blocks.append(Table(("claim", "where", "verdict A", "verdict B", "caused by",
                             "deciding checks (A → B)"), rows,
                            caption="Claims whose verdict differs; details in section 3.",
                            widths=(1.6, 1, 0.9, 0.9, 1.4, 2.4)))
    blocks.append(Para(
        f"{len(cmp.held_moved)} claims keep their verdict although numbers of their deciding "
        f"checks moved (section 4); {len(cmp.checks_changed)} of {cmp.n_checks} checks change "
        f"verdict (section 5)."))
    if cmp.only_in:
        blocks.append(Notice("Present in one summary only (not compared): " + "; ".join(
            f"{k.replace('_', ' in ')}: {', '.join(v)}" for k, v in cmp.only_in.items()),
            kind="warning"))
    return Section("findings", "Findings", tuple(blocks))


def _parameters(cmp: Comparison) -> Section:
    if not cmp.parameters:
        return Section("parameters", "Parameters that differ",
                       (Para("The two parameter sets have the same values."),))
    rows = tuple((Cell(p.key, style="mono"), Cell(_g(p.a)), Cell(_g(p.b)), Cell(p.unit or "1"),
                  Cell(_rel(p.rel_change))) for p in cmp.parameters)
    return Section("parameters", "Parameters that differ", (Table(
        ("parameter", "A (SI)", "B (SI)", "unit", "relative change (B − A)/|A|"), rows,
        widths=(1.6, 1, 1, 0.8, 1.2)),))


def _check_rows(checks: tuple[CheckDiff, ...]) -> tuple:
    rows = []
    for x in checks:
        top = _top(x.numbers)
        first = (Cell(x.id, style="mono"), Cell(x.section), Cell(_decides(x)),
                 _verdict(x.verdict_a), _verdict(x.verdict_b))
        if not top:
            rows.append(first + (Cell("no number moved"), Cell(""), Cell(""), Cell("")))
        for i, num in enumerate(top):
            lead = first if i == 0 else (Cell(""),) * 5
            rows.append(lead + (Cell(num.label, style="mono"), Cell(_g(num.a)), Cell(_g(num.b)),
                                Cell(_rel(num.rel_change))))
        if len(x.numbers) > len(top):
            rows.append((Cell(""),) * 5 + (Cell(f"and {len(x.numbers) - len(top)} more "
                                                f"(compare.json)"), Cell(""), Cell(""), Cell("")))
    return tuple(rows)


_CHECK_HEADER = ("check", "section", "decides in", "verdict A", "verdict B",
                 "number (# in its evidence, or field)", "A", "B", "change")
_CHECK_WIDTHS = (1.5, 0.8, 0.6, 0.8, 0.8, 2.6, 0.7, 0.7, 0.6)


def _changed(cmp: Comparison) -> Section:
    if not cmp.claims:
        return Section("claims-changed", "Claims that change verdict",
                       (Para("None: every claim has the same verdict in A and B."),))
    blocks: list = []
    for c in cmp.claims:
        blocks += [Heading(f"{c.id} ({c.where}): {c.verdict_a} → {c.verdict_b}"),
                   Para(f"“{c.quote}”", style="small"),
                   Para(f"Caused by: {_causes(c)}."),
                   Para(f"Reason in A: {c.reason_a}. Reason in B: {c.reason_b}.", style="small")]
        if c.checks:
            blocks.append(Table(_CHECK_HEADER, _check_rows(c.checks), widths=_CHECK_WIDTHS))
        for x in c.checks:
            if x.decides_a or x.decides_b:
                blocks.append(Para(f"{x.id}, evidence in A: {x.evidence_a}", style="small"))
                blocks.append(Para(f"{x.id}, evidence in B: {x.evidence_b}", style="small"))
    return Section("claims-changed", "Claims that change verdict", tuple(blocks))


def _held(cmp: Comparison) -> Section:
    if not cmp.held_moved:
        return Section("claims-held", "Claims that keep their verdict, numbers moved",
                       (Para("None."),))
    rows = []
    for c in cmp.held_moved:
        for x in c.checks:
            if x.numbers:
                rows.append((Cell(c.id, style="mono"), _verdict(c.verdict_a),
                             Cell("; ".join(k for k, _ in c.causes) or "—"),
                             Cell(x.id, style="mono"), Cell(str(len(x.numbers))),
                             Cell(_moves(x.numbers))))
    return Section("claims-held", "Claims that keep their verdict, numbers moved", (
        Para("The verdict is the same in A and B, but numbers of the checks that decide it "
             "moved: how far each claim is from changing."),
        Table(("claim", "verdict (A and B)", "differing parameters it reads", "check",
               "numbers moved", f"largest moves ([A → B], up to {_TOP})"), tuple(rows),
              widths=(1.4, 0.9, 1.1, 1.5, 0.6, 4.0))))


def _checks(cmp: Comparison) -> Section:
    if not cmp.checks_changed:
        return Section("checks-changed", "Checks whose verdict differs",
                       (Para("None: every check has the same verdict in A and B."),))
    return Section("checks-changed", "Checks whose verdict differs", (
        Table(_CHECK_HEADER, _check_rows(cmp.checks_changed), widths=_CHECK_WIDTHS),))


def _method(cmp: Comparison) -> Section:
    return Section("method", "How the comparison is made", (
        Para("Both reports are built with the normal report builder (A/ and B/ next to this "
             "page hold them in full: report.html, report.pdf, summary.json); this page compares "
             "their summary.json files. A claim's deciding checks are its decided_by in A or B "
             "and every primary check whose verdict differs. Numbers are the checks' structured "
             "fields and the numbers of their evidence texts, paired where the words around "
             "them are the same in A and B (# marks the number in its context)."),
        Para(APPROXIMATE_NOTE)))


def compare_sections(cmp: Comparison) -> list[Section]:
    """The page's sections, findings first."""
    return [_findings(cmp), _parameters(cmp), _changed(cmp), _held(cmp), _checks(cmp),
            _method(cmp)]


def write_compare(cmp: Comparison, out_dir, *, title: str = "", cache=None) -> str:
    """Write compare.json, compare.html and compare.pdf into ``out_dir``; return the compare id.

    ``out_dir`` is the staging folder of :func:`build_compare` (nothing here is atomic: the
    publisher puts the set in place).  The three carry one id, the sha256 of compare.json's
    content, which is also the build id in the set's manifest.
    """
    from .html import render_html
    from .jsonout import dumps_summary
    from .typst import compile_pdf, render_typst

    out = Path(out_dir)
    data = cmp.to_json()
    text = dumps_summary(data)
    cid = hashlib.sha256(text.encode()).hexdigest()[:16]
    data["compare_id"] = cid
    title = title or "HSEA analysis: two parameter sets compared"
    subtitle = f"A: {cmp.label_a} — B: {cmp.label_b}"
    footer = f"hsea-report compare · compare {cid}"
    sections = compare_sections(cmp)
    (out / "compare.json").write_text(dumps_summary(data), encoding="utf-8")
    (out / "compare.html").write_text(render_html(title, subtitle, sections, footer),
                                      encoding="utf-8")
    build = out / ".compare-typst"
    build.mkdir()
    try:
        pdf = compile_pdf(render_typst(title, subtitle, sections, build, footer, cache=cache),
                          build)
        (out / "compare.pdf").write_bytes(pdf)
    finally:
        shutil.rmtree(build, ignore_errors=True)
    return cid


def _same_set(a, b) -> bool:
    """Whether two parameter sets give the same report: every field equal, also those that
    ``Params.__eq__`` leaves out (the file's path and sha256, its entries, envelopes and
    uncertainties, which the report shows or studies)."""
    import dataclasses

    return type(a) is type(b) and all(getattr(a, f.name) == getattr(b, f.name)
                                      for f in dataclasses.fields(a))


def build_compare(sets, labels, out_dir, **build) -> Comparison:
    """Build the reports of two parameter sets and their comparison into ``out_dir``.

    ``out_dir`` gets A/ and B/ (the two reports) and compare.html/.pdf/.json, built in one
    staging folder and published together by :class:`~.publish.Staging` (one folder swap;
    files of the user's kept; dead runs' folders cleaned); ``build`` goes to
    :func:`~hsea_analysis.report.build_report`.

    Raises
    ------
    OutputError
        ``out_dir`` cannot take the set; the previous set is left unchanged.
    """
    import json

    from . import build_report
    from .compare import compare_summaries
    from .publish import Staging

    staging = Staging(out_dir, quiet=build.get("quiet", False), files=COMPARE_FILES,
                      folders=("A", "B"))
    try:
        staging.create()
        with staging.writing():
            summaries, built = [], {}
            for name, params in zip("AB", sets):
                where = staging.folder(name)
                if name == "B" and _same_set(params, sets[0]) and \
                        where.parent == staging.path == built["A"].parent:
                    # the same set: a report is a function of its set (the same bytes on
                    # every build), so B is a copy of A, not a second build (in the staging
                    # folder only: a set built in place publishes each report itself)
                    shutil.copytree(built["A"], where)
                else:
                    build_report(params, where, **build)
                built[name] = where
                summaries.append(json.loads((where / "summary.json").read_text("utf-8")))
            cmp = compare_summaries(*summaries, label_a=labels[0], label_b=labels[1])
            cid = write_compare(cmp, staging.path)
        staging.publish(cid)
    finally:
        staging.discard()
    return cmp
