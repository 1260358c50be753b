"""The report's sections, one function each: Context -> Section (format-neutral blocks).

Order of the report: summary, claims, then the appendix: claims table, parameters, ledger,
frequency, Lyapunov certificates, nonlinear simulations, linear against nonlinear validation,
robustness, reproducibility.
A section whose analysis module is absent from this version says so in a labelled block;
no section invents a number.  Figures go where their plots module declares
(:class:`hsea_analysis.plots.PlotFigure`: ``section``, ``paper_figures``).
"""

from __future__ import annotations

import numpy as np

from ..checks import Check
from ..ledger.verdicts import apply_envelopes, judge
from ..params import Origin
from .claims import claims_blocks, claims_table_blocks
from .datatables import MAX_TABLE_ROWS, json_blocks
from .document import Cell, CheckBlock, Figure, Heading, Notice, Para, Section, Table
from .findings import cited_figures, claim_body_blocks, findings_blocks
from .figures import figure_to_svg, reference_figure
from .provenance import DEPENDENCIES, reproducibility_info, section_reproducibility
from .sections_uncertainty import section_uncertainty
from .sections_repairs import section_repairs
from .stages import ANALYSES, Context

__all__ = ["DEPENDENCIES", "FIGURE_SECTIONS", "MAX_TABLE_ROWS", "SECTION_ORDER",
           "build_sections",
           "reproducibility_info", "verdict_mark"]

_MARKS = {
    "confirmed": ("[Re]", "re", "confirmed: the printed statement is what the model gives"),
    "erratum": ("[¬Re]", "nre", "not confirmed as printed: the printed form is wrong; "
                                "the corrected form is given"),
    "gap": ("[¬Re]", "nre", "not confirmed: the conclusion may hold but the printed "
                            "argument does not establish it"),
    "not-reproduced": ("[¬Re]", "nre", "not confirmed: the toolkit's results do not "
                                       "support the claim"),
    "untestable": ("[?]", "unknown", "cannot be tested from what the paper gives"),
}


def verdict_mark(check: Check) -> tuple[str, str]:
    """ReScience-style mark and style of a verdict: ``("[Re]", "re")``, ``("[¬Re]", "nre")``...

    A check that could not be computed (``error`` set) is ``("[error]", "unknown")``.
    """
    if check.error:
        return "[error]", "unknown"
    mark, style, _ = _MARKS[check.verdict]
    return mark, style


def _check_block(c: Check) -> CheckBlock:
    mark, _ = verdict_mark(c)
    return CheckBlock(id=c.id, equations=tuple(c.equations), claim=c.claim, verdict=c.verdict,
                      mark=mark, printed=c.printed, derived=c.derived, evidence=c.evidence,
                      consequence=c.consequence, error=c.error)


def _unavailable(what: str, reason: str) -> Notice:
    return Notice(f"Not yet available in this version: {what}. Reason: {reason}. "
                  f"Nothing in this section is estimated or filled in.", kind="unavailable")


def _figure_blocks(figs) -> list:
    return [Figure(f.slug, f.caption, f.figure) for f in figs]


# --- figures: each plots module declares where its figures go (hsea_analysis.plots.PlotFigure)
#: the sections that show figures; a figure's declared ``section`` is one of them
FIGURE_SECTIONS = ("frequency", "lmi", "simulation", "validation", "robustness", "uncertainty")
_FIGURE_AREAS = tuple(name for name, spec in ANALYSES.items() if spec.plots)


def _areas_from(own: str) -> tuple[str, ...]:
    """The analyses whose figures a section gathers: its own first, then the others in
    stage order."""
    return (own,) + tuple(a for a in _FIGURE_AREAS if a != own)


def _figs_for(ctx: Context, section: str, areas: tuple[str, ...] | None = None) -> list:
    """The figures of ``areas`` (default :func:`_areas_from` ``section``) declared for
    ``section``, less those shown with a claim."""
    areas = _areas_from(section) if areas is None else areas
    used = _claim_body(ctx)[2]
    return [f for a in areas if (o := ctx.analysis(a)).available for f in o.figures
            if f.section == section and f.slug not in used]


