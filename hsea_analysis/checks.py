"""The ledger entry shared by every analysis: one claim of the paper and its computed verdict."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

__all__ = ["VERDICTS", "Check"]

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
