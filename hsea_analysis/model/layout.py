"""The flat parameter vector shared by the compiled plant and control laws, and the controller state.

Compiled (numba) code cannot take the frozen dataclasses, so :func:`pack` flattens one parameter
set into a float64 vector ``P`` whose slots are named here; nothing else indexes ``P``.

The layout is derived from the Params declarations (:mod:`hsea_analysis.params.model`): every
numeric field of the sections listed in :data:`PACKED` gets a slot (named after the field, with the
section's prefix/suffix or rename), except the fields listed there as not read by compiled code;
:data:`KNOBS` are the scenario slots :func:`pack` sets from its arguments.  Slot numbers are frozen
(``_ORDER``, for numba's on-disk caches); a new field takes the next free slot.  :data:`SLOTS`
(each slot's name and source ``"section.field"`` or ``None``), :data:`P_NAMES`, :data:`NP`,
:func:`idx` and the module-level slot constants (the name in capitals: ``M_CYL``, ``D1_OMEGA``,
``REF_W_OR_T0``, ..., which numba treats as compile-time integers) are all derived from these.

Controller state ``c`` (all control laws use the same 5 slots; a law leaves unused slots at zero
rate): ``(x_p [m], v_p [m/s], integral [m s or N s], K_e_hat [N/m], B_e_hat [N s/m])``.
"""

from __future__ import annotations

import dataclasses
import math
import operator

import numpy as np

from ..params import SECTIONS, Params

__all__ = ["PACKED", "KNOBS", "SLOTS", "P_NAMES", "NP", "CTRL_STATE_NAMES", "CTRL_STATE_UNITS", "NC", "DRC_VARIANTS",
           "check_slot", "pack", "idx"]

#: the Params sections packed into ``P``: (section, slot name of a field -- ``{}`` is the field's
#: name --, fields renamed, fields the compiled code does not read).  Every other numeric field
#: of these sections gets a slot: a field added to ``Plant`` is packed with nothing to write here.
PACKED = (
    ("plant", "{}", {"beta_e": "beta_p"}, ()),
    ("environment", "{}", {}, ("K_e_rigid", "B_e_rigid", "K_e_final", "t_switch")),
    ("disturbance", "d1_{}", {}, ()),
    ("controller", "{}", {"beta_e": "beta_c"}, ()),
    ("impedance", "{}", {}, ()),
    ("drc", "{}", {}, ("eps3",)),
    ("pid_position", "{}2", {}, ()),
    ("pid_force", "{}3", {}, ()),
    ("adaptation", "{}", {}, ("K_e_hat0", "B_e_hat0")),
    ("reference", "{}", {}, ()),
)

#: scenario knobs: slots set from :func:`pack`'s arguments, not read from a Params field
KNOBS = (
    "form_p", "d1_on", "K_e_final", "t_switch", "F_div", "drc_variant", "drc_robust", "adapt",
    # reference: the paper's ramp (F_max, t_start, t_rise) or, by ref_kind
    # (model.reference.REF_KINDS), a sine ref_F0 + ref_a sin(ref_w_or_t0 t) or a septic step of
    # ref_a from ref_F0 starting at ref_w_or_t0 over ref_T
    "ref_kind", "ref_F0", "ref_a", "ref_w_or_t0", "ref_T",
    # the stiffness change: a step at t_switch (0) or a linear ramp over this many seconds
    "K_e_ramp",
)

#: the slot numbers, frozen: numba bakes them into each module's on-disk compiled code (which
#: :mod:`hsea_analysis._jitcache` recompiles when this file or params/model.py changes; numba
#: alone would not), and a fixed order keeps them stable for caches and readers of ``P``.  A
#: field added to a packed section gets the next slot after these (nothing to add here).
_ORDER = (
    "m_cyl", "m_load", "B_cyl", "K_s", "K_e", "B_e", "x_e", "A1", "A2", "V_A0", "V_B0", "L_p",
    "D_p", "beta_p", "form_p", "d1_a", "d1_b", "d1_c", "d1_t0", "d1_omega", "d1_on", "x_lim1",
    "x_lim2", "K_e_final", "t_switch", "F_div", "beta_c", "M_t", "B_t", "K_t", "k1", "k2", "k3",
    "k3s2", "drc_variant", "drc_robust", "kp2", "ki2", "kd2", "sign2", "kp3", "ki3", "kd3",
    "sign3", "gain_K", "gain_B", "adapt", "F_max", "t_start", "t_rise", "ref_kind", "ref_F0",
    "ref_a", "ref_w_or_t0", "ref_T", "K_e_ramp",
)


