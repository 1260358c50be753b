"""The report's sections, one function each: Context -> Section (format-neutral blocks).

Order of the report: summary, claims, then the appendix: claims table, parameters, ledger,
frequency, Lyapunov certificates, nonlinear simulations, linear against nonlinear validation,
robustness, reproducibility.
A section whose analysis module is absent from this version says so in a labelled block;
no section invents a number.
"""

from __future__ import annotations

import math
import re

import numpy as np

from ..checks import Check
from ..ledger.verdicts import apply_envelopes, judge
from ..params import Origin
from .claims import claims_blocks, claims_table_blocks
from .document import Cell, CheckBlock, Figure, Heading, Notice, Para, Section, Table
from .findings import claim_body_blocks, findings_blocks
from .figures import figure_to_svg, reference_figure
from .provenance import DEPENDENCIES, reproducibility_info, section_reproducibility
from .sections_uncertainty import section_uncertainty
from .stages import Context

__all__ = ["DEPENDENCIES", "MAX_TABLE_ROWS", "SECTION_ORDER", "build_sections",
           "reproducibility_info", "verdict_mark"]

MAX_TABLE_ROWS = 24   # rows shown of a long (sweep) table, evenly spaced
MAX_FULL_ROWS = 60    # tables up to this length are shown whole
MAX_TABLE_COLS = 9
_PREFERRED_COLS = ("name", "mode", "controller", "label", "failed", "K_e", "B_e", "gain_margin",
                   "phase_margin_deg", "crossover_rad_s", "max_real_pole", "stable",
                   "rms_force_error_N", "max_force_error_N", "steady_state_error_N",
                   "settling_time_s", "K_e_hat_final", "B_e_hat_final")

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


# ----------------------------------------------------------------------------- formatting


def _fmt(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        v = float(v)
        if math.isnan(v):
            return "NaN"
        if math.isinf(v):
            return "∞" if v > 0 else "−∞"
        return f"{v:.6g}"
    if isinstance(v, (list, tuple)):
        if all(isinstance(x, (int, float, np.number)) and not isinstance(x, bool) for x in v) \
                and len(v) <= 6:
            return "[" + ", ".join(_fmt(x) for x in v) + "]"
        text = ", ".join(_fmt(x) for x in v[:6])
        return f"[{text}{', …' if len(v) > 6 else ''}] ({len(v)} items)" if len(v) > 6 \
            else f"[{text}]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_fmt(x)}" for k, x in list(v.items())[:6]) + \
            (", …}" if len(v) > 6 else "}")
    return str(v)


def _is_scalar(v) -> bool:
    return v is None or isinstance(v, (str, bool, int, float, np.number, np.bool_))


def _label(key: str) -> str:
    return str(key).replace("_", " ")


def _rows_table(rows: list, caption: str) -> list:
    """A list of dicts as a table (evenly decimated to MAX_TABLE_ROWS rows, said so)."""
    cols: list[str] = []
    nested: set[str] = set()
    for r in rows:
        for k, v in r.items():
            flat = _is_scalar(v) or (isinstance(v, (list, tuple)) and
                                     all(_is_scalar(x) for x in v))
            if flat and k not in cols and k not in nested:
                cols.append(k)
            elif not flat:
                nested.add(k)
    cols = [c for c in cols if c not in nested]
    dropped: list[str] = []
    if len(cols) > MAX_TABLE_COLS:
        keep = [c for c in _PREFERRED_COLS if c in cols]
        keep += [c for c in cols if c not in keep][: max(0, MAX_TABLE_COLS - len(keep))]
        dropped = [c for c in cols if c not in keep]
        cols = [c for c in cols if c in keep]
    n = len(rows)
    idx = list(range(n)) if n <= MAX_FULL_ROWS else \
        sorted(set(np.linspace(0, n - 1, MAX_TABLE_ROWS).round().astype(int).tolist()))
    body = tuple(tuple(Cell(_fmt(rows[i].get(c))) for c in cols) for i in idx)
    blocks: list = [Table(tuple(cols), body, caption=caption)]
    notes = []
    if len(idx) < n:
        notes.append(f"Showing {len(idx)} of {n} rows, evenly spaced; summary.json holds all.")
    if dropped:
        notes.append(f"Columns not shown here ({', '.join(dropped)}) are in summary.json.")
    if nested:
        notes.append(f"Nested fields ({', '.join(sorted(nested))}) are in summary.json.")
    if notes:
        blocks.append(Para(" ".join(notes), style="small"))
    return blocks


_INDEX_KEYS = ("values", "grid", "K_e", "K_e_values", "omega_rad_s", "frequency_rad_s")


