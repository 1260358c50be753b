"""The report's claims of the paper: counts by verdict, one row per claim, toolkit validation."""

from __future__ import annotations

from ..checks import Check
from ..ledger import covered_claims
from ..ledger.verdicts import CLAIM_VERDICTS, RULE, ClaimVerdict, ToolkitResult
from .document import Cell, Heading, Para, Table

__all__ = ["CLAIM_MARKS", "claim_counts", "claims_blocks", "claims_table_blocks"]

CLAIM_MARKS = {
    "confirmed": ("[Re]", "re", "confirmed: the claim holds on the model it is judged on"),
    "conditional": ("[Re|c]", "unknown",
                    "holds only under a stated condition on an assumption the paper leaves open"),
    "erratum": ("[¬Re]", "nre",
                "not confirmed as printed: the printed form is wrong; the fix is given"),
    "gap": ("[¬Re]", "nre",
            "not confirmed: the printed argument does not establish the conclusion"),
    "not-reproduced": ("[¬Re]", "nre",
                       "not confirmed: the toolkit's results do not support the claim"),
    "untestable": ("[?]", "unknown",
                   "not tested: no way from the paper (reason given), or no check yet"),
}
"""Mark, style and meaning of each claim verdict."""


def claim_counts(verdicts: list[ClaimVerdict]) -> dict[str, int]:
    """Number of claims of each verdict of :data:`CLAIM_VERDICTS` (zeros included)."""
    counts = {v: 0 for v in CLAIM_VERDICTS}
    for v in verdicts:
        counts[v.verdict] += 1
    return counts


def _links(ids, by_id: dict[str, list[Check]]) -> tuple[tuple[str, str], ...]:
    out = []
    for k in ids:
        found = by_id.get(k, [])
        shown = ", ".join(c.verdict + (" (error)" if c.error else "") for c in found)
        out.append((f"{k} [{shown or 'not run'}]", f"check-{k}"))
    return tuple(out)


def claims_blocks(verdicts: list[ClaimVerdict], tools: list[ToolkitResult],
                  checks: list[Check], ledger_checks: list[Check]) -> list:
    """The summary's blocks on the claims: lead counts, coverage and the counts by verdict
    (the table of every claim is :func:`claims_table_blocks`, in the appendix).

    Parameters
    ----------
    verdicts, tools : from :func:`hsea_analysis.ledger.verdicts.judge` over ``checks``
    checks : list of Check
        Every check of the report.
    ledger_checks : list of Check
        The checks ``hsea-report check`` runs (the symbolic and unit ledger).
    """
    counts = claim_counts(verdicts)
    n = len(verdicts)
    tested = n - counts["untestable"]
    n_nre = counts["erratum"] + counts["gap"] + counts["not-reproduced"]
    tool_ids = {t.id for t in tools}
    passed = sum(t.passed for t in tools)
    covered = covered_claims(ledger_checks)
    partial = sum(bool(c["not_run"]) for c in covered)
    blocks: list = [
        Para(f"Of {n} claims of the paper: {counts['confirmed']} confirmed [Re], "
             f"{counts['conditional']} conditional, {n_nre} not confirmed [¬Re] "
             f"({counts['erratum']} errata, {counts['gap']} gaps in the argument, "
             f"{counts['not-reproduced']} not reproduced), {counts['untestable']} untestable.",
             style="lead"),
        Para(f"Coverage: {n} claims, of which {tested} tested."),
        Para(f"Behind them stand {len(checks) - len(tool_ids)} checks of the paper and "
             f"{len(tools)} toolkit validations ({passed} passed), which are not counted as "
             f"confirmations. 'hsea-report check' runs the {len(ledger_checks)} symbolic and "
             f"unit checks only: they bear on {len(covered)} of these claims, {partial} of "
             "which also rest on frequency, LMI, simulation or validation checks that only "
             "the full report runs, so its claim verdicts (check --json 'claims', with "
             "'not_run') may differ from these."),
        Para("Rule: " + RULE, style="small"),
    ]
    rows = [(Cell(v), Cell(CLAIM_MARKS[v][0], style=CLAIM_MARKS[v][1]), Cell(str(counts[v])),
             Cell(CLAIM_MARKS[v][2])) for v in CLAIM_VERDICTS]
    blocks.append(Table(("verdict", "mark", "claims", "meaning"), tuple(rows),
                        caption=f"{n} claims of the paper by verdict.",
                        widths=(1.2, 0.7, 0.6, 4)))
    blocks.append(Para("The table of every claim with the checks that decide it, and the "
                       "toolkit validations, are in the appendix ('Claims and their checks')."))
    return blocks


def claims_table_blocks(verdicts: list[ClaimVerdict], tools: list[ToolkitResult],
                        checks: list[Check]) -> list:
    """The table of every claim (id, where, kind, mark, verdict, deciding, other primary and
    supporting checks, linked) and the toolkit-validation table.

    Parameters
    ----------
    verdicts, tools : from :func:`hsea_analysis.ledger.verdicts.judge` over ``checks``
    checks : list of Check
        Every check of the report.
    """
    blocks: list = []
    passed = sum(t.passed for t in tools)
    by_id: dict[str, list[Check]] = {}
    for c in checks:
        by_id.setdefault(c.id, []).append(c)
    blocks.append(Heading("Claims of the paper", level=2))
    rows = []
    for v in verdicts:
        mark, style = CLAIM_MARKS[v.verdict][:2]
        deciding = Cell(v.reason if v.verdict == "untestable" else "",
                        links=_links(v.decided_by, by_id))
        rows.append((Cell(style="mono", links=((v.claim.id, f"claim-{v.claim.id}"),)),
                     Cell(v.claim.where), Cell(v.claim.kind), Cell(mark, style=style),
                     Cell(v.verdict + (f": {v.condition}" if v.condition else "")), deciding,
                     Cell(links=_links([k for k in v.claim.checks if k not in v.decided_by],
                                       by_id)),
                     Cell(links=_links(v.claim.supporting, by_id))))
    blocks.append(Table(("id", "where", "kind", "mark", "verdict", "decided by",
                         "other primary", "supporting"), tuple(rows),
                        caption="One verdict per claim, decided by its primary checks (on the "
                                "model the claim is judged on); supporting checks (on a "
                                "simplification, or a point of an envelope) are shown, each "
                                "with its own verdict, and do not decide.",
                        widths=(1.5, 0.9, 0.9, 0.6, 0.9, 2.0, 1.8, 2.0)))
    blocks.append(Heading("Toolkit validation", level=2))
    blocks.append(Para("Checks of the toolkit itself (self-consistency, file echo, properties "
                       "the parameter validator guarantees): pass or fail, not evidence about "
                       "the paper."))
    rows = tuple((Cell(links=_links([t.id], by_id)), Cell("pass" if t.passed else "FAIL"),
                  Cell(t.reason)) for t in tools)
    blocks.append(Table(("check", "result", "why it is not a claim of the paper"), rows,
                        caption=f"{len(tools)} toolkit validations, {passed} passed.",
                        widths=(1.6, 0.6, 4)))
    return blocks
