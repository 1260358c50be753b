"""The verification ledger: every numbered equation, Propositions 1-2 and Theorem 1, with computed verdicts.

Each check compares a transcription of :mod:`hsea_analysis.symbolic.paper_eqs` with a
derivation of :mod:`hsea_analysis.symbolic` (a simplified residual, a definiteness test, a root
or Routh test) or with :mod:`hsea_analysis.symbolic.units` (a dimension check).  The verdicts
are computed on every call; only the derivations are cached.  Numeric evidence is evaluated at
the values of the parameter file passed in.

The checks live in one module per part of the paper and register through ``@_check`` when
imported: the parts are imported below in the paper's order, which is the ledger's order.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..checks import Check
from ..params import Params

# isort: off
# the parts register their checks on import, in the paper's order (= the ledger's order);
# first, since .units imports .impedance
from . import plant, drc, adaptation, impedance, pid, readings  # noqa: F401
from ._common import _REGISTRY
from .units import _unit_checks
# isort: on

__all__ = ["ENVELOPE_NOT_EVALUATED", "check_ids", "covered_claims", "format_ledger", "run_checks", "write_ledger_json"]


def check_ids() -> list[str]:
    """Ids of the symbolic checks in ledger order (the unit checks follow)."""
    return [r[0] for r in _REGISTRY]


def run_checks(params: Params, ids=None) -> list[Check]:
    """Compute every ledger entry of the symbolic and units sections.

    Parameters
    ----------
    params : Params
        Parameter set; numeric evidence is evaluated at its values.
    ids : iterable of str, optional
        Compute only these checks (default: all).

    Returns
    -------
    list of Check
        One entry per claim.  A check whose computation raises is returned with ``error`` set
        (and verdict ``untestable``) instead of stopping the run.
    """
    if not isinstance(params, Params):
        raise ValueError(f"params must be a hsea_analysis.params.Params; got {type(params).__name__}")
    want = None if ids is None else set(ids)
    out: list[Check] = []
    for id_, eqs, claim, section, fn in _REGISTRY:
        if want is not None and id_ not in want:
            continue
        try:
            r = fn(params)
            if r.pop("erratum_only", False) and r["verdict"] == "confirmed":
                # the consequence text describes the error; it does not apply
                r["consequence"] = "The printed form agrees with the derivation."
            out.append(Check(id=id_, equations=eqs, claim=claim, section=section, **r))
        except Exception as exc:
            out.append(Check(id=id_, equations=eqs, claim=claim, section=section,
                             verdict="untestable", error=f"{type(exc).__name__}: {exc}"))
    if want is None or any(i.startswith("units-") for i in want):
        out.extend(c for c in _unit_checks(params) if want is None or c.id in want)
    return out


def format_ledger(checks: list[Check]) -> str:
    """The ledger as a plain-text table (id, equations, verdict, evidence), rendered with rich."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    table = Table(title="Verification ledger", show_lines=False, expand=False)
    for col in ("id", "eqs", "verdict", "evidence"):
        table.add_column(col, overflow="fold")
    for c in checks:
        verdict = c.verdict + (" (ERROR)" if c.error else "")
        ev = c.error if c.error else c.evidence
        table.add_row(escape(c.id), ",".join(str(e) for e in c.equations), verdict,
                      escape(ev if len(ev) <= 240 else ev[:237] + "..."))
    counts: dict[str, int] = {}
    for c in checks:
        counts[c.verdict] = counts.get(c.verdict, 0) + 1
    import io

    console = Console(width=160, record=True, file=io.StringIO(), color_system=None)
    console.print(table)
    errors = sum(1 for c in checks if c.error)
    console.print(f"{len(checks)} checks: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
                  + (f"; {errors} could not be computed" if errors else ""))
    return console.export_text()


#: ``envelope`` of a ``check --json`` claim whose verdict an envelope criterion can change
ENVELOPE_NOT_EVALUATED = "not evaluated (run hsea-report)"


def covered_claims(checks: list[Check], enveloped=frozenset()) -> list[dict]:
    """The claims of the register that ``checks`` bear on, each with its verdict from them.

    A claim is listed when at least one of its evidence checks (primary or supporting) is
    among ``checks``; its verdict follows :data:`.verdicts.RULE` over the checks given, and
    ``not_run`` names its evidence checks that are not among them (in ``hsea-report check``:
    the frequency, LMI, simulation and validation checks of the full report).  ``envelope``
    is :data:`ENVELOPE_NOT_EVALUATED` for a claim in ``enveloped`` (one whose verdict the
    full report's envelope criteria can change: ``check`` runs none), else ``None``.
    """
    from .verdicts import judge

    ids = {c.id for c in checks}
    verdicts, _ = judge(checks)
    return [{"id": v.claim.id, "where": v.claim.where, "kind": v.claim.kind,
             "verdict": v.verdict, "checks": list(v.claim.checks),
             "supporting": list(v.claim.supporting), "decided_by": list(v.decided_by),
             "not_run": list(v.not_run), "reason": v.reason,
             "envelope": ENVELOPE_NOT_EVALUATED if v.claim.id in enveloped else None}
            for v in verdicts if ids & set(v.claim.checks + v.claim.supporting)]


def write_ledger_json(checks: list[Check], path, enveloped=frozenset()) -> None:
    """Write ``{"checks": [c.to_json() ...], "claims": covered_claims(checks, enveloped)}``
    to ``path`` (UTF-8, indented)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps({"checks": [c.to_json() for c in checks],
                             "claims": covered_claims(checks, enveloped)}, indent=2,
                            default=str),
                 encoding="utf-8")
