"""The report's "Repairs" section: for each failing claim, the nearest verified design change."""

from __future__ import annotations

from .document import Cell, Notice, Para, Section, Table

__all__ = ["section_repairs"]


def _changes(r: dict) -> str:
    return "; ".join(f"{k} {o:.4g} -> {n:.4g}" for k, (o, n) in r["changed"].items()) or "-"


def _checks(r: dict) -> str:
    v = r["verified"]
    parts = []
    if "sampled_1kHz" in v:
        s = v["sampled_1kHz"]
        parts.append(f"{s['loop']} at dt = {s['dt']:g} s: spectral radius "
                     f"{s['spectral_radius']:.6g}" if s["spectral_radius"] is not None else
                     f"{s['loop']}: no point")
    if "condition_14" in v:
        c = v["condition_14"]
        parts.append(f"corrected (14): k3s2 eps3 = {c['k3s2'] * c['eps3']:.4g} >= h^2/4 = "
                     f"{c['h2_over_4']:.4g}, k3s2 >= 0: {'holds' if c['holds'] else 'fails'}")
    if "certificate" in v:
        c = v["certificate"]
        parts.append(f"LMI decay rate {c['rate']:.4g} 1/s ({c['solver']}, re-verified)"
                     if c["holds"] else "no LMI certificate")
    if "estimates" in v:
        e = v["estimates"]
        parts.append(f"final estimates K_e_hat {e['K_e_hat_final']:.5g} N/m (actual "
                     f"{e['K_e']:.5g}), B_e_hat {e['B_e_hat_final']:.4g} N s/m (actual "
                     f"{e['B_e']:.4g}): {'holds' if e['holds'] else 'fails'}")
    if "nonlinear" in v:
        runs = v["nonlinear"]["runs"]
        parts.append("runs: " + ", ".join(
            f"{n} {'works' if x['works'] else 'fails'}" for n, x in runs.items()))
    if "envelope" in v:
        e = v["envelope"]
        parts.append("envelope: all hold" if e["all_hold"] else
                     "envelope fails at " + ", ".join(f"{f['assumption']} = {f['value']:.4g}"
                                                      for f in e["fails_at"]))
    return "; ".join(parts)


def _margins(r: dict) -> str:
    out = []
    for k, m in r["margins_to_failure"].items():
        d = f"{'>=' if m.get('down_open') else ''}{m['down']:g}"
        u = f"{'>=' if m.get('up_open') else ''}{m['up']:g}"
        out.append(f"{k}: /{d}, x{u}")
    return "; ".join(out) or "-"


def section_repairs(ctx) -> Section:
    """Repairs (appendix): the quick search of the report's ``repairs`` stage, one row per claim."""
    o = ctx.analysis("repairs")
    if not o.available:
        return Section("repairs", "Repairs", (Notice(
            f"Not available in this version: the repairs ({o.reason}).", kind="unavailable"),),
            status="not-available", appendix=True)
    reps = ctx.summary_of("repairs")["repairs"]
    blocks: list = [Para(
        "For each claim that fails at these parameters, the nearest change of the designer's "
        "choices (gains, robust term, adaptation gains, the reference ramp's duration) that "
        "makes it hold, the plant and the sampling rate left "
        "alone. Nearest: smallest sqrt(sum ln(new/old)^2) over the changed gains; the repair "
        "is placed 10 % of that distance beyond the claim's boundary. Searched with scipy "
        "(COBYLA from several starts for C1's gains, vectorised differential evolution through "
        "the batch simulator for the PID gains) and cvxpy (the robust term, convex in the log "
        "gains); verified on the repaired set by the 1 kHz eigenvalues, an LMI certificate, the "
        "nonlinear runs of the paper's scenarios and the claim's envelope of unstated plant "
        "values. Margins: the factor by which each changed gain may be divided (/) or "
        "multiplied (x), the others fixed, before the claim fails again. This is the report's "
        "quick search (fewer starts and generations); 'hsea-report repair --out DIR' runs the "
        "full one and writes a parameter file per repair.")]
    if not reps:
        blocks.append(Para("Every repairable claim holds at these parameters."))
    else:
        rows = tuple((Cell(r["claim"], style="mono"),
                      Cell("found" if r["found"] else "not found",
                           style="re" if r["found"] else "nre"),
                      Cell(_changes(r), style="mono"),
                      Cell(f"{r['objective'].get('distance', float('nan')):.3g}"),
                      Cell(r["holds"] or r["why"]),
                      Cell(_checks(r)), Cell(_margins(r), style="mono")) for r in reps)
        blocks.append(Table(("claim", "result", "changed", "distance", "holds", "verified",
                             "margins to failure"), rows,
                            caption="Repairs of the failing claims (report's quick search)",
                            widths=(1.2, 0.8, 2.4, 0.7, 1.4, 3.2, 2.0)))
    return Section("repairs", "Repairs", tuple(blocks), json_key="repairs", json_value=reps,
                   appendix=True)