def _section_checks(ctx: Context, area: str, heading: str = "Verdicts of this analysis"):
    """The check blocks of ``area`` not already shown with their claim in the body."""
    checks = ctx.checks_of(area)
    shown = _claim_body(ctx)[1]
    rest = [c for c in checks if c.id not in shown]
    if not rest:
        return [], tuple(checks)
    return [Heading(heading + " (not shown with a claim)", level=2)] + \
        [_check_block(c) for c in rest], tuple(checks)


def _claim_body(ctx: Context):
    """The body's claim blocks and the checks and figures they show (computed once).

    A figure goes with the first claim whose ``where`` cites one of its declared
    ``paper_figures``, in the order the ``where`` cites them.
    """
    if getattr(ctx, "_claim_body_cache", None) is None:
        checks = ctx.all_checks()
        verdicts, _ = judge(checks)
        figs = [f for a in _FIGURE_AREAS if (o := ctx.analysis(a)).available
                for f in o.figures if f.paper_figures]
        used: set[str] = set()

        def figures_for(v):
            out = []
            for n in cited_figures(v.claim.where):
                for f in figs:
                    if n in f.paper_figures and f.slug not in used:
                        used.add(f.slug)
                        out.append(Figure(f.slug, f.caption, f.figure))
            return out

        blocks, shown = claim_body_blocks(verdicts, _check_block, checks, figures_for)
        ctx._claim_body_cache = (blocks, shown, used)
    return ctx._claim_body_cache


# ----------------------------------------------------------------------------- sections


def section_summary(ctx: Context) -> Section:
    """Summary: the claims of the paper by verdict (:mod:`.claims`), [Re]/[¬Re] in the spirit
    of ReScience; every check of the report goes to summary.json ``checks``."""
    checks = ctx.all_checks()
    verdicts, tools = judge(checks)
    verdicts = apply_envelopes(verdicts, envs := ctx.summary_of("envelopes"), checks)
    head = findings_blocks(verdicts, checks, ctx.params)
    blocks: list = claims_blocks(verdicts, tools, checks, ctx.checks_of("ledger"))
    blocks.insert(4, Para(
        "Each claim of the paper gets one verdict from its checks. [Re]: confirmed. [¬Re]: "
        "not confirmed (erratum: the printed form is wrong and the corrected form is given; "
        "gap: the printed argument does not establish the conclusion; not-reproduced: the "
        "toolkit's results do not support it). [?]: untestable from what the paper gives, or "
        "not yet checked. A check that could not be computed is marked [error] in its own "
        "block and leaves its claim untestable unless another primary check decides it."))
    missing = [(name, o.reason) for name in ("ledger", "frequency", "simulation", "validation",
                                             "lmi")
               if not (o := ctx.analysis(name)).available]
    if missing:
        blocks.insert(1, Notice(
            "This summary is incomplete: the verdicts of " +
            ", ".join(f"'{n}'" for n, _ in missing) +
            " are not yet available in this version (their modules are absent); the claims "
            "they decide are untestable here.", kind="unavailable"))
    blocks = blocks[:1] + head + blocks[1:]
    return Section("summary", "Summary", tuple(blocks), json_key="checks",
                   json_value=[c.to_json() for c in checks], checks=tuple(checks),
                   json_more=(("claims", [v.to_json() for v in verdicts]),
                              ("toolkit_validation", [t.to_json() for t in tools]))
                   + ((("envelopes", envs),) if envs is not None else ()))


def section_claims_table(ctx: Context) -> Section:
    """Appendix: the table of every claim with its deciding checks, and the toolkit
    validations (the summary keeps the counts)."""
    checks = ctx.all_checks()
    verdicts, tools = judge(checks)
    return Section("claims-table", "Claims and their checks",
                   tuple(claims_table_blocks(verdicts, tools, checks)), appendix=True)


