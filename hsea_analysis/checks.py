"""The ledger entry shared by every analysis: one claim of the paper and its computed verdict."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

__all__ = ["VERDICTS", "Check", "fmt", "num"]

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


def num(v) -> float | None:
    """``float(v)`` for the summary, ``None`` when ``v`` is ``None`` or not finite (JSON has no NaN)."""
    if v is None:
        return None
    x = float(v)
    return x if math.isfinite(x) else None
