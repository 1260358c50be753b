"""The report's uncertainty section: probability per claim over the declared uncertainty, and why."""

from __future__ import annotations

from .document import Cell, Notice, Para, Section, Table
from .stages import Context

__all__ = ["section_uncertainty"]


def _num(v, fmt: str = ".3f") -> str:
    return "n/a" if v is None else format(v, fmt)


def _laws_table(summary: dict) -> Table:
    rows = []
    for p in summary["parameters"]:
        lo, hi = p["range"]
        law = p["law"] + (f" (mean {p['mean']:.4g}, sd {p['sd']:.3g})" if p["law"] == "normal"
                          else "")
        rows.append((Cell(p["parameter"], style="mono"), Cell(p["distribution"]), Cell(law),
                     Cell(f"{lo:.4g} to {hi:.4g} {p['unit']}".rstrip()), Cell(p["reason"])))
    return Table(("parameter", "declared", "law", "support", "reason"), tuple(rows),
                 caption="The [uncertainty] section of the parameter file ('envelope': the "
                         "range declared next to the value, read from there).",
                 widths=(1.7, 0.9, 1.2, 1.3, 3.4))


def _claims_table(summary: dict) -> Table:
    rows = []
    for c in summary["claims"]:
        top = [s for s in c["sensitivity"] if s["ST"] is not None][:2]
        decides = ", ".join(f"{s['parameter']} (ST {s['ST']:.2f})" for s in top) or \
            "none (the quantity is the same at every sample)"
        rows.append((Cell(c["id"], style="mono"), Cell(c["criterion"]),
                     Cell(f"{c['holds']}/{c['judged']}"), Cell(_num(c["p_holds"])),
                     Cell(f"[{_num(c['ci95'][0])}, {_num(c['ci95'][1])}]"), Cell(decides)))
    return Table(("claim", "criterion", "holds", "p", "95 % interval", "deciding parameters"),
                 tuple(rows), widths=(1.5, 1.3, 0.7, 0.6, 1.1, 3))


def section_uncertainty(ctx: Context, figures: list) -> Section:
    """Uncertainty study at the report's small N (the ``uncertainty`` command runs more).

    ``figures``: the Figure blocks the report routes to this section.
    """
    o = ctx.analysis("uncertainty")
    title = "Uncertainty study"
    if not o.available:
        return Section("uncertainty", title, (Notice(
            f"Not yet available in this version: the uncertainty study. Reason: {o.reason}.",
            kind="unavailable"),), status="not-available", appendix=True)
    s = ctx.summary_of("uncertainty")
    if s.get("note"):
        return Section("uncertainty", title, (Notice(f"Not run: {s['note']}."),),
                       json_key="uncertainty", json_value=s, appendix=True)
    blocks: list = [Para(
        f"How likely each claim's criterion holds when the parameters vary as the file's "
        f"[uncertainty] section declares: {s['samples']} samples of one scrambled Sobol' "
        f"sequence (seed {s['seed']}), each {s['evaluations_per_sample']} evaluations "
        f"(Saltelli's design, for the sensitivity). The probability counts the samples' own "
        f"points; its interval is the {s['probability_interval']} interval. The sensitivity "
        f"is that of the criterion's continuous quantity: {s['sensitivity_method']}; at this "
        f"small N the indices are rough (their bootstrap half-widths are in summary.json). "
        f"Larger studies: hsea-report uncertainty --samples N (local processes or a Dask "
        f"cluster). The criterion pid-works (six closed-loop runs per evaluation) is judged "
        f"there, not here, to keep the report's build time."), _claims_table(s),
        _laws_table(s)]
    blocks += figures
    return Section("uncertainty", title, tuple(blocks), json_key="uncertainty", json_value=s,
                   appendix=True)