def section_parameters(ctx: Context) -> Section:
    """Parameters and assumptions, with their sources; assumed values highlighted."""
    p = ctx.params
    blocks: list = [
        Para(f"Parameter set: {p.title or '(untitled)'}"),
        Para(f"File: {p.source_path}; sha256 {p.source_sha256}.", style="small"),
        Para("Values are in SI. Rows marked ASSUMED hold values the paper never states; the "
             "reason for each choice is given."),
    ]
    rows, styles = [], []
    n_assumed = 0
    for e in p.entries:
        if e.assumed:
            origin, style = f"ASSUMED: {e.assumed}", "assumed"
            n_assumed += 1
        elif e.source:
            origin, style = f"source: {e.source}", ""
        else:
            origin, style = "—", ""
        value = e.value if isinstance(e.value, str) else f"{e.value:.6g}"
        set_in = ("this file" if e.set_by is Origin.FILE else f"inherited: {e.origin}"
                  if e.set_by is Origin.INHERITED else e.set_by.value)
        rows.append((Cell(f"{e.section}.{e.name}", style="mono"), Cell(value),
                     Cell(e.unit or "1"), Cell(e.doc), Cell(origin), Cell(set_in)))
        styles.append(style)
    n_own = sum(1 for e in p.entries if e.set_by is not Origin.INHERITED)
    blocks.append(Table(("name", "value (SI)", "unit", "meaning", "source or assumption", "from"),
                        tuple(rows), caption=f"{len(rows)} parameters, {n_assumed} assumed, "
                                             f"{len(rows) - n_own} inherited from a base file.",
                        row_styles=tuple(styles), widths=(1.5, 0.9, 0.9, 1.6, 3.4, 1.2)))
    return Section("parameters", "Parameters and assumptions", tuple(blocks),
                   json_key="parameters", json_value=p.as_dict(), appendix=True)


def section_claims(ctx: Context) -> Section:
    """The body: one block per claim of the paper, in the paper's order, with its checks
    (printed and derived forms side by side, evidence) and its figure."""
    blocks = [Para("Each claim: the paper's words, the verdict with the model it is judged "
                   "on, then each check that bears on it (printed and derived formula side "
                   "by side, evidence, consequence) and its figure. Sweep tables and the "
                   "remaining data are in the appendix.")] + list(_claim_body(ctx)[0])
    return Section("claims", "Claims of the paper, in the paper's order", tuple(blocks))


def section_ledger(ctx: Context) -> Section:
    """The verification ledger: printed against derived, typeset, with the verdict."""
    o = ctx.analysis("ledger")
    if not o.available:
        return Section("ledger", "Verification ledger",
                       (_unavailable("the symbolic verification ledger", o.reason),),
                       status="not-available", appendix=True)
    checks = ctx.checks_of("ledger")
    blocks: list = [Para(
        "For each claim: what the paper prints and what the toolkit derives from the model, "
        "side by side, with the residual or failing dimension that decided the verdict.")]
    shown = _claim_body(ctx)[1]
    blocks[0] = Para("The symbolic and unit checks not shown with a claim in the body: what "
                     "the paper prints and what the toolkit derives from the model, side by "
                     "side, with the residual or failing dimension that decided the verdict.")
    blocks += [_check_block(c) for c in checks if c.id not in shown]
    return Section("ledger", "Verification ledger", tuple(blocks), checks=tuple(checks), appendix=True)


