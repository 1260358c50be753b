"""Strict, bounded reader of parameter values: a number, then a unit expression, to SI.

The number is read with a regular expression of our own (``1,5`` is an error, not 15)
and only the unit expression, after its characters and structure have been checked by
a small recursive-descent parser, reaches pint, one unit name at a time; nothing is
ever evaluated.  Radian is a base dimension ``[angle]`` of the registry used here, and
``Hz``, ``rev``, ``cycle`` (= ``turn``) are 2*pi rad (per second): a key whose unit has
rad needs an angle in the value (``"2 cm^3"`` for m^3/rad is an error) and a key
without rad rejects one.
"""

from __future__ import annotations

import math
import re
from functools import lru_cache
from importlib import resources
from numbers import Real
from typing import Any

__all__ = [
    "MAX_DEPTH",
    "MAX_EXPONENT",
    "MAX_TEXT",
    "ParameterError",
    "angle_registry",
    "describe_unit",
    "parse_unit",
    "to_si",
]

MAX_TEXT = 200
"""Longest value string accepted, in characters."""
MAX_EXPONENT = 12
"""Largest |power| written after ``^`` or ``**`` in a unit, and of any resulting dimension."""
MAX_DEPTH = 4
"""Deepest parenthesis nesting accepted in a unit expression."""


class ParameterError(ValueError):
    """A parameter file or value is malformed; the message says where and why."""


_NUMBER = re.compile(
    r"[+-]?(?:(?:\d{1,40}(?:\.\d{0,40})?|\.\d{1,40})(?:[eE][+-]?\d{1,4})?"
    r"|inf(?:inity)?|nan)(?![\d.])", re.IGNORECASE)
_TOKEN = re.compile(r"\s*(?:(?P<name>[A-Za-z_\u00b5\u03bc]+)|(?P<int>\d+)|(?P<op>\*\*|[*/^()-]))")
_ALLOWED = re.compile(r"[A-Za-z0-9_\u00b5\u03bc *^/()\-.]*")


@lru_cache(maxsize=1)
def angle_registry():
    """pint registry of the package's definitions with radian as the base unit ``[angle]``.

    ``hertz`` is redefined as ``turn / second`` (one cycle per second) and ``rev`` is an
    alias of ``revolution`` (= ``turn`` = ``cycle`` = 2*pi rad).
    """
    import pint

    pkg = resources.files("pint")
    text = pkg.joinpath("default_en.txt").read_text(encoding="utf-8")
    consts = pkg.joinpath("constants_en.txt").read_text(encoding="utf-8")
    edits = {"\nradian = [] = rad\n": "\nradian = [angle] = rad\n",
             "\nhertz = 1 / second = Hz\n": "\nhertz = turn / second = Hz\n",
             "\n@import constants_en.txt\n": "\n" + consts + "\n"}
    for old, new in edits.items():
        if text.count(old) != 1:  # pragma: no cover - guards a pint upgrade
            raise RuntimeError(f"pint's default_en.txt no longer contains {old.strip()!r}")
        text = text.replace(old, new)
    ureg = pint.UnitRegistry(None, autoconvert_offset_to_baseunit=True, cache_folder=None)
    ureg.load_definitions(text.splitlines())
    ureg.define("rev = revolution")
    return ureg


def describe_unit(unit: str) -> str:
    """A field's SI unit in words, e.g. ``'a stiffness (N/m)'``."""
    names = {
        "kg": "a mass (kg)", "N*s/m": "a damping (N*s/m)", "m^2": "an area (m^2)",
        "m^3": "a volume (m^3)", "m^5/(N*s)": "a leakage coefficient (m^5/(N*s))",
        "m^3/rad": "a displacement per radian (m^3/rad)", "m": "a length (m)",
        "Pa": "a pressure (Pa)", "N/m": "a stiffness (N/m)", "1/s": "a rate (1/s)",
        "N^2/s": "N^2/s", "s": "a time (s)", "N": "a force (N)", "": "a pure number",
        "rad/s": "an angular frequency (rad/s)",
    }
    return names.get(unit, unit)


class _UnitSyntax(Exception):
    """Internal: the unit expression is malformed (the message says how)."""


