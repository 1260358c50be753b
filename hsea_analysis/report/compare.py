"""Compare the summary.json of two parameter sets: which claims change verdict, and why.

The comparison is a pure function of the two summaries (and the claims register):

* the **parameters** that differ (``section.key``, value in A and B, SI unit, relative change);
* the **claims whose verdict differs**; for each, its deciding checks (``decided_by`` in A or
  B, and every primary check whose verdict differs) with their verdicts in A and B and the
  **numbers that moved**: the checks' structured fields (``extra``) and the numbers of their
  evidence texts, paired where the surrounding words are the same;
* the **causes** of each change: the differing parameters that the claim's computation reads.
  A parameter is a cause when the register lists it among the claim's ``assumptions``, or
  when its section is read by the section of one of the claim's primary checks
  (:data:`CHECK_READS`, one approximate map from check section to parameter sections);
* the claims whose verdict holds but whose deciding checks' numbers moved, and every check
  whose verdict differs.
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass, field, fields

from ..params import SECTIONS

__all__ = ["APPROXIMATE_NOTE", "CHECK_READS", "CheckDiff", "ClaimDiff", "Comparison",
           "NumberDiff", "ParamDiff", "compare_summaries", "moved_numbers"]

_ALL = tuple(SECTIONS)

CHECK_READS: dict[str, tuple[str, ...]] = {
    "units": (),  # dimension checks of printed forms: no parameter value enters
    "symbolic": ("plant", "environment", "impedance", "drc", "controller", "adaptation",
                 "pid_position", "pid_force", "reference"),
    "frequency": ("plant", "environment", "impedance", "drc", "controller", "pid_position",
                  "pid_force", "run"),
    "lmi": ("plant", "environment", "impedance", "drc", "controller", "adaptation"),
    "simulation": _ALL,
    "validation": _ALL,
}
"""Parameter sections that the checks of each summary.json check section read (approximate:
the section of a check, not the lines of code that compute it)."""

APPROXIMATE_NOTE = (
    "Causes are computed, not typed: a differing parameter is named as a cause of a claim's "
    "change when the claims register lists it among the claim's assumptions, or when the "
    "section of one of the claim's primary checks reads its parameter section. That second "
    "rule is approximate (a map from check section to parameter sections: "
    + "; ".join(f"{k} reads {', '.join(v) if v else 'no parameter'}"
                for k, v in CHECK_READS.items())
    + "): it can name a parameter that a particular check does not use.")

_NUMBER = re.compile(r"(?<![\w.^])(-?)(\d+(?:\.\d*)?|\.\d+)([eE][-+]?\d+)?(?!\w)(?!\.\d)")
_REL_TOL = 1e-9


@dataclass(frozen=True)
class ParamDiff:
    """One parameter whose value differs: ``rel_change`` is (B - A) / |A| (None if not numeric
    or A is 0)."""

    key: str
    a: float | str | None
    b: float | str | None
    unit: str
    rel_change: float | None


@dataclass(frozen=True)
class NumberDiff:
    """A number of a check that moved: ``where`` is ``"extra"`` or ``"evidence"``; ``label``
    the words around it (evidence) or ``"extra.<path> = #"``, ``#`` standing for the number."""

    where: str
    label: str
    a: float
    b: float

    @property
    def rel_change(self) -> float | None:
        """(b - a) / |a|, None when a is 0."""
        return (self.b - self.a) / abs(self.a) if self.a else None


@dataclass(frozen=True)
class CheckDiff:
    """One check in A and B: verdicts, whether it decides the claim there, what moved."""

    id: str
    section: str
    verdict_a: str | None
    verdict_b: str | None
    decides_a: bool = False
    decides_b: bool = False
    numbers: tuple[NumberDiff, ...] = ()
    evidence_a: str = ""
    evidence_b: str = ""


@dataclass(frozen=True)
class ClaimDiff:
    """A claim and its verdict in A and B; ``causes`` are ``(key, why)`` pairs."""

    id: str
    where: str
    quote: str
    verdict_a: str
    verdict_b: str
    reason_a: str
    reason_b: str
    causes: tuple[tuple[str, str], ...]
    checks: tuple[CheckDiff, ...]