def section_frequency(ctx: Context) -> Section:
    """Frequency analysis: Bode across K_e, margins against K_e, pole map, passivity."""
    o = ctx.analysis("frequency")
    title = "Frequency analysis"
    if not o.available:
        return Section("frequency", title,
                       (_unavailable("the frequency analysis (Bode plots across K_e, margins "
                                     "against K_e, pole map, passivity)", o.reason),),
                       status="not-available", appendix=True)
    summary = ctx.summary_of("frequency")
    blocks: list = []
    figs = _figs_for(ctx, "frequency")
    if o.figures_note:
        blocks.append(Notice(o.figures_note, kind="warning"))
    blocks += _figure_blocks(figs)
    shown = {k: v for k, v in summary.items() if k != "robustness"}
    blocks += json_blocks(shown, path="frequency")
    cb, checks = _section_checks(ctx, "frequency")
    blocks += cb
    return Section("frequency", title, tuple(blocks), json_key="frequency",
                   json_value=summary, checks=checks, appendix=True)


def section_lmi(ctx: Context) -> Section:
    """Lyapunov certificates (cvxpy), each re-verified with numpy."""
    o = ctx.analysis("lmi")
    title = "Lyapunov certificates"
    if not o.available:
        return Section("lmi", title,
                       (_unavailable("the Lyapunov certificates (decay rate of the backstepping "
                                     "loop, robust stability over K_e, excitation of the "
                                     "adaptation)", o.reason),),
                       status="not-available", appendix=True)
    summary = ctx.summary_of("lmi")
    blocks: list = []
    if o.figures_note:
        blocks.append(Notice(o.figures_note, kind="warning"))
    blocks += _figure_blocks(_figs_for(ctx, "lmi"))
    blocks += json_blocks(summary, path="lmi")
    cb, checks = _section_checks(ctx, "lmi")
    blocks += cb
    return Section("lmi", title, tuple(blocks), json_key="lmi", json_value=summary,
                   checks=checks, appendix=True)


def _reference_block(ctx: Context) -> Figure:
    from ..model.reference import force_reference

    import matplotlib

    from .cache import module_source_hash, params_fingerprint

    ref, run = ctx.params.reference, ctx.params.run
    key = ctx.cache.key("figure:reference", params_fingerprint(ctx.params),
                        module_source_hash("hsea_analysis.model.reference",
                                           "hsea_analysis.report.figures"),
                        matplotlib.__version__)
    hit, svg = ctx.cache.get(key, kind="data")
    if not hit:
        t = np.linspace(0.0, max(run.t_final, ref.t_start + ref.t_rise), 2001)
        F = force_reference(t, ref, order=3)
        svg = figure_to_svg(reference_figure(t, F))
        ctx.cache.put(key, svg, kind="data")
    return Figure("fig3-reference", "Fig. 3: force reference F_r and its first three "
                  "derivatives (hsea_analysis.reference, septic smoothstep from 0 to "
                  f"F_max = {ref.F_max:.4g} N over {ref.t_rise:.4g} s from "
                  f"t = {ref.t_start:.4g} s).", svg)


def section_simulation(ctx: Context) -> Section:
    """Nonlinear simulations reproducing Figs. 3-10."""
    o = ctx.analysis("simulation")
    title = "Nonlinear simulations (Figs. 3–10)"
    figs = _figs_for(ctx, "simulation")
    blocks: list = []
    if not o.figures and ctx.figures:  # its figures draw Fig. 3's reference; without them,
        # drawn from params (none at all in a summary-only build)
        with ctx.progress.stage("figures: reference (Fig. 3)"):
            blocks.append(_reference_block(ctx))
    if not o.available:
        blocks.append(_unavailable("the nonlinear closed-loop simulations of Figs. 4–10 "
                                   "(controllers C1–C4, rigid, adaptive and variable "
                                   "environment)", o.reason))
        return Section("simulation", title, tuple(blocks), status="not-available", appendix=True)
    summary = ctx.summary_of("simulation")
    if o.figures_note:
        blocks.append(Notice(o.figures_note, kind="warning"))
    blocks += _figure_blocks(figs)
    shown = {k: v for k, v in summary.items() if k not in ("validation", "sweeps")}
    blocks += json_blocks(shown, path="simulation")
    cb, checks = _section_checks(ctx, "simulation")
    blocks += cb
    return Section("simulation", title, tuple(blocks), json_key="simulation",
                   json_value=summary, checks=checks, appendix=True)


