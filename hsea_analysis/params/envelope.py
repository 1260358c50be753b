"""Assumption envelopes: the declared range or readings of a value the paper leaves open.

An entry of a parameter file may declare, next to its chosen value, the range of values
that are defensible (``range = ["0.5 cm^3/rev", "10 cm^3/rev"]``, ends read like values)
or its discrete readings (``readings = [1, -1]``), always with ``range_reason``, and
optionally ``scale = "log" | "linear"`` (a range only) and ``group = "name"`` (readings
that change together, e.g. the two entries of one matrix read as Gamma or Gamma^-1).
This module reads those declarations into :class:`Assumption` records, checks that every
end is feasible for the file (:func:`check_envelopes`) and gives the points at which an
envelope is evaluated (:func:`envelope_points`).  It is the one place where a
parameter's range is written: the ``[uncertainty]`` section of issue 15 reuses the same
declaration (see :func:`envelope_points`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .model import Params, read_value
from .quantity import ParameterError

__all__ = [
    "ENVELOPE_FIELDS",
    "SCALES",
    "STROKE_FRACTION",
    "Assumption",
    "check_envelopes",
    "envelope_points",
    "in_range",
    "parse_envelope",
    "read_range",
    "stroke_force_bound",
]

ENVELOPE_FIELDS = ("range", "readings", "range_reason", "scale", "group")
"""Fields of a parameter entry that declare its envelope."""
SCALES = ("log", "linear")
"""Scales of a declared range."""
STROKE_FRACTION = 0.9
"""Share of the stroke (and of the load travel) that the static deflection at F_max may use."""


@dataclass(frozen=True)
class Assumption:
    """One declared envelope: a range or a set of readings around the chosen value.

    Attributes
    ----------
    key : str
        ``"section.name"``, e.g. ``"plant.D_p"``.
    value : float or str
        The chosen value (SI, or the choice of a ``[reading]`` key).
    unit : str
        The field's SI unit (``""`` for signs, counts and choices).
    range : tuple of float or None
        ``(lo, hi)`` in SI, ``lo < hi``, ``lo <= value <= hi``; None for readings.
    readings : tuple or None
        The discrete readings (SI values or choices), the chosen value among them.
    scale : str or None
        ``"log"`` or ``"linear"`` for a range; None for readings.
    reason : str
        Why the value was chosen (the entry's ``assumed``, else its ``source``).
    range_reason : str
        Why the range's ends (or the readings) are the defensible ones.
    group : str or None
        Entries of one group take their readings together (same index in each).
    """

    key: str
    value: float | str
    unit: str
    range: tuple[float, float] | None
    readings: tuple | None
    scale: str | None
    reason: str
    range_reason: str
    group: str | None = None

    @property
    def ends(self) -> tuple:
        """The values other than the chosen one that must be feasible: ends or readings."""
        return self.range if self.range is not None else self.readings


def _text(raw: dict, name: str, where: str, path: str) -> str | None:
    text = raw.get(name)
    if text is not None and (not isinstance(text, str) or not text.strip()):
        raise ParameterError(f"{path}: '{where}.{name}' must be non-empty text; got {text!r}")
    return text


def parse_envelope(raw: dict, f, where: str, path: str, value: Any,
                   reason: str | None) -> Assumption | None:
    """The :class:`Assumption` declared by the envelope fields of one entry, or None.

    Parameters
    ----------
    raw : dict
        The entry's fields other than ``value``/``source``/``assumed`` (only
        :data:`ENVELOPE_FIELDS` may appear).
    f : dataclasses.Field
        The parameter's field (unit, kind, plausible range).
    where : str
        ``"section.name"``.
    path : str
        The file that wrote the entry, for messages.
    value : float or str
        The entry's chosen value, already checked.
    reason : str or None
        The entry's ``assumed`` text, else its ``source``.

    Raises
    ------
    ParameterError
        Naming ``path`` and ``where``: a range that is not a list of two values, an end in
        the wrong unit or outside the plausible range, ``lo >= hi``, the value outside its
        range, readings without the value among them or repeated, both a range and
        readings, a missing ``range_reason``, a scale other than log/linear or a log scale
        over a range that reaches zero.
    """
    if not any(k in raw for k in ENVELOPE_FIELDS):
        return None
    md = f.metadata
    unit = md["unit"]
    u = f" {unit}" if unit else ""
    rng, readings = raw.get("range"), raw.get("readings")
    range_reason = _text(raw, "range_reason", where, path)
    scale, group = _text(raw, "scale", where, path), _text(raw, "group", where, path)
    if rng is None and readings is None:
        given = ", ".join(repr(k) for k in ENVELOPE_FIELDS if k in raw)
        raise ParameterError(f"{path}: '{where}' gives {given} without 'range' or 'readings'; "
                             "declare range = [lo, hi] or readings = [...]")
    if rng is not None and readings is not None:
        raise ParameterError(f"{path}: '{where}' declares both 'range' and 'readings'; keep one")
    if range_reason is None:
        what = "range" if rng is not None else "readings"
        raise ParameterError(f"{path}: '{where}' declares {what} without 'range_reason'; say "
                             "why these ends are the defensible ones")
    if readings is not None:
        if scale is not None:
            raise ParameterError(f"{path}: '{where}.scale' applies to a range, not to readings")
        if not isinstance(readings, list) or len(readings) < 2:
            raise ParameterError(f"{path}: '{where}.readings' must be a list of at least two "
                                 f"values; got {readings!r}")
        vals = tuple(read_value(r, f, f"{where}.readings[{i}]", path)
                     for i, r in enumerate(readings))
        if len(set(vals)) != len(vals):
            raise ParameterError(f"{path}: '{where}.readings' repeats a value: {list(vals)!r}")
        if value not in vals:
            raise ParameterError(f"{path}: '{where}.readings' = {list(vals)!r}{u} do not "
                                 f"include the chosen value {value!r}{u}; list it among them")
        return Assumption(where, value, unit, None, vals, None, reason or "", range_reason,
                          group)
    if md.get("kind") in ("choice", "sign", "int"):
        raise ParameterError(f"{path}: '{where}' is a {md['kind']} key: declare its "
                             "alternatives as readings = [...], not a range")
    lo, hi = read_range(rng, f, where, path)
    if not in_range(value, lo, hi):
        raise ParameterError(f"{path}: '{where}' = {value:g}{u} lies outside its own range "
                             f"[{lo:g}, {hi:g}]{u}")
    if scale is None:
        scale = "log" if lo > 0 and hi > 10 * lo else "linear"
    elif scale not in SCALES:
        raise ParameterError(f"{path}: '{where}.scale' must be 'log' or 'linear'; got {scale!r}")
    if scale == "log" and not lo > 0:
        raise ParameterError(f"{path}: '{where}.scale' = 'log' needs a range above zero; got "
                             f"[{lo:g}, {hi:g}]{u}")
    return Assumption(where, value, unit, (lo, hi), None, scale, reason or "", range_reason,
                      group)


def read_range(rng: Any, f, where: str, path: str) -> tuple[float, float]:
    """``(lo, hi)`` in SI of a declared ``range = [lo, hi]`` of entry ``where`` (field ``f``).

    Raises
    ------
    ParameterError
        Naming ``path`` and ``where.range``: not a list of two values, an end in the wrong unit
        or outside the plausible range, or an empty range (``lo >= hi``).
    """
    if not isinstance(rng, list) or len(rng) != 2:
        raise ParameterError(f"{path}: '{where}.range' must be a list of two values [lo, hi] "
                             f"(numbers in SI or strings with a unit); got {rng!r}")
    lo, hi = (read_value(r, f, f"{where}.range[{i}]", path) for i, r in enumerate(rng))
    if not lo < hi:
        u = f" {f.metadata['unit']}" if f.metadata["unit"] else ""
        raise ParameterError(f"{path}: '{where}.range' must have lo < hi; got "
                             f"[{lo:g}, {hi:g}]{u}")
    return lo, hi


#: relative slack of :func:`in_range` (of the range's larger end)
IN_RANGE_RTOL = 1e-12


def in_range(value: float, lo: float, hi: float) -> bool:
    """Whether a declared range ``[lo, hi]`` holds the chosen ``value``, to
    :data:`IN_RANGE_RTOL` of its larger end: a value written at an end of the range in
    another unit converts to SI a last digit apart (``"0.3 cm^3/rev"`` and ``"3e-7 m^3/rev"``)."""
    tol = IN_RANGE_RTOL * max(abs(lo), abs(hi))
    return lo - tol <= value <= hi + tol


def stroke_force_bound(p: Params) -> float:
    """Largest reference force whose static deflection keeps within the travel limits.

    At rest with force F through the spring and the environment, x_load = x_e + F/K_e and
    x_cyl = x_load + F/K_s.  With the softest environment of the file
    (min of K_e, K_e_final, K_e_rigid) both must stay within :data:`STROKE_FRACTION` of
    plant.x_lim1 and plant.x_lim2.

    Returns
    -------
    float
        The bound on reference.F_max [N] (0 when x_e alone uses the margin).
    """
    env, plant = p.environment, p.plant
    K_e = min(env.K_e, env.K_e_final, env.K_e_rigid)
    K_es = K_e * plant.K_s / (K_e + plant.K_s)
    room_cyl = STROKE_FRACTION * plant.x_lim1 - abs(env.x_e)
    room_load = STROKE_FRACTION * plant.x_lim2 - abs(env.x_e)
    return max(0.0, min(K_es * room_cyl, K_e * room_load))


def _feasible(p: Params, changes: dict[str, Any], what: str, path: str) -> None:
    try:
        q = p.replace(**changes)
    except ParameterError as exc:
        msg = str(exc).removeprefix("<replace>: ")
        raise ParameterError(f"{path}: {what} is infeasible for this file: {msg}") from None
    bound = stroke_force_bound(q)
    if q.reference.F_max > bound:
        raise ParameterError(
            f"{path}: {what} is infeasible for this file: reference.F_max = "
            f"{q.reference.F_max:g} N exceeds the stroke bound {bound:.4g} N (the static "
            f"deflection F/K_es + |x_e| must stay within {STROKE_FRACTION:g} x_lim1 = "
            f"{STROKE_FRACTION * q.plant.x_lim1:.4g} m, F/K_e + |x_e| within "
            f"{STROKE_FRACTION:g} x_lim2); narrow the range or change the file")


def check_envelopes(p: Params, envelopes: tuple[Assumption, ...], where: dict[str, str],
                    own: set[str]) -> dict[str, str]:
    """Check that every end and reading of every envelope is feasible for the file.

    Each end (a group's readings together) is put into ``p`` with the other values at
    their chosen values: it must pass the file's checks (:meth:`Params.replace`) and keep
    reference.F_max within :func:`stroke_force_bound`.  An infeasible envelope that the
    loaded file declares itself (its key in ``own``) is an error; one it inherits from a
    base is returned, and :meth:`Params.assumptions` raises it when asked (so a file that
    changes the actuator still loads, and an evaluation of a stale envelope cannot run).

    Parameters
    ----------
    p : Params
        The file's parameters at their chosen values.
    envelopes : tuple of Assumption
        The declarations.
    where : dict
        The file that declared each key (for messages).
    own : set of str
        The keys whose envelope the loaded file itself declares.

    Returns
    -------
    dict
        ``{key: message}`` of the infeasible envelopes inherited from a base.

    Raises
    ------
    ParameterError
        Naming the file, the key, the end and the check it breaks; for a group, readings of
        different lengths or a chosen value at different positions.
    """
    stale: dict[str, str] = {}

    def attempt(keys: list[str], changes: dict[str, Any], what: str) -> None:
        try:
            _feasible(p, changes, what, where[keys[0]])
        except ParameterError as exc:
            if own.intersection(keys):
                raise
            for k in keys:
                stale[k] = str(exc)

    groups: dict[str, list[Assumption]] = {}
    for a in envelopes:
        if a.group is not None:
            groups.setdefault(a.group, []).append(a)
            continue
        u = f" {a.unit}" if a.unit else ""
        label = "range end" if a.range is not None else "reading"
        for end in a.ends:
            if end != a.value and a.key not in stale:
                attempt([a.key], {a.key: end}, f"'{a.key}' {label} {end!r}{u}")
    for name, members in groups.items():
        first = members[0]
        for a in members:
            if a.readings is None:
                raise ParameterError(f"{where[a.key]}: '{a.key}.group' = {name!r} applies to "
                                     "readings; a group varies its readings together")
            if len(a.readings) != len(first.readings):
                raise ParameterError(
                    f"{where[a.key]}: group {name!r}: '{a.key}.readings' has "
                    f"{len(a.readings)} values, '{first.key}.readings' {len(first.readings)}; "
                    "a group's readings go together one by one")
            if a.readings.index(a.value) != first.readings.index(first.value):
                raise ParameterError(
                    f"{where[a.key]}: group {name!r}: the chosen value of '{a.key}' is its "
                    f"reading #{a.readings.index(a.value) + 1}, that of '{first.key}' #"
                    f"{first.readings.index(first.value) + 1}; they must be the same reading")
        for i in range(len(first.readings)):
            changes = {a.key: a.readings[i] for a in members}
            if any(v != a.value for a, v in zip(members, changes.values(), strict=True)):
                attempt(list(changes), changes, f"group {name!r} reading #{i + 1} {changes!r}")
    return stale


def envelope_points(assumption: Assumption, n: int = 5) -> tuple:
    """The points at which an envelope is evaluated: ends, the chosen value, n - 3 inside.

    For a range: ``lo``, ``hi``, the chosen value and ``n - 3`` interior points equally
    spaced on the declared scale (``lo * (hi/lo)**(k/(n-2))`` for log,
    ``lo + (hi-lo) k/(n-2)``, k = 1 .. n-3), sorted, a point equal to another kept once and
    an interior point within 1e-9 of the span of the chosen value dropped (so ``n - 1`` or
    ``n`` points).  For readings: the readings in their declared order (``n``
    is not used).

    The ``[uncertainty]`` section of issue 15 reuses the same declaration: its default
    distribution for a key is over this range and on this scale (``loguniform(lo, hi)``
    for log, ``uniform(lo, hi)`` for linear, each reading equally likely for readings),
    so a range is written in the parameter file once.

    Parameters
    ----------
    assumption : Assumption
        The envelope.
    n : int
        Number of points of a range, at least 3.

    Returns
    -------
    tuple
        SI values (or choices), sorted for a range.

    Examples
    --------
    >>> a = Assumption("x.y", 3.0, "", (1.0, 100.0), None, "log", "", "")
    >>> envelope_points(a, 4)
    (1.0, 3.0, 10.0, 100.0)
    """
    if assumption.range is None:
        return tuple(assumption.readings)
    if not isinstance(n, int) or n < 3:
        raise ValueError(f"envelope_points needs n >= 3 (ends and the chosen value); got {n!r}")
    lo, hi = assumption.range
    m = n - 2
    if assumption.scale == "log":
        inner = [lo * (hi / lo) ** (k / m) for k in range(1, m)]
    else:
        inner = [lo + (hi - lo) * k / m for k in range(1, m)]
    v = assumption.value
    # an interior point within rounding (1e-9 of the span, on the scale) of the chosen value
    # is the chosen value
    if assumption.scale == "log":
        def near(x: float) -> bool:
            return abs(math.log(x / v)) <= 1e-9 * math.log(hi / lo)
    else:
        def near(x: float) -> bool:
            return abs(x - v) <= 1e-9 * (hi - lo)
    inner = [min(max(x, lo), hi) for x in inner if not near(x)]
    return tuple(sorted({lo, hi, v, *inner}))
