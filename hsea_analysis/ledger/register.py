"""The claims register: every claim of the paper as validated data, read from ``claims.toml``.

Checks that test the toolkit itself are listed apart (``toolkit_validation``).  The module sits at
the bottom of the ledger (standard library and :mod:`hsea_analysis.params` only) and knows nothing
of the checks: :meth:`Register.coverage_of` compares it with a summary's check ids, and
:mod:`hsea_analysis.ledger.verdicts` turns a claim's checks into its one verdict.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass, fields
from functools import lru_cache
from importlib import resources
from pathlib import Path

from ..params import SECTIONS, ParameterError
from ..params.model import suggest

__all__ = ["KINDS", "READINGS", "REGISTER_PATH", "Claim", "Register", "ToolkitCheck",
           "load_register", "parse_register"]

REGISTER_PATH = "hsea_analysis/ledger/claims.toml"
"""Label of the shipped register in messages."""

KINDS = ("derivation", "stability", "performance", "comparison", "identification")
"""The kinds a claim can be of (issue 12)."""

READINGS = {
    "reading.force_error": "the error the figures show: E = F_r - F_s (25) or F_r - F_e",
    "reading.stiffness_change": "'changes from 1.0e4 to 1.2e4 in 5 s': a step at 5 s or a change over 5 s",
}
"""Ambiguous readings a claim may depend on that have no parameter key (yet)."""

_ID = re.compile(r"[a-z0-9]+(?:-[a-z0-9]+)*")
_EQUATION = re.compile(r"\((\d+)\)")


@dataclass(frozen=True)
class Claim:
    """One claim of the paper.

    Attributes
    ----------
    id : str
        Stable kebab-case identifier, e.g. ``"eq3-alpha"``.
    quote : str
        The paper's own words, verbatim up to whitespace.
    where : str
        Where it stands: ``"eq. (3)"``, ``"Proposition 1"``, ``"Fig. 7"``, ``"section 4.3"``.
    kind : str
        One of :data:`KINDS`.
    judged_on : str
        The model on which the claim's one verdict is decided.
    checks : tuple of str
        Ids of the checks (summary.json ``checks``) on that model: the primary evidence, which
        decides the verdict (:func:`hsea_analysis.ledger.verdicts.claim_verdict`).
    assumptions : tuple of str
        Keys ``"section.key"`` (or :data:`READINGS`) that the evidence's computations read and
        the paper leaves unstated or ambiguous.
    untestable : str or None
        Why no check can exist (then ``checks`` is empty).
    todo : str or None
        The check that is still needed (the evidence is missing or partial).
    supporting : tuple of str
        Ids of checks shown with the claim that do not decide it (results on a simplification,
        e.g. the ideal loop or continuous control, or points of an envelope).
    split : str or None
        Why the checks are divided so, where it is not obvious.
    """

    id: str
    quote: str
    where: str
    kind: str
    judged_on: str
    checks: tuple[str, ...]
    assumptions: tuple[str, ...]
    untestable: str | None = None
    todo: str | None = None
    supporting: tuple[str, ...] = ()
    split: str | None = None

    @property
    def equations(self) -> tuple[int, ...]:
        """Numbers of the equations named in :attr:`where`, e.g. ``(16, 17)``."""
        return tuple(int(n) for n in _EQUATION.findall(self.where))


@dataclass(frozen=True)
class ToolkitCheck:
    """A check (its summary.json id) that tests the toolkit or the parameter file, not the
    paper, and the reason why it is not evidence about the paper."""

    id: str
    reason: str


@dataclass(frozen=True)
class Register:
    """The validated register: the paper's claims and the toolkit-validation checks."""

    claims: tuple[Claim, ...]
    toolkit_validation: tuple[ToolkitCheck, ...]

    def claim(self, claim_id: str) -> Claim:
        """The claim with id ``claim_id``; ``KeyError`` naming close ids otherwise."""
        for c in self.claims:
            if c.id == claim_id:
                return c
        raise KeyError(f"no claim {claim_id!r} in the register"
                       f"{suggest(claim_id, [c.id for c in self.claims])}")

    def claims_of_check(self, check_id: str) -> tuple[Claim, ...]:
        """The claims for which check ``check_id`` is evidence (primary or supporting)."""
        return tuple(c for c in self.claims if check_id in c.checks + c.supporting)

    def counts(self) -> dict[str, int]:
        """Counts of ``claims``, ``with_checks``, ``untestable``, ``todo``, ``toolkit_validation``."""
        return {"claims": len(self.claims),
                "with_checks": sum(bool(c.checks) for c in self.claims),
                "untestable": sum(c.untestable is not None for c in self.claims),
                "todo": sum(c.todo is not None for c in self.claims),
                "toolkit_validation": len(self.toolkit_validation)}

    def coverage_of(self, check_ids) -> tuple[list[str], list[str]]:
        """Compare with the ids of a summary's checks (iterable of str).

        Returns ``(unknown, unattached)``: ids the register names that are not checks, and check
        ids attached to no claim and not in toolkit_validation (both sorted lists).
        """
        ids = set(check_ids)
        named = {k for c in self.claims for k in c.checks + c.supporting} | \
            {t.id for t in self.toolkit_validation}
        return sorted(named - ids), sorted(ids - named)


