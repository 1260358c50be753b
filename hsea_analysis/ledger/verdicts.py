"""One verdict per claim of the paper, from its checks, by one stated rule.

Each claim of the register (:mod:`hsea_analysis.ledger.register`) names its evidence in two
lists: ``checks``, the *primary* checks, computed on the model the claim is judged on
(``judged_on``: e.g. the full-order loop sampled at the paper's 1 kHz for a claim about the
implemented controller, the printed equation for a derivation); and ``supporting``, checks
shown with the claim that do not decide it (a result on a simplification such as the ideal
loop or continuous control, or a point of an assumption envelope).

The rule (:data:`RULE`), applied to the primary checks only:

1. a claim marked ``untestable`` in the register is ``untestable``, with the register's reason;
2. a claim with no checks and a ``todo`` is ``untestable``, reason ``"not yet checked: <todo>"``;
3. else, if any primary check is ``erratum`` -> ``erratum``;
4. else, if any primary check is ``not-reproduced`` -> ``not-reproduced``;
5. else, if any primary check is ``gap`` -> ``gap``;
6. else, if every primary check was computed and is ``confirmed`` -> ``confirmed``;
7. else (a primary check is ``untestable``, could not be computed, or was not run)
   -> ``untestable``, naming those checks.

A check that could not be computed (``error`` set) or is absent from the run counts as not
computed, whatever its verdict field says.  ``conditional`` is a claim verdict reserved for the
evaluation across assumption envelopes (issue 12 part 3); until that exists every claim's
``condition`` is ``None`` and its ``envelope`` empty.  Checks that test the toolkit itself
(``toolkit_validation``) are judged apart (:func:`toolkit_results`): pass when computed and
``confirmed``; they are never evidence about the paper.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..checks import Check
from .register import Claim, Register, load_register

__all__ = ["CLAIM_VERDICTS", "RULE", "ClaimVerdict", "ToolkitResult", "claim_verdict",
           "judge", "toolkit_results"]

CLAIM_VERDICTS = ("confirmed", "conditional", "erratum", "gap", "not-reproduced", "untestable")
"""The verdicts a claim can take (a check takes one of :data:`hsea_analysis.checks.VERDICTS`)."""

_PRECEDENCE = ("erratum", "not-reproduced", "gap")

RULE = ("Each claim's verdict is decided by its primary checks only (those on the model the "
        "claim is judged on); supporting checks are shown, not counted. Any primary erratum -> "
        "erratum; else any not-reproduced -> not-reproduced; else any gap -> gap; else all "
        "primary checks computed and confirmed -> confirmed; else (a primary check untestable, "
        "not computed or not run) -> untestable. A claim the register marks untestable, or "
        "that has only a todo (\"not yet checked: ...\"), is untestable with that reason. "
        "conditional is reserved for the evaluation across assumption envelopes.")
"""The rule of this module in one paragraph, as the report prints it."""


@dataclass(frozen=True)
class ClaimVerdict:
    """A claim of the register with its one verdict.

    Attributes
    ----------
    claim : Claim
        The register's entry.
    verdict : str
        One of :data:`CLAIM_VERDICTS`.
    decided_by : tuple of str
        The primary checks whose verdict is the claim's (empty when none decides).
    reason : str
        Why, in words: the deciding checks, or why the claim is untestable.
    not_run : tuple of str
        Evidence checks (primary or supporting) absent from the checks given.
    condition : str or None
        The condition under which the claim holds (``conditional`` only; issue 12 part 3).
    envelope : list
        ``[{assumption, range, holds_for, boundary}]`` of the envelope evaluation (part 3).
    """

    claim: Claim
    verdict: str
    decided_by: tuple[str, ...] = ()
    reason: str = ""
    not_run: tuple[str, ...] = ()
    condition: str | None = None
    envelope: list = field(default_factory=list)

    def __post_init__(self):
        if self.verdict not in CLAIM_VERDICTS:
            raise ValueError(f"claim verdict must be one of {CLAIM_VERDICTS}; "
                             f"got {self.verdict!r}")

    def to_json(self) -> dict:
        """The claim's entry of summary.json ``claims``."""
        c = self.claim
        return {"id": c.id, "quote": c.quote, "where": c.where, "kind": c.kind,
                "verdict": self.verdict, "condition": self.condition,
                "checks": list(c.checks), "supporting": list(c.supporting),
                "envelope": list(self.envelope), "decided_by": list(self.decided_by),
                "reason": self.reason}


