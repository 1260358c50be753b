"""The ``[uncertainty]`` section: a distribution per parameter for the uncertainty study (issue 15).

A parameter file may hold, for any parameter ``section.name``, one entry (TOML dotted keys
under ``[uncertainty]``, e.g. ``plant.beta_e = { from = "envelope" }``):

* ``from = "envelope"``: the range the entry's own envelope declares (``range``, ``scale``
  and ``range_reason`` next to its value, :mod:`.envelope`), ``loguniform`` on a log scale,
  ``uniform`` on a linear one.  A parameter that declares a range must use it: its range is
  written in one place only;
* ``distribution = "uniform"`` or ``"loguniform"`` with ``range = [lo, hi]``;
* ``distribution = "normal"`` with ``sd`` (a value with the parameter's unit, or ``"5 %"`` of
  the mean), optional ``mean`` (default: the chosen value) and the bounds ``range = [lo, hi]``
  it is truncated to;
* ``distribution = "relative"`` with ``plusminus = "5 %"``: uniform on value (1 -+ 5 %).

Every entry but ``from = "envelope"`` needs a ``reason``.  A file that has an ``[uncertainty]``
section replaces its base's whole section (the set of uncertain parameters is one choice);
without one it inherits the base's.  Values and ends are read with the
parameter's unit by the strict parser (:func:`~.model.read_value`); mistakes raise
:class:`ParameterError` naming the file and the key.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from .envelope import in_range, read_range
from .model import SECTIONS, read_value, suggest
from .quantity import ParameterError

__all__ = ["DISTRIBUTIONS", "UNCERTAINTY_FIELDS", "Uncertain", "parse_uncertainty"]

DISTRIBUTIONS = ("uniform", "loguniform", "normal", "relative")
"""Distributions an ``[uncertainty]`` entry may name (besides ``from = "envelope"``)."""
UNCERTAINTY_FIELDS = ("from", "distribution", "range", "mean", "sd", "plusminus", "reason")
"""Fields of an ``[uncertainty]`` entry."""
_PERCENT = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*%\s*$")


@dataclass(frozen=True)
class Uncertain:
    """One uncertain parameter: its law, support and why.

    Attributes
    ----------
    key : str
        ``"section.name"``.
    unit : str
        SI unit of the values.
    distribution : str
        As declared: ``"envelope"``, ``"uniform"``, ``"loguniform"``, ``"normal"``,
        ``"relative"``.
    law : str
        What is sampled: ``"uniform"``, ``"loguniform"`` or ``"normal"`` (truncated).
    lo, hi : float
        Support (SI), ``lo < hi``.
    mean, sd : float or None
        Of the normal law before truncation; None otherwise.
    reason : str
        Why this distribution (for ``envelope``: the envelope's ``range_reason``).
    declared_in : str
        The file that wrote the entry.
    """

    key: str
    unit: str
    distribution: str
    law: str
    lo: float
    hi: float
    mean: float | None
    sd: float | None
    reason: str
    declared_in: str

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Values at quantiles ``u`` in [0, 1) (inverse-CDF transform of a uniform sample)."""
        u = np.asarray(u, dtype=float)
        if self.law == "uniform":
            v = self.lo + (self.hi - self.lo) * u
        elif self.law == "loguniform":
            a, b = math.log(self.lo), math.log(self.hi)
            v = np.exp(a + (b - a) * u)
        else:
            from scipy.stats import truncnorm

            a, b = (self.lo - self.mean) / self.sd, (self.hi - self.mean) / self.sd
            v = truncnorm.ppf(u, a, b, loc=self.mean, scale=self.sd)
        return np.clip(v, self.lo, self.hi)  # exp(log lo) can round below lo

    def as_dict(self) -> dict:
        """Plain record for summary.json and the report."""
        return {"parameter": self.key, "unit": self.unit, "distribution": self.distribution,
                "law": self.law, "range": [self.lo, self.hi], "mean": self.mean,
                "sd": self.sd, "reason": self.reason}


def _percent(raw: Any, where: str, path: str) -> float:
    m = _PERCENT.match(raw) if isinstance(raw, str) else None
    if m is None:
        raise ParameterError(f"{path}: '{where}' must be a percentage such as \"5 %\"; "
                             f"got {raw!r}")
    p = float(m.group(1)) / 100.0
    if not 0.0 < p < 1.0:
        raise ParameterError(f"{path}: '{where}' must lie strictly between 0 % and 100 %; "
                             f"got {raw!r}")
    return p


def _bounds(entry: dict, f, where: str, path: str) -> tuple[float, float]:
    if entry.get("range") is None:
        raise ParameterError(f"{path}: '{where}' needs range = [lo, hi] (values with the "
                             f"unit of {where.removeprefix('uncertainty.')})")
    return read_range(entry["range"], f, where, path)


def _entry(entry: Any, f, key: str, path: str, value: float, envelope) -> Uncertain:
    where = f"uncertainty.{key}"
    unit = f.metadata["unit"]
    if not isinstance(entry, dict):
        raise ParameterError(f"{path}: '{where}' must be a table such as "
                             f"{{ from = \"envelope\" }} or {{ distribution = \"uniform\", "
                             f"range = [lo, hi], reason = \"...\" }}; got {entry!r}")
    extra = set(entry) - set(UNCERTAINTY_FIELDS)
    if extra:
        bad = min(extra)
        raise ParameterError(f"{path}: unknown field '{where}.{bad}'"
                             f"{suggest(bad, UNCERTAINTY_FIELDS)}")
    if f.metadata.get("kind") in ("choice", "sign", "int"):
        raise ParameterError(f"{path}: '{where}': {key} is a {f.metadata['kind']} key; the "
                             "study samples continuous parameters only")
    reason = entry.get("reason")
    if reason is not None and (not isinstance(reason, str) or not reason.strip()):
        raise ParameterError(f"{path}: '{where}.reason' must be non-empty text; got {reason!r}")
    src, dist = entry.get("from"), entry.get("distribution")
    has_range = envelope is not None and envelope.range is not None
    if src is not None:
        if src != "envelope" or dist is not None or set(entry) - {"from", "reason"}:
            raise ParameterError(f"{path}: '{where}.from' must be \"envelope\", alone (with an "
                                 f"optional reason); got {entry!r}")
        if not has_range:
            what = ("declares readings, which are not sampled" if envelope is not None
                    else "declares no envelope range")
            raise ParameterError(f"{path}: '{where}.from' = \"envelope\", but {key} {what}; "
                                 "give a distribution instead")
        law = "loguniform" if envelope.scale == "log" else "uniform"
        lo, hi = envelope.range
        why = envelope.range_reason + (f"; {reason}" if reason else "")
        return Uncertain(key, unit, "envelope", law, lo, hi, None, None, why, path)
    if has_range:
        raise ParameterError(f"{path}: '{where}': {key} declares its range next to its value "
                             f"({envelope.range[0]:g} to {envelope.range[1]:g} {unit}); write "
                             f"{where} = {{ from = \"envelope\" }} so that the range is written "
                             "in one place")
    if dist not in DISTRIBUTIONS:
        raise ParameterError(f"{path}: '{where}.distribution' must be one of "
                             f"{', '.join(DISTRIBUTIONS)} (or write from = \"envelope\"); "
                             f"got {dist!r}")
    if reason is None:
        raise ParameterError(f"{path}: '{where}' needs a reason: why this distribution")
    allowed = {"uniform": {"range"}, "loguniform": {"range"},
               "normal": {"range", "mean", "sd"}, "relative": {"plusminus"}}[dist]
    extra = set(entry) - allowed - {"distribution", "reason"}
    if extra:
        raise ParameterError(f"{path}: '{where}.{min(extra)}' does not apply to distribution "
                             f"{dist!r} (it takes {', '.join(sorted(allowed))})")
    if dist == "relative":
        if "plusminus" not in entry:
            raise ParameterError(f"{path}: '{where}' needs plusminus = \"5 %\"")
        p = _percent(entry["plusminus"], f"{where}.plusminus", path)
        lo, hi = sorted((value * (1 - p), value * (1 + p)))
        if not lo < hi:
            raise ParameterError(f"{path}: '{where}' is empty: +-{100 * p:g} % of {value:g} "
                                 f"{unit}".rstrip())
        for end, name in ((lo, "lower"), (hi, "upper")):
            read_value(end, f, f"{where} ({name} end {end:g})", path)
        return Uncertain(key, unit, dist, "uniform", lo, hi, None, None, reason, path)
    lo, hi = _bounds(entry, f, where, path)
    if not in_range(value, lo, hi):  # as an envelope's range must hold its value
        raise ParameterError(f"{path}: '{where}': the range [{lo:g}, {hi:g}] {unit} does not "
                             f"include {key}'s value {value:g} {unit}; the study's range must "
                             "hold the chosen design: widen the range or change the value"
                             .replace("  ", " "))
    if dist == "loguniform" and not lo > 0:
        raise ParameterError(f"{path}: '{where}': a loguniform range must lie above zero; got "
                             f"[{lo:g}, {hi:g}] {unit}".rstrip())
    if dist != "normal":
        return Uncertain(key, unit, dist, dist, lo, hi, None, None, reason, path)
    mean = value if "mean" not in entry else read_value(entry["mean"], f, f"{where}.mean",
                                                        path)
    if not lo <= mean <= hi:
        raise ParameterError(f"{path}: '{where}.mean' = {mean:g} lies outside its bounds "
                             f"[{lo:g}, {hi:g}] {unit}".rstrip())
    if "sd" not in entry:
        raise ParameterError(f"{path}: '{where}' needs sd (a value in {unit or 'pure numbers'}"
                             " or a percentage of the mean such as \"5 %\")")
    raw = entry["sd"]
    if isinstance(raw, str) and "%" in raw:
        sd = _percent(raw, f"{where}.sd", path) * abs(mean)
    else:
        from .quantity import to_si

        sd = to_si(raw, unit, f"{path}: {where}.sd")
    if not sd > 0 or not math.isfinite(sd):
        raise ParameterError(f"{path}: '{where}.sd' must be positive; got {raw!r}")
    return Uncertain(key, unit, dist, "normal", lo, hi, mean, sd, reason, path)


#: how a problem of an entry judged at the study says where to fix it, by why it was deferred
_DEFERRED = {
    "inherited": "inherited; declare 'uncertainty.{key}' in this file",
    "set": "{key} was changed by --set: choose a value the entry admits, or write the entry "
           "for the new value in a parameter file",
}


def parse_uncertainty(items: dict[str, tuple[Any, str, str | None]], params, envelopes,
                      stale: set[str]) -> tuple[tuple[Uncertain, ...], tuple[str, ...]]:
    """Parse the merged ``[uncertainty]`` entries of a file and its bases.

    Parameters
    ----------
    items : dict
        ``{"section.name": (entry, path, deferred)}`` in the order written; ``deferred`` is
        ``"inherited"`` (from a base), ``"set"`` (its value changed by ``--set``) or None
        (the file's own entry, whose problems are raised at once).
    params : Params
        The file's parameters (chosen values).
    envelopes : tuple of Assumption
        The file's envelope declarations.
    stale : set of str
        Keys whose envelope no longer fits (or was dropped by setting the value again).

    Returns
    -------
    tuple of Uncertain
        The declarations, in order.
    tuple of str
        Problems of inherited entries (an ``envelope`` entry whose envelope this file dropped
        by setting the value): raised by :meth:`Params.uncertainties`, not at load.

    Raises
    ------
    ParameterError
        For an entry of the file itself: unknown section or key, a wrong unit, an empty
        range, an unknown distribution or field, a missing reason.
    """
    env = {a.key: a for a in envelopes}
    out, problems = [], []
    for key, (entry, path, deferred) in items.items():
        section, _, name = key.partition(".")
        if section not in SECTIONS:
            raise ParameterError(f"{path}: unknown section 'uncertainty.{section}'"
                                 f"{suggest(section, SECTIONS)}")
        known = {f.name: f for f in fields(SECTIONS[section])}
        if name not in known:
            raise ParameterError(f"{path}: unknown key 'uncertainty.{key}'"
                                 f"{suggest(name, known)}")
        envelope = env.get(key) if key not in stale else None
        try:
            out.append(_entry(entry, known[name], key, path, getattr(
                getattr(params, section), name), envelope))
        except ParameterError as exc:
            if not deferred:
                raise
            problems.append(f"{exc} ({_DEFERRED[deferred].format(key=key)})")
    return tuple(out), tuple(problems)