def _text(entry: dict, name: str, where: str, label: str, required: bool = True) -> str | None:
    value = entry.get(name)
    if value is None and not required:
        return None
    if not isinstance(value, str) or not value.strip():
        found = "nothing" if value is None else repr(value)
        raise ParameterError(f"{label}: {where}: field {name!r} must be a non-empty string; "
                             f"found {found}")
    return value


def _strings(entry: dict, name: str, where: str, label: str) -> tuple[str, ...]:
    value = entry.get(name)
    if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
        found = "nothing" if value is None else repr(value)
        raise ParameterError(f"{label}: {where}: field {name!r} must be a list of non-empty "
                             f"strings (may be empty: []); found {found}")
    dup = sorted({v for v in value if value.count(v) > 1})
    if dup:
        raise ParameterError(f"{label}: {where}: field {name!r} lists {dup} more than once")
    return tuple(value)


def _check_assumption(key: str, where: str, label: str) -> None:
    if key in READINGS:
        return
    section, _, name = key.partition(".")
    if section not in SECTIONS:
        raise ParameterError(f"{label}: {where}: assumption {key!r} must be 'section.key' of a "
                             f"parameter or one of {sorted(READINGS)}; unknown section "
                             f"{section!r}{suggest(section, SECTIONS)}")
    known = [f.name for f in fields(SECTIONS[section])]
    if name not in known:
        raise ParameterError(f"{label}: {where}: assumption {key!r}: no key {name!r} in "
                             f"[{section}]{suggest(name, known)}")


def _table(entry, table: str, index: int, cls, label: str) -> tuple[dict, str]:
    """Check ``entry`` is a table with known fields and an id; return it and its name."""
    if not isinstance(entry, dict):
        raise ParameterError(f"{label}: {table} #{index + 1} must be a table ([[{table}]]); "
                             f"found {entry!r}")
    where = f"{table} {_text(entry, 'id', f'{table} #{index + 1}', label)!r}"
    allowed = sorted(f.name for f in fields(cls))
    extra = sorted(set(entry) - set(allowed))
    if extra:
        raise ParameterError(f"{label}: {where}: unknown field(s) {extra}; expected {allowed}")
    return entry, where


def _claim(raw, index: int, label: str) -> Claim:
    entry, where = _table(raw, "claim", index, Claim, label)
    if not _ID.fullmatch(entry["id"]):
        raise ParameterError(f"{label}: {where}: field 'id' must be kebab-case (lower-case "
                             f"letters and digits joined by '-'); found {entry['id']!r}")
    kind = _text(entry, "kind", where, label)
    if kind not in KINDS:
        raise ParameterError(f"{label}: {where}: field 'kind' must be one of {list(KINDS)}; "
                             f"found {kind!r}")
    claim = Claim(
        id=entry["id"], quote=_text(entry, "quote", where, label),
        where=_text(entry, "where", where, label), kind=kind,
        judged_on=_text(entry, "judged_on", where, label),
        checks=_strings(entry, "checks", where, label),
        assumptions=_strings(entry, "assumptions", where, label),
        untestable=_text(entry, "untestable", where, label, required=False),
        todo=_text(entry, "todo", where, label, required=False),
        supporting=_strings(entry, "supporting", where, label) if "supporting" in entry else (),
        split=_text(entry, "split", where, label, required=False))
    for key in claim.assumptions:
        _check_assumption(key, where, label)
    if claim.supporting and not claim.checks:
        raise ParameterError(f"{label}: {where}: lists 'supporting' checks "
                             f"{list(claim.supporting)} but no primary 'checks'; the verdict is "
                             "decided by the primary checks, so give at least one")
    if not (claim.checks or claim.untestable or claim.todo):
        raise ParameterError(f"{label}: {where}: has no evidence; give 'checks' (ids of the "
                             "checks that test it), or 'untestable' (why none can) or 'todo' "
                             "(the check needed)")
    if (claim.checks or claim.supporting) and claim.untestable:
        raise ParameterError(f"{label}: {where}: is 'untestable' yet lists checks "
                             f"{list(claim.checks + claim.supporting)}; keep one")
    both = sorted(set(claim.checks) & set(claim.supporting))
    if both:
        raise ParameterError(f"{label}: {where}: check(s) {both} are in both 'checks' "
                             "(primary) and 'supporting'; keep each in one")
    return claim