def section_validation(ctx: Context) -> Section:
    """Linear against nonlinear validation, including the empirical frequency response.

    From :mod:`hsea_analysis.validation` (steady-state error over K_e against e_ss, small-
    signal steps, empirical frequency response), plus the figures other analyses declare
    for this section.
    """
    title = "Linear against nonlinear validation"
    o = ctx.analysis("validation")
    blocks: list = []
    other_figs = _figs_for(ctx, "validation", _areas_from("validation")[1:])
    if not o.available:
        blocks.append(_unavailable("the comparison of the nonlinear simulator with the linear "
                                   "analysis (steady-state error over K_e, small-signal steps, "
                                   "empirical frequency response)", o.reason))
        blocks += _figure_blocks(other_figs)
        return Section("validation", title, tuple(blocks), status="not-available", appendix=True)
    summary = ctx.summary_of("validation")
    if o.figures_note:
        blocks.append(Notice(o.figures_note, kind="warning"))
    blocks += _figure_blocks(_figs_for(ctx, "validation", ("validation",)) + other_figs)
    blocks += json_blocks(summary, path="validation")
    cb, checks = _section_checks(ctx, "validation")
    blocks += cb
    return Section("validation", title, tuple(blocks), json_key="validation",
                   json_value=summary, checks=checks, appendix=True)


def section_robustness(ctx: Context) -> Section:
    """Robustness: margins under bulk-modulus mismatch, m_load and D_p (frequency), and the
    parameter ranges in which the nonlinear closed loop works (simulation sweeps)."""
    title = "Robustness"
    blocks: list = []
    parts = []
    for area, field, what in (("frequency", "robustness", "margin sweeps of the linear loop"),
                              ("simulation", "sweeps", "parameter ranges of the nonlinear "
                                                       "closed loop")):
        o = ctx.analysis(area)
        if not o.available:
            blocks.append(_unavailable(f"the {what}", o.reason))
            continue
        summary = ctx.summary_of(area)
        figs = _figs_for(ctx, "robustness", (area,))
        if summary.get(field) is None and not figs:
            blocks.append(Notice(f"Not yet available in this version: the {what} (the "
                                 f"{area} summary has no '{field}' result).",
                                 kind="unavailable"))
            continue
        parts.append(area)
        blocks.append(Heading(f"{what[0].upper()}{what[1:]} ({area})", level=2))
        blocks += _figure_blocks(figs)
        if summary.get(field) is not None:
            blocks += json_blocks(summary[field], level=3, path=f"{area}.{field}")
    if rest := _figs_for(ctx, "robustness", tuple(a for a in _FIGURE_AREAS
                                                  if a not in ("frequency", "simulation"))):
        parts.append("other")
        blocks.append(Heading("Figures of the other analyses", level=2))
        blocks += _figure_blocks(rest)
    return Section("robustness", title, tuple(blocks),
                   status="available" if parts else "not-available", appendix=True)


def _section_uncertainty(ctx: Context) -> Section:
    return section_uncertainty(ctx, _figure_blocks(_figs_for(ctx, "uncertainty")))


SECTION_ORDER = (
    ("summary", section_summary),
    ("claims", section_claims),
    ("claims-table", section_claims_table),
    ("parameters", section_parameters),
    ("ledger", section_ledger),
    ("frequency", section_frequency),
    ("lmi", section_lmi),
    ("simulation", section_simulation),
    ("validation", section_validation),
    ("robustness", section_robustness),
    ("uncertainty", _section_uncertainty),
    ("repairs", section_repairs),
    ("reproducibility", section_reproducibility),
)


def build_sections(ctx: Context) -> list[Section]:
    """Every section in report order; the summary is built last (it gathers all verdicts)."""
    built = {sid: fn(ctx) for sid, fn in SECTION_ORDER if sid != "summary"}
    built["summary"] = section_summary(ctx)
    return [built[sid] for sid, _ in SECTION_ORDER]