def _index_of(obj: dict):
    """A sweep axis of ``obj`` (e.g. ``values``), to label the sweep tables beneath it."""
    for k in _INDEX_KEYS:
        v = obj.get(k)
        if isinstance(v, (list, tuple)) and len(v) >= 2 and \
                all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            return k, list(v)
    return None


def _columnar(obj: dict, index=None) -> list[str]:
    """Keys of ``obj`` holding lists of scalars of one common length (at least two keys).

    The length must exceed 6, or equal the length of the sweep axis ``index`` above.
    """
    lens: dict[int, list[str]] = {}
    for k, v in obj.items():
        if isinstance(v, (list, tuple)) and all(_is_scalar(x) for x in v) and (
                len(v) > 6 or (index is not None and len(v) == len(index[1]) > 1)):
            lens.setdefault(len(v), []).append(k)
    best = max(lens.values(), key=len, default=[])
    return best if len(best) >= 2 or (best and index is not None) else []


def json_blocks(obj, title: str = "", level: int = 2, index=None) -> list:
    """Format-neutral blocks showing a JSON-ready summary: scalars, row lists, sub-dicts.

    Keys are shown as they are spelled in summary.json, so a reader can find them there.
    ``index`` is a sweep axis ``(name, values)`` of an enclosing dict: equal-length lists
    below it become a table with that axis as first column.
    """
    blocks: list = []
    sub = level + 1 if title else level
    if title:
        blocks.append(Heading(title, level=min(level, 4)))
    if isinstance(obj, dict):
        own_index = _index_of(obj)
        columns = _columnar(obj, index)
        if columns:  # equal-length lists of numbers: one table, one column each
            n = len(obj[columns[0]])
            lead = [index] if index is not None and index[0] not in columns and \
                len(index[1]) == n else []
            blocks.extend(_rows_table(
                [{**{name: vals[i] for name, vals in lead}, **{c: obj[c][i] for c in columns}}
                 for i in range(n)], caption=""))
            obj = {k: v for k, v in obj.items() if k not in columns}
        index = own_index or index
        scalars = [(k, v) for k, v in obj.items()
                   if _is_scalar(v) or (isinstance(v, (list, tuple)) and
                                        all(_is_scalar(x) for x in v) and
                                        not any(isinstance(x, str) and len(x) > 40
                                                for x in v))]
        if scalars:
            blocks.append(Table(("field", "value"),
                                tuple((Cell(str(k), style="mono"), Cell(_fmt(v)))
                                      for k, v in scalars), widths=(2, 3)))
        scalar_keys = {k for k, _ in scalars}
        for k, v in obj.items():
            if k in scalar_keys:
                continue
            if isinstance(v, (list, tuple)) and v and all(isinstance(r, dict) for r in v):
                blocks.append(Heading(str(k), level=min(sub, 4)))
                blocks.extend(_rows_table(list(v), caption=""))
            elif isinstance(v, dict) and sub <= 4:
                blocks.extend(json_blocks(v, str(k), sub, index))
            elif isinstance(v, (list, tuple)) and v and all(isinstance(x, str) for x in v):
                blocks.append(Heading(str(k), level=min(sub, 4)))
                blocks.extend(Para(f"• {x}") for x in v)
            else:
                blocks.append(Para(f"{k}: {_fmt(v)}"))
    elif isinstance(obj, (list, tuple)) and obj and all(isinstance(r, dict) for r in obj):
        blocks.extend(_rows_table(list(obj), caption=""))
    else:
        blocks.append(Para(_fmt(obj)))
    return blocks


def _check_block(c: Check) -> CheckBlock:
    mark, _ = verdict_mark(c)
    return CheckBlock(id=c.id, equations=tuple(c.equations), claim=c.claim, verdict=c.verdict,
                      mark=mark, printed=c.printed, derived=c.derived, evidence=c.evidence,
                      consequence=c.consequence, error=c.error)


def _unavailable(what: str, reason: str) -> Notice:
    return Notice(f"Not yet available in this version: {what}. Reason: {reason}. "
                  f"Nothing in this section is estimated or filled in.", kind="unavailable")


def _figure_blocks(figs) -> list:
    return [Figure(slug, caption, svg) for slug, caption, svg in figs]


# --- figure routing: which section shows which analysis figure (by slug)
_VALIDATION_WORDS = ("valid", "empirical", "linear_vs", "lin_vs", "overlay", "ess_vs")
_ROBUST_WORDS = ("robust", "mismatch", "beta_sweep", "d_p_sweep", "dp_sweep", "m_load_sweep",
                 "sweep")


def _route(area: str, slug: str) -> str:
    s = slug.lower()
    if area == "simulation" and any(w in s for w in _VALIDATION_WORDS):
        return "validation"
    if area in ("frequency", "simulation") and any(w in s for w in _ROBUST_WORDS):
        return "robustness"
    return area