@dataclass(frozen=True)
class Comparison:
    """The whole comparison of summary A with summary B (see the module docstring)."""

    label_a: str
    label_b: str
    parameters: tuple[ParamDiff, ...]
    claims: tuple[ClaimDiff, ...]
    held_moved: tuple[ClaimDiff, ...]
    checks_changed: tuple[CheckDiff, ...]
    n_claims: int
    n_checks: int
    only_in: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        """compare.json: plain JSON types only."""
        def num(n: NumberDiff) -> dict:
            return {"where": n.where, "label": n.label, "a": n.a, "b": n.b,
                    "rel_change": n.rel_change}

        def chk(c: CheckDiff) -> dict:
            return {"id": c.id, "section": c.section, "verdict_a": c.verdict_a,
                    "verdict_b": c.verdict_b, "decides_a": c.decides_a,
                    "decides_b": c.decides_b, "numbers": [num(n) for n in c.numbers],
                    "evidence_a": c.evidence_a, "evidence_b": c.evidence_b}

        def claim(c: ClaimDiff) -> dict:
            return {"id": c.id, "where": c.where, "quote": c.quote, "verdict_a": c.verdict_a,
                    "verdict_b": c.verdict_b, "reason_a": c.reason_a, "reason_b": c.reason_b,
                    "causes": [{"key": k, "why": w} for k, w in c.causes],
                    "checks": [chk(x) for x in c.checks]}

        return {"a": self.label_a, "b": self.label_b,
                "parameters": [{"key": p.key, "a": p.a, "b": p.b, "unit": p.unit,
                                "rel_change": p.rel_change} for p in self.parameters],
                "claims_changed": [claim(c) for c in self.claims],
                "claims_held_numbers_moved": [claim(c) for c in self.held_moved],
                "checks_changed": [chk(c) for c in self.checks_changed],
                "counts": {"claims": self.n_claims, "checks": self.n_checks,
                           "claims_changed": len(self.claims),
                           "claims_held_numbers_moved": len(self.held_moved),
                           "checks_changed": len(self.checks_changed),
                           "parameters_changed": len(self.parameters)},
                "only_in": self.only_in, "causes_note": APPROXIMATE_NOTE,
                "check_reads": {k: list(v) for k, v in CHECK_READS.items()}}


def _unit(section: str, name: str) -> str:
    cls = SECTIONS.get(section)
    for f in fields(cls) if cls is not None else ():
        if f.name == name:
            return f.metadata.get("unit", "")
    return ""


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _differs(a, b) -> bool:
    if _is_num(a) and _is_num(b):
        return not math.isclose(a, b, rel_tol=_REL_TOL, abs_tol=0.0)
    return a != b


def parameter_diffs(pa: dict, pb: dict) -> list[ParamDiff]:
    """The parameters (summary.json ``parameters``: section -> key -> SI value) that differ."""
    out = []
    for section in sorted(set(pa) | set(pb)):
        sa, sb = pa.get(section, {}), pb.get(section, {})
        for name in sorted(set(sa) | set(sb)):
            a, b = sa.get(name), sb.get(name)
            if not _differs(a, b):
                continue
            rel = (b - a) / abs(a) if _is_num(a) and _is_num(b) and a else None
            out.append(ParamDiff(f"{section}.{name}", a, b, _unit(section, name), rel))
    return out


def _tokens(text: str) -> tuple[list[str], list[tuple[int, float, int, int]]]:
    """Skeleton tokens of ``text`` (each number replaced by ``#``) and the numbers: (token
    index, value, start, end)."""
    toks: list[str] = []
    nums = []
    pos = 0
    for m in _NUMBER.finditer(text):
        toks.extend(text[pos:m.start()].split())
        nums.append((len(toks), float(m.group(0)), m.start(), m.end()))
        toks.append("#")
        pos = m.end()
    toks.extend(text[pos:].split())
    return toks, nums


def _label(text: str, start: int, end: int) -> str:
    before = text[max(0, start - 48):start]
    before = before[before.find(" ") + 1:] if start > 48 and " " in before else before
    after = re.match(r"\s?[^\s,;:()\[\]]{0,12}", text[end:]).group(0)
    return f"{before.lstrip()}#{after}".strip()


def moved_numbers(text_a: str, text_b: str) -> list[NumberDiff]:
    """The numbers of evidence text ``text_a`` that differ in ``text_b``.

    Both texts are reduced to their words with each number replaced by a placeholder; the
    numbers standing at the same place of a common run of words are paired (difflib), and
    the pairs whose values differ are returned, labelled by the words around them in A.
    """
    ta, na = _tokens(text_a)
    tb, nb = _tokens(text_b)
    at_a = {i: (v, s, e) for i, v, s, e in na}
    at_b = {i: v for i, v, _s, _e in nb}
    out = []
    matcher = difflib.SequenceMatcher(a=ta, b=tb, autojunk=False)
    for block in matcher.get_matching_blocks():
        for k in range(block.size):
            ia, ib = block.a + k, block.b + k
            if ia in at_a and ib in at_b:
                va, s, e = at_a[ia]
                vb = at_b[ib]
                if _differs(va, vb):
                    out.append(NumberDiff("evidence", _label(text_a, s, e), va, vb))
    return out


def _leaves(obj, path: str):
    if isinstance(obj, dict):
        for k in sorted(obj):
            yield from _leaves(obj[k], f"{path}.{k}")
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _leaves(v, f"{path}[{i}]")
    else:
        yield path, obj


