"""The ledger entry shared by every analysis: one claim of the paper and its computed verdict."""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass, field

__all__ = ["VERDICTS", "Check", "fmt", "fmt_list", "num", "yes_no"]

VERDICTS = ("confirmed", "erratum", "gap", "not-reproduced", "untestable")


@dataclass(frozen=True)
class Check:
    """One claim of the paper with the verdict a computation gave.

    Attributes
    ----------
    id : str
        Stable identifier, e.g. ``"eq3-alpha"``.
    equations : tuple of int
        The paper's equation numbers this claim concerns.
    claim : str
        What the paper says.
    verdict : str
        One of :data:`VERDICTS`; never stored, always the outcome of a computation.
    printed : str
        The printed form, LaTeX ("" when the claim is prose).
    derived : str
        The toolkit's form, LaTeX.
    evidence : str
        The residual, failing dimension or metric that decided the verdict.
    consequence : str
        Whether the paper's conclusion survives.
    section : str
        Which analysis produced it: ``symbolic``, ``units``, ``frequency``, ``lmi``,
        ``simulation``.
    error : str
        Non-empty when the check could not be computed (the verdict is then meaningless
        and ``hsea-report check`` exits non-zero).
    """

    id: str
    equations: tuple[int, ...]
    claim: str
    verdict: str
    derived: str = ""
    evidence: str = ""
    consequence: str = ""
    printed: str = ""
    section: str = "symbolic"
    error: str = ""
    extra: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict must be one of {VERDICTS}; got {self.verdict!r}")
        object.__setattr__(self, "equations", tuple(int(e) for e in self.equations))

    def to_json(self) -> dict:
        d = asdict(self)
        d["equations"] = list(self.equations)
        return d


def fmt(v, spec: str = ".3g", unit: str = "", sep: str = " ", nonfinite: str | None = "n/a") -> str:
    """``v`` formatted with ``spec`` for the evidence texts, with ``unit`` after ``sep``.

    ``None`` gives ``"n/a"``; a non-finite ``v`` gives ``nonfinite`` (``None``: format it,
    e.g. ``"nan"``).

    Examples
    --------
    >>> fmt(1234.5678), fmt(0.5, ".4g", "N"), fmt(float("nan")), fmt(12.0, ".4g", " deg", sep="")
    ('1.23e+03', '0.5 N', 'n/a', '12 deg')
    """
    if v is None:
        return "n/a"
    if nonfinite is not None and not math.isfinite(v):
        return nonfinite
    s = format(v, spec)
    return s + sep + unit if unit else s


def yes_no(v) -> str:
    """A truth value for the evidence texts: ``"yes"`` or ``"no"`` (``"n/a"`` for ``None``)."""
    return "n/a" if v is None else ("yes" if v else "no")


def _real(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool) and type(v).__name__ != "bool_"


def _item(v, spec: str) -> str:
    if isinstance(v, bool) or type(v).__name__ == "bool_":
        return yes_no(v)
    if _real(v):
        return fmt(float(v), spec, nonfinite=None)
    if isinstance(v, (tuple, list)) and len(v) == 2 and all(_real(x) for x in v):
        return f"{_item(v[0], spec)} to {_item(v[1], spec)}"
    if isinstance(v, (tuple, list, dict)):
        return f"({fmt_list(v, spec)})"
    if isinstance(v, complex) and v.imag == 0:
        return fmt(v.real, spec, nonfinite=None)
    if isinstance(v, complex):
        return f"{fmt(v.real, spec, nonfinite=None)}{v.imag:+{spec}}j"
    return str(v)


def fmt_list(values, spec: str = ".4g", unit: str = "", empty: str = "none") -> str:
    """A sequence or mapping for the evidence texts, without Python's brackets and quotes.

    Numbers go through :func:`fmt` with ``spec``, a pair of numbers reads ``"a to b"`` (a
    range), a truth value ``yes``/``no``, anything else (symbols, expressions) ``str``;
    items are joined by ``", "`` and ``unit`` follows once; an empty one gives ``empty``.
    A mapping reads ``"k = v, ..."``, or ``"k: v; ..."`` when its values are sequences.

    Examples
    --------
    >>> fmt_list([-100.0, -2500.0, -350.0]), fmt_list([(1e-09, 1.3e-08)], ".3g", "m^3/rad")
    ('-100, -2500, -350', '1e-09 to 1.3e-08 m^3/rad')
    >>> fmt_list({"a1": 4050000.0, "ok": True}), fmt_list({"C2": [[1, 2]], "all": []}), fmt_list([])
    ('a1 = 4.05e+06, ok = yes', 'C2: 1 to 2; all: none', 'none')
    """
    if isinstance(values, dict):
        if any(isinstance(v, (tuple, list)) for v in values.values()):
            text = "; ".join(f"{k}: {fmt_list(v, spec, empty=empty)}" for k, v in values.items())
        else:
            text = ", ".join(f"{k} = {_item(v, spec)}" for k, v in values.items())
    else:
        text = ", ".join(_item(v, spec) for v in values)
    if not text:
        return empty
    return f"{text} {unit}" if unit else text


def num(v) -> float | None:
    """``float(v)`` for the summary, ``None`` when ``v`` is ``None`` or not finite (JSON has no NaN)."""
    if v is None:
        return None
    x = float(v)
    return x if math.isfinite(x) else None