def _figs_for(ctx: Context, area: str, section: str) -> list:
    """Figures of ``area`` routed to ``section``, less those shown with a claim."""
    o = ctx.analysis(area)
    used = _claim_body(ctx)[2]
    return [f for f in o.figures if _route(area, f[0]) == section and f[0] not in used] \
        if o.available else []


def _section_checks(ctx: Context, area: str, heading: str = "Verdicts of this analysis"):
    """The check blocks of ``area`` not already shown with their claim in the body."""
    checks = ctx.checks_of(area)
    shown = _claim_body(ctx)[1]
    rest = [c for c in checks if c.id not in shown]
    if not rest:
        return [], tuple(checks)
    return [Heading(heading + " (not shown with a claim)", level=2)] + \
        [_check_block(c) for c in rest], tuple(checks)


_FIG_NO = re.compile(r"figs?\. (\d+)(?:, (\d+))?", re.I)


def _claim_body(ctx: Context):
    """The body's claim blocks and the checks and figures they show (computed once)."""
    if getattr(ctx, "_claim_body_cache", None) is None:
        checks = ctx.all_checks()
        verdicts, _ = judge(checks)
        sim = ctx.analysis("simulation")
        figs = {f[0]: f for f in sim.figures} if sim.available else {}
        used: set[str] = set()

        def figures_for(v):
            out = []
            for m in _FIG_NO.finditer(v.claim.where):
                for n in filter(None, m.groups()):
                    for slug, f in figs.items():
                        if f"-fig{n}-" in slug and slug not in used and n != "3":
                            used.add(slug)
                            out.append(Figure(*f))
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
    verdicts = apply_envelopes(verdicts, envs := ctx.summary_of("envelopes"))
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
    figs = _figs_for(ctx, "frequency", "frequency")
    if o.figures_note:
        blocks.append(Notice(o.figures_note, kind="warning"))
    blocks += _figure_blocks(figs)
    shown = {k: v for k, v in summary.items() if k != "robustness"}
    blocks += json_blocks(shown)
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
    blocks += _figure_blocks(_figs_for(ctx, "lmi", "lmi"))
    blocks += json_blocks(summary)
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
    figs = _figs_for(ctx, "simulation", "simulation")
    blocks: list = []
    if not any("fig3" in f[0].lower() or "reference" in f[0].lower() for f in figs):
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
    blocks += json_blocks(shown)
    cb, checks = _section_checks(ctx, "simulation")
    blocks += cb
    return Section("simulation", title, tuple(blocks), json_key="simulation",
                   json_value=summary, checks=checks, appendix=True)


def section_validation(ctx: Context) -> Section:
    """Linear against nonlinear validation, including the empirical frequency response.

    From :mod:`hsea_analysis.validation` (steady-state error over K_e against e_ss, small-
    signal steps, empirical frequency response), plus any validation figures of the
    simulation.
    """
    title = "Linear against nonlinear validation"
    o = ctx.analysis("validation")
    blocks: list = []
    sim = ctx.analysis("simulation")
    sim_figs = _figs_for(ctx, "simulation", "validation") if sim.available else []
    if not o.available:
        blocks.append(_unavailable("the comparison of the nonlinear simulator with the linear "
                                   "analysis (steady-state error over K_e, small-signal steps, "
                                   "empirical frequency response)", o.reason))
        blocks += _figure_blocks(sim_figs)
        return Section("validation", title, tuple(blocks), status="not-available", appendix=True)
    summary = ctx.summary_of("validation")
    if o.figures_note:
        blocks.append(Notice(o.figures_note, kind="warning"))
    blocks += _figure_blocks(_figs_for(ctx, "validation", "validation")) + \
        _figure_blocks(sim_figs)
    blocks += json_blocks(summary)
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
        figs = _figs_for(ctx, area, "robustness")
        if summary.get(field) is None and not figs:
            blocks.append(Notice(f"Not yet available in this version: the {what} (the "
                                 f"{area} summary has no '{field}' result).",
                                 kind="unavailable"))
            continue
        parts.append(area)
        blocks.append(Heading(f"{what[0].upper()}{what[1:]} ({area})", level=2))
        blocks += _figure_blocks(figs)
        if summary.get(field) is not None:
            blocks += json_blocks(summary[field], level=3)
    return Section("robustness", title, tuple(blocks),
                   status="available" if parts else "not-available", appendix=True)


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
    ("uncertainty", section_uncertainty),
    ("reproducibility", section_reproducibility),
)


def build_sections(ctx: Context) -> list[Section]:
    """Every section in report order; the summary is built last (it gathers all verdicts)."""
    built = {sid: fn(ctx) for sid, fn in SECTION_ORDER if sid != "summary"}
    built["summary"] = section_summary(ctx)
    return [built[sid] for sid, _ in SECTION_ORDER]