def _extra_numbers(ea: dict, eb: dict) -> list[NumberDiff]:
    la, lb = dict(_leaves(ea or {}, "extra")), dict(_leaves(eb or {}, "extra"))
    return [NumberDiff("extra", f"{k} = #", float(la[k]), float(lb[k])) for k in la
            if k in lb and _is_num(la[k]) and _is_num(lb[k]) and _differs(la[k], lb[k])]


def _check_diff(cid: str, ca: dict | None, cb: dict | None, decides_a=False,
                decides_b=False) -> CheckDiff:
    ca, cb = ca or {}, cb or {}
    numbers = _extra_numbers(ca.get("extra"), cb.get("extra")) + moved_numbers(
        ca.get("evidence", ""), cb.get("evidence", "")) if ca and cb else []
    return CheckDiff(cid, ca.get("section") or cb.get("section", ""), ca.get("verdict"),
                     cb.get("verdict"), decides_a, decides_b, tuple(numbers),
                     ca.get("evidence", ""), cb.get("evidence", ""))


def _causes(claim: dict, assumptions: tuple[str, ...], checks_a: dict,
            changed: list[ParamDiff]) -> tuple[tuple[str, str], ...]:
    by_section: dict[str, list[str]] = {}
    for cid in claim.get("checks", []):
        sec = checks_a.get(cid, {}).get("section", "")
        by_section.setdefault(sec, []).append(cid)
    out = []
    for p in changed:
        psec = p.key.split(".", 1)[0]
        if p.key in assumptions:
            out.append((p.key, "assumed by the claim (claims register)"))
            continue
        readers = [sec for sec in by_section if psec in CHECK_READS.get(sec, _ALL)]
        if readers:
            out.append((p.key, "read by its " + ", ".join(
                f"{sec} check{'s' if len(by_section[sec]) > 1 else ''} "
                f"({', '.join(by_section[sec])})" for sec in readers) + " (approximate)"))
    return tuple(out)


def compare_summaries(a: dict, b: dict, *, label_a: str = "A", label_b: str = "B",
                      register=None) -> Comparison:
    """Compare summary.json ``a`` with ``b`` (both as loaded dicts).

    Parameters
    ----------
    a, b : dict
        Two summary.json documents (``parameters``, ``checks``, ``claims``).
    label_a, label_b : str
        How the two sets are named in the output (e.g. their parameter files).
    register : hsea_analysis.ledger.register.Register, optional
        For the claims' ``assumptions``; default the shipped register.  A claim absent from
        it has none.

    Returns
    -------
    Comparison
    """
    if register is None:
        from ..ledger.register import load_register

        register = load_register()
    assumed = {c.id: c.assumptions for c in register.claims}
    changed = parameter_diffs(a.get("parameters", {}), b.get("parameters", {}))
    checks_a = {c["id"]: c for c in a.get("checks", [])}
    checks_b = {c["id"]: c for c in b.get("checks", [])}
    claims_b = {c["id"]: c for c in b.get("claims", [])}
    flipped, held = [], []
    for ca in a.get("claims", []):
        cb = claims_b.get(ca["id"])
        if cb is None:
            continue
        dec_a, dec_b = set(ca.get("decided_by", [])), set(cb.get("decided_by", []))
        primary = list(ca.get("checks", []))
        ids = [c for c in primary if c in dec_a | dec_b or
               (checks_a.get(c, {}).get("verdict") != checks_b.get(c, {}).get("verdict"))]
        diffs = tuple(_check_diff(c, checks_a.get(c), checks_b.get(c), c in dec_a, c in dec_b)
                      for c in ids)
        entry = ClaimDiff(ca["id"], ca.get("where", ""), ca.get("quote", ""), ca["verdict"],
                          cb["verdict"], ca.get("reason", ""), cb.get("reason", ""),
                          _causes(ca, assumed.get(ca["id"], ()), checks_a, changed), diffs)
        if ca["verdict"] != cb["verdict"]:
            flipped.append(entry)
        elif any(d.numbers for d in diffs):
            held.append(entry)
    checks_changed = tuple(
        _check_diff(cid, checks_a[cid], checks_b[cid]) for cid in checks_a
        if cid in checks_b and checks_a[cid].get("verdict") != checks_b[cid].get("verdict"))
    only_in = {k: sorted(v) for k, v in (
        ("claims_a", {c["id"] for c in a.get("claims", [])} - set(claims_b)),
        ("claims_b", set(claims_b) - {c["id"] for c in a.get("claims", [])}),
        ("checks_a", set(checks_a) - set(checks_b)),
        ("checks_b", set(checks_b) - set(checks_a))) if v}
    return Comparison(label_a, label_b, tuple(changed), tuple(flipped), tuple(held),
                      checks_changed, len(a.get("claims", [])), len(checks_a), only_in)