def _field_slots() -> dict[str, str]:
    """Slot name -> ``"section.field"`` for every packed field (:data:`PACKED`), in Params order."""
    out: dict[str, str] = {}
    for section, fmt, renamed, unread in PACKED:
        for f in dataclasses.fields(SECTIONS[section]):
            if f.name in unread or f.metadata.get("kind") == "choice":
                continue
            name = renamed.get(f.name, fmt.format(f.name))
            if name in out or name in KNOBS:
                raise RuntimeError(f"slot {name!r} of {section}.{f.name} is declared twice")
            out[name] = f"{section}.{f.name}"
    return out


def _slots() -> tuple[tuple[str, str | None], ...]:
    fields_ = _field_slots()
    known = {**fields_, **dict.fromkeys(KNOBS)}
    gone = [n for n in _ORDER if n not in known]
    if gone:
        raise RuntimeError(f"frozen slots {gone} are neither a packed field nor a knob")
    return tuple((n, known[n]) for n in _ORDER) + tuple(
        (n, src) for n, src in known.items() if n not in _ORDER)


#: ``P``'s slots, derived from :data:`PACKED`, :data:`KNOBS` and the frozen order:
#: (slot name, ``"section.field"`` of Params or None = scenario knob)
SLOTS = _slots()
P_NAMES = tuple(name for name, _ in SLOTS)
NP = len(P_NAMES)
_IDX = {n: i for i, n in enumerate(P_NAMES)}
_FROM_PARAMS = tuple((name, operator.attrgetter(src)) for name, src in SLOTS if src is not None)

# module-level integer constants for compiled code (numba treats globals as constants):
# M_CYL = 0, M_LOAD = 1, ..., K_E_RAMP = NP - 1
globals().update({name.upper(): i for i, name in enumerate(P_NAMES)})

CTRL_STATE_NAMES = ("x_p", "v_p", "integral", "K_e_hat", "B_e_hat")
CTRL_STATE_UNITS = ("m", "m/s", "m*s (C2, C4) or N*s (C3)", "N/m", "N*s/m")
NC = len(CTRL_STATE_NAMES)

DRC_VARIANTS = ("consistent", "backstepping", "printed")


def idx(name: str) -> int:
    """Slot of ``name`` in ``P``."""
    try:
        return _IDX[name]
    except KeyError:
        raise ValueError(f"unknown parameter slot {name!r}; expected one of {P_NAMES}") from None


XP, VP, INTEG, KHAT, BHAT = range(NC)


#: ``(params, slots)`` of the last parameter set :func:`pack` read (one tuple: swapped atomically)
_LAST_READ: tuple = (None, {})


def _from_params(params: Params) -> dict:
    """The slots read from ``params``, by name; remembered for the last parameter set read.

    Parameter sets are frozen, and loops over operating points pack one set many times in a
    row; the remembered set is held, so the identity test cannot match a new object.
    """
    global _LAST_READ
    last = _LAST_READ
    if last[0] is not params:
        last = _LAST_READ = (params, {name: get(params) for name, get in _FROM_PARAMS})
    return last[1]


def pack(params: Params, *, K_e: float | None = None, B_e: float | None = None,
         K_e_final: float | None = None, t_switch: float | None = None,
         K_e_ramp: float = 0.0, adapt: bool = False,
         form: str = "derived", d1_on: bool = True, drc_variant: str = "consistent",
         drc_robust: str = "corrected", beta_p: float | None = None, beta_c: float | None = None,
         D_p: float | None = None, F_div: float = 1e6) -> np.ndarray:
    """Flatten ``params`` (plus scenario overrides) into the vector ``P``.

    Parameters
    ----------
    params : Params
        The parameter set.
    K_e, B_e : float, optional
        Environment stiffness [N/m] and damping [N s/m]; default ``environment.K_e``, ``B_e``.
    K_e_final, t_switch : float, optional
        Stiffness after the step [N/m] and step time [s]; default: no step (``t_switch = inf``).
    K_e_ramp : float
        Duration of the stiffness change [s]: 0 for a step at ``t_switch``, else a linear ramp
        from ``K_e`` at ``t_switch`` to ``K_e_final`` at ``t_switch + K_e_ramp``.
    adapt : bool
        Run the estimator (22); otherwise ``K_e_hat``, ``B_e_hat`` stay at their initial values.
    form : {"derived", "printed"}
        Hydraulic coefficients (3)-(5) of the plant and of the controller's model.
    d1_on : bool
        Disturbance (39) on.
    drc_variant : {"consistent", "backstepping", "printed"}
        Step-2 virtual control of C1, see :mod:`hsea_analysis.controllers._codegen`.
    drc_robust : {"corrected", "printed"}
        ``"corrected"``: ``w_s2 = -|k3s2| z3`` (a positive robust gain, as the text says);
        ``"printed"``: ``w_s2 = -k3s2 z3`` with the printed value ``k3s2 = -1/(4 eps3) < 0``.
    beta_p, beta_c, D_p : float, optional
        Overrides of the plant's and the controller's bulk modulus [Pa] and the displacement
        [m^3/rad].
    F_div : float
        Divergence threshold on ``|F_1|`` [N].
    """
    if form not in ("derived", "printed"):
        raise ValueError(f"form must be 'derived' or 'printed'; got {form!r}")
    if drc_variant not in DRC_VARIANTS:
        raise ValueError(f"drc_variant must be one of {DRC_VARIANTS}; got {drc_variant!r}")
    if drc_robust not in ("corrected", "printed"):
        raise ValueError(f"drc_robust must be 'corrected' or 'printed'; got {drc_robust!r}")
    vals = dict(_from_params(params))
    # physics overrides of the file's values
    for name, v in (("K_e", K_e), ("B_e", B_e), ("D_p", D_p), ("beta_p", beta_p),
                    ("beta_c", beta_c)):
        if v is not None:
            vals[name] = float(v)
    # scenario knobs (the slots declared with source None)
    vals.update(
        form_p=1.0 if form == "printed" else 0.0, d1_on=1.0 if d1_on else 0.0,
        K_e_final=vals["K_e"] if K_e_final is None else float(K_e_final),
        t_switch=math.inf if t_switch is None else float(t_switch), F_div=float(F_div),
        drc_variant=float(DRC_VARIANTS.index(drc_variant)),
        drc_robust=0.0 if drc_robust == "corrected" else 1.0, adapt=1.0 if adapt else 0.0,
        ref_kind=2.0, ref_F0=0.0, ref_a=0.0, ref_w_or_t0=0.0, ref_T=0.0,  # the paper's ramp
        K_e_ramp=float(K_e_ramp),
    )
    for name in (*_POSITIVE, *_NONNEG, "t_switch"):
        check_slot(name, vals[name])
    return np.array([vals[n] for n in P_NAMES], dtype=float)


