"""The designer's choices a repair may change, the distance that makes a repair "nearest", the TOML out.

A repair moves only keys of :data:`DESIGN_KEYS` (gains, robust term, impedance, adaptation
gains, the reference's excitation); plant, environment, disturbance and run are never
changed, so a claim "at 1 kHz" is repaired at 1 kHz.  Gains are searched in log space:
``x = ln(value)``, and the distance of a candidate from the user's design is the Euclidean
norm of the log ratios, ``d = sqrt(sum_k ln(new_k / old_k)^2)`` (a change by a factor 2 in
one gain is ``d = 0.693`` whatever the gain's unit).
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..params import ParameterError, Params

__all__ = ["DESIGN_KEYS", "OVERSHOOT", "DesignSpace", "log_distance", "repair_toml"]

DESIGN_KEYS = frozenset({
    "drc.k1", "drc.k2", "drc.k3", "drc.k3s2", "drc.eps3",
    "pid_position.kp", "pid_position.ki", "pid_position.kd",
    "pid_force.kp", "pid_force.ki", "pid_force.kd",
    "impedance.M_t", "impedance.B_t", "impedance.K_t",
    "adaptation.gain_K", "adaptation.gain_B",
    "reference.t_rise", "reference.t_start",
})
"""Keys a repair may change: the designer's choices, never the plant nor the claim's subject."""

OVERSHOOT = 0.1
"""A repair found on a claim's boundary is moved this fraction of its log distance further
along the same direction, so that it does not sit on the boundary (its margins to failure
say how far it then is)."""


def log_distance(old: dict, new: dict) -> float:
    """``sqrt(sum ln(new/old)^2)`` over the keys of ``new`` (the stated "nearest" distance).

    Examples
    --------
    >>> round(log_distance({"a": 1.0, "b": 3.0}, {"a": 2.0, "b": 3.0}), 6)
    0.693147
    """
    return math.sqrt(sum(math.log(abs(new[k]) / abs(old[k])) ** 2 for k in new))


def _field(params: Params, key: str):
    sec, name = key.split(".")
    return next(f for f in dataclasses.fields(getattr(params, sec)) if f.name == name)


@dataclass(frozen=True)
class DesignSpace:
    """Some design keys searched in log space around a parameter set.

    Attributes
    ----------
    params : Params
        The user's parameter set (the origin of the distance).
    keys : tuple of str
        ``section.name`` of the searched gains, each in :data:`DESIGN_KEYS`.
    span : float
        Search bounds ``x0 +- ln(span)`` (clipped to the field's plausible range).
    """

    params: Params
    keys: tuple
    span: float = 1e3

    def __post_init__(self):
        bad = [k for k in self.keys if k not in DESIGN_KEYS]
        if bad:
            raise ValueError(f"not a designer's choice: {bad}")

    def value(self, key: str) -> float:
        """The user's value of ``key`` (SI)."""
        sec, name = key.split(".")
        return float(getattr(getattr(self.params, sec), name))

    @property
    def x0(self) -> np.ndarray:
        """ln|value| of every key at the user's design."""
        return np.array([math.log(abs(self.value(k))) for k in self.keys])

    @property
    def bounds(self) -> list:
        """``(lo, hi)`` in log space: ``x0 +- ln(span)`` inside the field's plausible range."""
        out = []
        for k, x in zip(self.keys, self.x0):
            md = _field(self.params, k).metadata
            lo = max(x - math.log(self.span), math.log(max(md["lo"], 1e-300)))
            hi = min(x + math.log(self.span), math.log(md["hi"]))
            out.append((lo, hi))
        return out

    def values(self, x) -> dict:
        """``{key: e^x}`` (SI values; a gain keeps the sign it has, see :meth:`to_params`)."""
        return {k: float(math.exp(v)) for k, v in zip(self.keys, x)}

    def to_params(self, x, signs: dict | None = None) -> Params:
        """The user's set with the keys at ``e^x`` (times ``signs[key]`` when given).

        Raises
        ------
        ParameterError
            When a value falls outside its field's plausible range (from :meth:`Params.replace`).
        """
        vals = self.values(x)
        if signs:
            vals = {k: v * signs.get(k, 1.0) for k, v in vals.items()}
        return self.params.replace(**vals)

    def distance(self, x) -> float:
        """Log distance of ``x`` from the user's design (see :func:`log_distance`)."""
        return float(np.linalg.norm(np.asarray(x, float) - self.x0))


def _unit(params: Params, key: str) -> str:
    return _field(params, key).metadata["unit"]


def repair_toml(params: Params, changed: dict, why: str, out_file: Path) -> str:
    """Text of a parameter file that is the user's file with only ``changed`` keys set.

    Parameters
    ----------
    params : Params
        The user's set; its ``source_path`` becomes ``base`` (relative to ``out_file``'s
        folder), or ``"paper"`` for the shipped set.
    changed : dict
        ``{"section.name": (old, new)}`` in SI.
    why : str
        The repair's description, written into every ``source = "repair: ..."``.
    out_file : Path
        Where the text will be written (for the relative ``base``).

    Returns
    -------
    str
        TOML text; the values are written ``"<repr> <unit>"`` so that they load exactly.
    """
    from ..params.files import PAPER_PARAMS_PATH

    src = params.source_path
    if not src or src == PAPER_PARAMS_PATH:
        base = "paper"
    else:
        sp = Path(src)
        if not sp.exists():
            raise ParameterError(f"{src}: the repaired file's base must exist on disk")
        base = os.path.relpath(sp.resolve(), out_file.resolve().parent)
    lines = [f"# {why}", "# written by hsea-report repair: only the changed keys, the rest is the base",
             f"title = {_q('repaired: ' + params.title)}", f"base = {_q(base)}"]
    by_sec: dict = {}
    for key, (old, new) in sorted(changed.items()):
        by_sec.setdefault(key.split(".")[0], []).append((key.split(".")[1], old, new))
    for sec, rows in by_sec.items():
        lines.append(f"\n[{sec}]")
        for name, old, new in rows:
            unit = _unit(params, f"{sec}.{name}")
            val = _q(f"{float(new)!r} {unit}".strip()) if unit else repr(float(new))
            note = _q(f"repair: {why}; was {old:.6g}{' ' + unit if unit else ''}")
            lines.append(f"{name} = {{ value = {val}, source = {note} }}")
    return "\n".join(lines) + "\n"


def _q(text: str) -> str:
    """A TOML basic string (quotes, backslashes and control characters escaped)."""
    out = []
    for ch in text:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 32 or ord(ch) == 127:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'
