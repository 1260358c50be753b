"""The flat parameter vector shared by the compiled plant and control laws, and the controller state.

Compiled (numba) code cannot take the frozen dataclasses, so :func:`pack` flattens one parameter
set into a float64 vector ``P`` whose slots are named here; nothing else indexes ``P``.

The layout has one declaration, :data:`SLOTS`: each slot's name and where :func:`pack` reads it
(a field ``"section.field"`` of :class:`~hsea_analysis.params.Params`, or ``None`` for a scenario
knob set from :func:`pack`'s arguments).  :data:`P_NAMES`, :data:`NP`, :func:`idx` and the
module-level slot constants (the name in capitals: ``M_CYL``, ``D1_OMEGA``, ``REF_W_OR_T0``, ...,
which numba treats as compile-time integers) are all derived from it.

Controller state ``c`` (all control laws use the same 5 slots; a law leaves unused slots at zero
rate): ``(x_p [m], v_p [m/s], integral [m s or N s], K_e_hat [N/m], B_e_hat [N s/m])``.
"""

from __future__ import annotations

import math
import operator

import numpy as np

from ..params import Params

__all__ = ["SLOTS", "P_NAMES", "NP", "CTRL_STATE_NAMES", "CTRL_STATE_UNITS", "NC", "DRC_VARIANTS",
           "pack", "idx"]

#: the one declaration of ``P``: (slot name, ``"section.field"`` of Params or None = scenario knob)
SLOTS = (
    # plant (true values)
    ("m_cyl", "plant.m_cyl"), ("m_load", "plant.m_load"), ("B_cyl", "plant.B_cyl"),
    ("K_s", "plant.K_s"), ("K_e", "environment.K_e"), ("B_e", "environment.B_e"),
    ("x_e", "environment.x_e"), ("A1", "plant.A1"), ("A2", "plant.A2"), ("V_A0", "plant.V_A0"),
    ("V_B0", "plant.V_B0"), ("L_p", "plant.L_p"), ("D_p", "plant.D_p"),
    ("beta_p", "plant.beta_e"), ("form_p", None), ("d1_a", "disturbance.a"),
    ("d1_b", "disturbance.b"), ("d1_c", "disturbance.c"), ("d1_t0", "disturbance.t0"),
    ("d1_omega", "disturbance.omega"), ("d1_on", None), ("x_lim1", "plant.x_lim1"),
    ("x_lim2", "plant.x_lim2"), ("K_e_final", None), ("t_switch", None), ("F_div", None),
    # controller's beliefs and gains
    ("beta_c", "controller.beta_e"), ("M_t", "impedance.M_t"), ("B_t", "impedance.B_t"),
    ("K_t", "impedance.K_t"), ("k1", "drc.k1"), ("k2", "drc.k2"), ("k3", "drc.k3"),
    ("k3s2", "drc.k3s2"), ("drc_variant", None), ("drc_robust", None),
    ("kp2", "pid_position.kp"), ("ki2", "pid_position.ki"), ("kd2", "pid_position.kd"),
    ("sign2", "pid_position.sign"), ("kp3", "pid_force.kp"), ("ki3", "pid_force.ki"),
    ("kd3", "pid_force.kd"), ("sign3", "pid_force.sign"), ("gain_K", "adaptation.gain_K"),
    ("gain_B", "adaptation.gain_B"), ("adapt", None),
    # reference: the paper's ramp (F_max, t_start, t_rise) or, by ref_kind
    # (model.reference.REF_KINDS), a sine ref_F0 + ref_a sin(ref_w_or_t0 t) or a septic step of
    # ref_a from ref_F0 starting at ref_w_or_t0 over ref_T
    ("F_max", "reference.F_max"), ("t_start", "reference.t_start"),
    ("t_rise", "reference.t_rise"), ("ref_kind", None), ("ref_F0", None), ("ref_a", None),
    ("ref_w_or_t0", None), ("ref_T", None),
    # the stiffness change: a step at t_switch (0) or a linear ramp over this many seconds
    ("K_e_ramp", None),
)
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
    vals = {name: get(params) for name, get in _FROM_PARAMS}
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
    for name in ("K_e", "K_e_final", "D_p", "beta_p", "beta_c"):
        if not vals[name] > 0:
            raise ValueError(f"{name} must be > 0; got {vals[name]!r}")
    return np.array([vals[n] for n in P_NAMES], dtype=float)