#: slots that must be > 0 (a stiffness, a displacement, a bulk modulus, the divergence bound:
#: the compiled loop divides by them) and finite ones that must be >= 0
_POSITIVE = ("K_e", "K_e_final", "D_p", "beta_p", "beta_c", "F_div")
_NONNEG = ("B_e", "K_e_ramp")
#: slots holding a mode's code: the compiled loop branches on the exact value (``ref_kind``
#: numbers model.reference.REF_KINDS, which imports this module; tests/test_layout.py checks
#: that the two agree)
_CODES = {"form_p": (0.0, 1.0), "d1_on": (0.0, 1.0), "drc_robust": (0.0, 1.0),
          "adapt": (0.0, 1.0), "drc_variant": tuple(float(i) for i in range(len(DRC_VARIANTS))),
          "ref_kind": (0.0, 1.0, 2.0), "sign2": (-1.0, 1.0), "sign3": (-1.0, 1.0)}


def check_slot(name: str, value) -> None:
    """The rule of slot ``name`` on a value or an array of values (one per run).

    ``K_e``, ``K_e_final``, ``D_p``, ``beta_p``, ``beta_c``, ``F_div``: > 0 (``F_div`` may be
    inf: no divergence check); ``B_e``, ``K_e_ramp``: finite and >= 0; ``t_switch``: not NaN
    (inf: no step); the mode slots (``form_p``, ``d1_on``, ``drc_variant``, ``drc_robust``,
    ``adapt``, ``ref_kind``, the PID signs ``sign2``, ``sign3``): one of their codes; every
    other slot: finite.

    Raises
    ------
    ValueError
        Naming the slot, the rule and the first value (and run) that breaks it.
    """
    if type(value) is float:  # pack's case, ~20 times faster than the array rules below
        if name in _POSITIVE:
            ok = value > 0
        elif name in _NONNEG:
            ok = 0 <= value < math.inf
        elif name == "t_switch":
            ok = value == value
        elif name in _CODES:
            ok = value in _CODES[name]
        else:
            ok = math.isfinite(value)
        if ok:
            return
    a = np.asarray(value, dtype=float)
    if name in _POSITIVE:
        bad, rule = ~(a > 0), "must be > 0"
    elif name in _NONNEG:
        bad, rule = ~((a >= 0) & (a < math.inf)), "must be finite and >= 0"
    elif name == "t_switch":
        bad, rule = np.isnan(a), "must be a time [s] (or None for no step)"
    elif name in _CODES:
        codes = _CODES[name]
        bad = ~np.isin(a, codes)
        rule = "is a mode's code, one of " + ", ".join(f"{c:g}" for c in codes)
    else:
        bad, rule = ~np.isfinite(a), "must be finite"
    if np.any(bad):
        i = int(np.flatnonzero(bad.ravel())[0])
        where = "" if a.ndim == 0 else f" (run {i})"
        raise ValueError(f"{name} {rule}; got {float(a.ravel()[i])!r}{where}")