def parse_register(text: str, label: str) -> Register:
    """Parse and validate a register from TOML text.

    Parameters
    ----------
    text : str
        TOML with ``[[claim]]`` and ``[[toolkit_validation]]`` tables.
    label : str
        The file's name for messages.

    Returns
    -------
    Register

    Raises
    ------
    ParameterError
        Invalid TOML, unknown key, missing or mistyped field, unknown kind or assumption key,
        duplicate id, claim without evidence, or a check both evidence and toolkit validation;
        the message names the file, the claim id and the field.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{label}: not valid TOML: {exc}") from None
    extra = sorted(set(data) - {"claim", "toolkit_validation"})
    if extra:
        raise ParameterError(f"{label}: unknown top-level key(s) {extra}; expected [[claim]] "
                             "and [[toolkit_validation]] tables")
    raw_claims, raw_tools = data.get("claim", []), data.get("toolkit_validation", [])
    for name, raw in (("claim", raw_claims), ("toolkit_validation", raw_tools)):
        if not isinstance(raw, list):
            raise ParameterError(f"{label}: {name!r} must be an array of tables ([[{name}]]); "
                                 f"found {type(raw).__name__}")
    if not raw_claims:
        raise ParameterError(f"{label}: no [[claim]] tables; a register lists at least one claim")
    claims = tuple(_claim(e, i, label) for i, e in enumerate(raw_claims))
    tools = []
    for i, raw in enumerate(raw_tools):
        entry, where = _table(raw, "toolkit_validation", i, ToolkitCheck, label)
        tools.append(ToolkitCheck(entry["id"], _text(entry, "reason", where, label)))
    tools = tuple(tools)
    for name, ids in (("claim", [c.id for c in claims]),
                      ("toolkit_validation", [t.id for t in tools])):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        if dup:
            raise ParameterError(f"{label}: {name} id(s) {dup} appear more than once; ids must "
                                 "be unique")
    both = sorted({k for c in claims for k in c.checks + c.supporting} & {t.id for t in tools})
    if both:
        raise ParameterError(f"{label}: check(s) {both} are listed in toolkit_validation and "
                             "as evidence of a claim ("
                             + ", ".join(c.id for c in claims
                                         if set(c.checks + c.supporting) & set(both))
                             + "); a toolkit check is not evidence about the paper")
    return Register(claims, tools)


@lru_cache(maxsize=8)
def _parsed(text: str, label: str) -> Register:
    """:func:`parse_register`, once per text in a process (a report loads the register four
    times, about 0.07 s of CPU each); a :class:`Register` is frozen, errors are not kept."""
    return parse_register(text, label)


def load_register(path: str | Path | None = None) -> Register:
    """Load and validate the claims register.

    Parameters
    ----------
    path : str or pathlib.Path, optional
        A register file; by default the ``claims.toml`` shipped with the package.

    Returns
    -------
    Register

    Raises
    ------
    ParameterError
        If the file is missing or unreadable, or does not validate (see :func:`parse_register`).

    Examples
    --------
    >>> reg = load_register()
    >>> reg.claim("eq3-alpha").where
    'eq. (3)'
    """
    if path is None:
        text = resources.files("hsea_analysis.ledger").joinpath("claims.toml").read_text(
            encoding="utf-8")
        return _parsed(text, REGISTER_PATH)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ParameterError(f"{path}: claims register not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"{path}: cannot read the claims register: {exc}") from None
    return _parsed(text, str(path))
