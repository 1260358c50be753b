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
computed, whatever its verdict field says.  ``conditional`` comes from the evaluation across
assumption envelopes (issue 12 part 3, :func:`apply_envelopes` over the ``envelopes`` stage):
a claim whose own criterion flips inside a declared range gets it, with ``condition``.  Checks that test the toolkit itself
(``toolkit_validation``) are judged apart (:func:`toolkit_results`): pass when computed and
``confirmed``; they are never evidence about the paper.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..checks import Check
from .register import Claim, Register, load_register

__all__ = ["CLAIM_VERDICTS", "RULE", "ClaimVerdict", "ToolkitResult", "apply_envelopes",
           "claim_verdict", "condition_text", "judge", "toolkit_results"]

CLAIM_VERDICTS = ("confirmed", "conditional", "erratum", "gap", "not-reproduced", "untestable")
"""The verdicts a claim can take (a check takes one of :data:`hsea_analysis.checks.VERDICTS`)."""

_PRECEDENCE = ("erratum", "not-reproduced", "gap")

RULE = ("Each claim's verdict is decided by its primary checks only (those on the model the "
        "claim is judged on); supporting checks are shown, not counted. Any primary erratum -> "
        "erratum; else any not-reproduced -> not-reproduced; else any gap -> gap; else all "
        "primary checks computed and confirmed -> confirmed; else (a primary check untestable, "
        "not computed or not run) -> untestable. A claim the register marks untestable, or "
        "that has only a todo (\"not yet checked: ...\"), is untestable with that reason. "
        "A claim whose own criterion (the computation of its deciding check) holds at some "
        "and fails at other evaluated points of the assumption envelopes it reads is "
        "conditional (if its other primary checks are confirmed), with the condition stated "
        "numerically.")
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


def _fmt_interval(iv, unit: str) -> str:
    lo, hi = iv
    return f"[{lo:.3g}, {hi:.3g}] {unit}".rstrip()


def condition_text(envelope: list) -> str:
    """The numeric condition of a claim from its envelope entries where the criterion flips.

    ``"holds only for plant.D_p in [7.96e-08, 2.4e-07] m^3/rad"`` per range entry, the readings
    that hold per reading entry; entries joined by ``"; "``.
    """
    parts = []
    for e in envelope:
        pts = e.get("points", [])
        if all(r for _, r in pts) or not any(r for _, r in pts):
            continue
        if e.get("boundary") and isinstance(e["range"], list) and "scale" in e:
            ivs = " or ".join(_fmt_interval(iv, e.get("unit", "")) for iv in e["holds_for"])
            parts.append(f"holds only for {e['assumption']} in {ivs}")
        else:
            parts.append(f"holds only for {e['assumption']} = "
                         + " or ".join(str(v) for v in e["holds_for"]))
    return "; ".join(parts)


def _others_confirmed(claim: Claim, covered: set, have: dict | None) -> bool:
    """Every primary check of ``claim`` outside ``covered`` (the checks whose criterion flips)
    was computed and is ``confirmed`` (``True`` when the checks are not given)."""
    if have is None:
        return True
    for k in claim.checks:
        if k in covered:
            continue
        done = [c for c in have.get(k, []) if not c.error]
        if not done or any(c.verdict != "confirmed" for c in done):
            return False
    return True


def apply_envelopes(verdicts: list, envelopes: dict | None, checks=None) -> list:
    """Claim verdicts with the envelope evaluation (the report's ``envelopes`` stage) applied.

    For each criterion of ``envelopes["criteria"]`` and each claim it names, the claim's
    ``envelope`` gains the criterion's entries ``{assumption, range, holds_for, boundary,
    criterion, decides}``.  A deciding criterion (``decides``) that holds at some evaluated
    points and fails at others makes the claim ``conditional`` with :func:`condition_text`
    -- provided every other primary check of the claim (one no flipping criterion recomputes)
    is ``confirmed`` among ``checks``: otherwise that check fails the claim at every point
    and the rule's verdict stays (the flip is in the envelope and the reason).  Without
    ``checks`` that proviso is not applied.  One that holds everywhere or nowhere leaves the
    rule's verdict.  A supporting criterion only adds its entries.  A claim marked untestable
    in the register is left alone.
    """
    if not envelopes:
        return list(verdicts)
    have = None if checks is None else (checks if isinstance(checks, dict) else
                                        _by_id(checks))
    out = []
    for v in verdicts:
        env, cond, flips, covered = list(v.envelope), [], False, set()
        for c in envelopes.get("criteria", []):
            if v.claim.id not in c["claims"]:
                continue
            for e in c["envelope"]:
                env.append({"assumption": e["assumption"],
                            "range": e.get("range", e.get("readings")),
                            "holds_for": e["holds_for"], "boundary": e["boundary"],
                            "criterion": c["criterion"], "decides": c["decides"],
                            "unit": e.get("unit", ""), "points": e["points"],
                            **({"scale": e["scale"]} if "scale" in e else {})})
            if c["decides"] and not (c["all_hold"] or c["none_hold"]):
                flips = True
                covered.add(c["check"])
                cond.append(condition_text(env[len(env) - len(c["envelope"]):]) or
                            f"holds only at the corners {c['corners']}")
        if env == v.envelope:
            out.append(v)
            continue
        if flips and not v.claim.untestable and _others_confirmed(v.claim, covered, have):
            cond_s = "; ".join(cond)
            out.append(ClaimVerdict(v.claim, "conditional", decided_by=v.decided_by,
                                    reason=f"conditional ({v.verdict} at the chosen values): "
                                           f"{cond_s}", not_run=v.not_run, condition=cond_s,
                                    envelope=env))
        elif flips and not v.claim.untestable:
            out.append(ClaimVerdict(
                v.claim, v.verdict, decided_by=v.decided_by,
                reason=(f"{v.reason}; the criterion of {', '.join(sorted(covered))} holds in "
                        f"part of the envelope ({'; '.join(cond)}), but another primary "
                        "check fails the claim at every point"),
                not_run=v.not_run, condition=v.condition, envelope=env))
        else:
            out.append(ClaimVerdict(v.claim, v.verdict, decided_by=v.decided_by,
                                    reason=v.reason, not_run=v.not_run, condition=v.condition,
                                    envelope=env))
    return out