class _Parser:
    """Recursive descent over ``expr := term (('*' | '/' | ' ') term)*``,
    ``term := atom (('^' | '**') ['-'] INT)?``, ``atom := NAME | '1' | '(' expr ')'``."""

    def __init__(self, text: str):
        self.toks: list[tuple[str, str]] = []
        pos = 0
        while pos < len(text):
            m = _TOKEN.match(text, pos)
            if m is None or m.end() == pos:
                if text[pos:].strip() == "":
                    break
                raise _UnitSyntax(f"unexpected {text[pos:].strip()[:12]!r}")
            kind = m.lastgroup
            self.toks.append((kind, m.group(kind)))
            pos = m.end()
        self.i = 0
        self.ureg = angle_registry()

    def peek(self) -> tuple[str, str] | None:
        return self.toks[self.i] if self.i < len(self.toks) else None

    def take(self) -> tuple[str, str]:
        tok = self.peek()
        if tok is None:
            raise _UnitSyntax("the unit ends too early")
        self.i += 1
        return tok

    def parse(self):
        if not self.toks:
            return self.ureg.dimensionless
        u = self.expr(0)
        if self.peek() is not None:
            raise _UnitSyntax(f"unexpected {self.peek()[1]!r}")
        return u

    def expr(self, depth: int):
        u = self.term(depth)
        while (tok := self.peek()) is not None and tok != ("op", ")"):
            if tok == ("op", "*"):
                self.take()
                u = u * self.term(depth)
            elif tok == ("op", "/"):
                self.take()
                u = u / self.term(depth)
            elif tok[0] == "name" or tok == ("op", "("):
                u = u * self.term(depth)  # "N m" is N*m
            else:
                raise _UnitSyntax(f"unexpected {tok[1]!r}")
        return u

    def term(self, depth: int):
        u = self.atom(depth)
        if self.peek() in (("op", "^"), ("op", "**")):
            self.take()
            sign = -1 if self.peek() == ("op", "-") else 1
            if sign < 0:
                self.take()
            kind, text = self.take()
            if kind != "int" or len(text) > 2 or int(text) > MAX_EXPONENT:
                raise _UnitSyntax(f"a power must be a whole number of at most {MAX_EXPONENT}")
            u = u ** (sign * int(text))
        return u

    def atom(self, depth: int):
        kind, text = self.take()
        if kind == "name":
            try:
                return self.ureg.parse_units(text)
            except Exception as exc:  # pint raises UndefinedUnitError and friends
                raise _UnitSyntax(f"unknown unit {text!r}") from exc
        if kind == "int" and text == "1":
            return self.ureg.dimensionless
        if (kind, text) == ("op", "("):
            if depth + 1 > MAX_DEPTH:
                raise _UnitSyntax(f"parentheses nested deeper than {MAX_DEPTH}")
            u = self.expr(depth + 1)
            if self.take() != ("op", ")"):  # pragma: no cover - expr stops only at ')'
                raise _UnitSyntax("unbalanced parentheses")
            return u
        if (kind, text) == ("op", ")"):
            raise _UnitSyntax("unbalanced parentheses: ')' without '('")
        raise _UnitSyntax(f"unexpected {text!r} where a unit name was expected")


def parse_unit(text: str):
    """pint ``Unit`` of a unit expression (``"N/mm"``, ``"m^5/(N*s)"``, ``""``).

    Raises
    ------
    ParameterError
        With the reason, if the text is not a unit expression this parser accepts.
    """
    try:
        return _parse_unit(text)
    except _UnitSyntax as exc:
        raise ParameterError(f"cannot read the unit {text!r}: {exc}") from None


@lru_cache(maxsize=512)
def _parse_unit(text: str):
    if len(text) > MAX_TEXT:
        raise _UnitSyntax(f"longer than {MAX_TEXT} characters")
    if not _ALLOWED.fullmatch(text):
        bad = next(c for c in text if not _ALLOWED.fullmatch(c))
        hint = " (write the decimal separator as '.')" if bad == "," else ""
        raise _UnitSyntax(f"character {bad!r} is not allowed in a unit{hint}")
    if text.count("(") != text.count(")"):
        raise _UnitSyntax("unbalanced parentheses")
    u = _Parser(text).parse()
    if any(abs(e) > MAX_EXPONENT for e in dict(u.dimensionality).values()):
        raise _UnitSyntax(f"a dimension's power exceeds {MAX_EXPONENT}")
    return u