@dataclass(frozen=True)
class ToolkitResult:
    """A toolkit-validation check with its pass/fail (summary.json ``toolkit_validation``)."""

    id: str
    verdict: str
    passed: bool
    reason: str

    def to_json(self) -> dict:
        return {"id": self.id, "verdict": self.verdict, "passed": self.passed,
                "reason": self.reason}


def _by_id(checks) -> dict[str, list[Check]]:
    out: dict[str, list[Check]] = {}
    for c in checks:
        out.setdefault(c.id, []).append(c)
    return out


def claim_verdict(claim: Claim, checks) -> ClaimVerdict:
    """The one verdict of ``claim`` by :data:`RULE`.

    Parameters
    ----------
    claim : Claim
        A register entry.
    checks : iterable of Check or dict of str to list of Check
        The checks computed (any superset or subset of the claim's evidence).

    Returns
    -------
    ClaimVerdict
    """
    have = checks if isinstance(checks, dict) else _by_id(checks)
    not_run = tuple(k for k in claim.checks + claim.supporting if k not in have)
    if claim.untestable:
        return ClaimVerdict(claim, "untestable", reason=claim.untestable)
    if not claim.checks:
        return ClaimVerdict(claim, "untestable", reason=f"not yet checked: {claim.todo}")
    verdicts: dict[str, list[str]] = {}
    missing = []
    for k in claim.checks:
        done = [c for c in have.get(k, []) if not c.error]
        if not done or len(done) < len(have.get(k, [])):
            missing.append(k)
        for c in done:
            verdicts.setdefault(c.verdict, []).append(k)
    for v in _PRECEDENCE:
        if v in verdicts:
            ids = tuple(dict.fromkeys(verdicts[v]))
            return ClaimVerdict(claim, v, decided_by=ids, reason=f"{v}: {', '.join(ids)}",
                                not_run=not_run)
    untested = sorted(set(missing) | set(verdicts.get("untestable", [])))
    if untested:
        return ClaimVerdict(claim, "untestable", reason="primary evidence not computed or "
                            f"untestable: {', '.join(untested)}", not_run=not_run)
    return ClaimVerdict(claim, "confirmed", decided_by=claim.checks,
                        reason=f"confirmed: {', '.join(claim.checks)}", not_run=not_run)


def toolkit_results(register: Register, checks) -> list[ToolkitResult]:
    """Pass/fail of each toolkit-validation check of ``register`` among ``checks``.

    A check absent from ``checks`` is left out; one that could not be computed fails.
    """
    have = _by_id(checks)
    out = []
    for t in register.toolkit_validation:
        for c in have.get(t.id, []):
            out.append(ToolkitResult(t.id, c.verdict,
                                     c.verdict == "confirmed" and not c.error, t.reason))
    return out


def judge(checks, register: Register | None = None
          ) -> tuple[list[ClaimVerdict], list[ToolkitResult]]:
    """Every claim's verdict and every toolkit check's pass/fail, from the checks computed.

    Parameters
    ----------
    checks : iterable of Check
        E.g. every check of the full report, or the symbolic ledger of ``hsea-report check``.
    register : Register, optional
        Default: the shipped register (:func:`load_register`).

    Returns
    -------
    (list of ClaimVerdict, list of ToolkitResult)
        In register order, one entry per claim.
    """
    register = load_register() if register is None else register
    checks = list(checks)
    have = _by_id(checks)
    return ([claim_verdict(c, have) for c in register.claims],
            toolkit_results(register, checks))