def _split(text: str) -> tuple[float, str]:
    """(number, unit text) of ``"1.5e3 N/mm"``; raises _UnitSyntax."""
    m = _NUMBER.match(text)
    if m is None:
        raise _UnitSyntax("a value must start with a number, e.g. '10 N/mm'")
    return float(m.group(0)), text[m.end():].strip()


def _has_angle(dim) -> bool:
    return "[angle]" in dict(dim)


def to_si(raw: Any, unit: str, where: str) -> float:
    """Convert a TOML value (number or ``"value unit"`` string) to SI for ``unit``.

    Parameters
    ----------
    raw : int, float or str
        A bare number is taken as SI; a string is a number followed by a unit.
    unit : str
        The field's SI unit (``"N/m"``, ``"m^3/rad"``, ``""`` for a pure number).
    where : str
        Prefix of error messages, e.g. ``"mine.toml: plant.K_s"``.

    Returns
    -------
    float
        The value in ``unit``; finite.

    Raises
    ------
    ParameterError
        For anything else: a boolean, text the parser does not consume entirely, a
        wrong dimension (angles included), a non-finite value, an integer too large.

    Examples
    --------
    >>> to_si("10 N/mm", "N/m", "K_s")
    10000.0
    >>> to_si(7e8, "Pa", "beta_e")
    700000000.0
    >>> round(to_si("1 Hz", "rad/s", "omega"), 6)
    6.283185
    """
    want = describe_unit(unit)
    if isinstance(raw, bool) or type(raw).__name__ == "bool_":
        raise ParameterError(f"{where} expects {want}; got the boolean {raw!r}")
    if isinstance(raw, Real):
        try:
            value = float(raw)
        except (OverflowError, ValueError):
            raise ParameterError(f"{where} expects {want}; the number {_short(raw)} is too "
                                 "large for a float") from None
    elif isinstance(raw, str):
        value = _string_to_si(raw, unit, where, want)
    else:
        raise ParameterError(
            f"{where} expects {want} as a number or a string like '1 {unit}'; "
            f"got {type(raw).__name__} {_short(raw)}")
    if not math.isfinite(value):
        raise ParameterError(f"{where} must be finite; got {_short(raw)}")
    return value


def _short(raw: Any) -> str:
    try:
        text = repr(raw)
    except ValueError:  # an int over the interpreter's digit limit
        return f"<an integer of more than {4300} digits>"
    return text if len(text) <= 60 else text[:40] + f"... ({len(text)} characters)"


def _string_to_si(raw: str, unit: str, where: str, want: str) -> float:
    import pint

    ureg = angle_registry()
    text = raw.strip()
    if len(raw) > MAX_TEXT:
        raise ParameterError(f"{where} expects {want}; the text {_short(raw)} is longer than "
                             f"{MAX_TEXT} characters")
    try:
        number, unit_text = _split(text)
        u = _parse_unit(unit_text)
    except _UnitSyntax as exc:
        raise ParameterError(
            f"{where} expects {want} such as '1.0 {unit or '1'}'; could not read {raw!r}: "
            f"{exc}") from None
    target = _parse_unit(unit)
    if not math.isfinite(number):
        return number
    try:
        factor = float(ureg.Quantity(1.0, u).to(target).magnitude)
    except pint.errors.DimensionalityError:
        got = u.dimensionality
        found = "a pure number" if got == ureg.dimensionless.dimensionality else str(got)
        hint = ""
        if _has_angle(target.dimensionality) and not _has_angle(got):
            hint = " (the unit lacks the angle: write e.g. 'cm^3/rev' or 'rad/s')"
        elif _has_angle(got) and not _has_angle(target.dimensionality):
            hint = (" (rad, rev, cycle, deg and Hz carry an angle; this key's unit has none)")
        raise ParameterError(f"{where} expects {want}; got {raw!r}, which is {found}{hint}"
                             ) from None
    if not (math.isfinite(factor) and factor != 0.0):
        raise ParameterError(f"{where}: the unit of {raw!r} overflows a float")
    return float(ureg.Quantity(number, u).to(target).magnitude)
