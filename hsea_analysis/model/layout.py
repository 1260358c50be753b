"""The flat parameter vector shared by the compiled plant and control laws, and the controller state.

Compiled (numba) code cannot take the frozen dataclasses, so :func:`pack` flattens one parameter
set into a float64 vector ``P`` whose slots are named here; nothing else indexes ``P``.

Controller state ``c`` (all control laws use the same 5 slots; a law leaves unused slots at zero
rate): ``(x_p [m], v_p [m/s], integral [m s or N s], K_e_hat [N/m], B_e_hat [N s/m])``.
"""

from __future__ import annotations

import math

import numpy as np

from ..params import Params

__all__ = ["P_NAMES", "NP", "CTRL_STATE_NAMES", "CTRL_STATE_UNITS", "NC", "DRC_VARIANTS",
           "pack", "idx"]

P_NAMES = (
    # plant (true values)
    "m_cyl", "m_load", "B_cyl", "K_s", "K_e", "B_e", "x_e", "A1", "A2", "V_A0", "V_B0", "L_p",
    "D_p", "beta_p", "form_p", "d1_a", "d1_b", "d1_c", "d1_t0", "d1_omega", "d1_on", "x_lim1",
    "x_lim2", "K_e_final", "t_switch", "F_div",
    # controller's beliefs and gains
    "beta_c", "M_t", "B_t", "K_t", "k1", "k2", "k3", "k3s2", "drc_variant", "drc_robust",
    "kp2", "ki2", "kd2", "sign2", "kp3", "ki3", "kd3", "sign3", "gain_K", "gain_B", "adapt",
    # reference: the paper's ramp (F_max, t_start, t_rise) or, by ref_kind
    # (model.reference.REF_KINDS), a sine ref_F0 + ref_a sin(ref_w_or_t0 t) or a septic step of
    # ref_a from ref_F0 starting at ref_w_or_t0 over ref_T
    "F_max", "t_start", "t_rise", "ref_kind", "ref_F0", "ref_a", "ref_w_or_t0", "ref_T",
    # the stiffness change: a step at t_switch (0) or a linear ramp over this many seconds
    "K_e_ramp",
)
NP = len(P_NAMES)
_IDX = {n: i for i, n in enumerate(P_NAMES)}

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


# module-level integer constants for compiled code (numba treats globals as constants)
(M_CYL, M_LOAD, B_CYL, K_S, K_E, B_E, X_E, A1, A2, V_A0, V_B0, L_P, D_P, BETA_P, FORM_P, D1_A,
 D1_B, D1_C, D1_T0, D1_OM, D1_ON, X_LIM1, X_LIM2, K_E_FINAL, T_SWITCH, F_DIV,
 BETA_C, M_T, B_T, K_T, K1, K2, K3, K3S2, DRC_VARIANT, DRC_ROBUST,
 KP2, KI2, KD2, SIGN2, KP3, KI3, KD3, SIGN3, GAIN_K, GAIN_B, ADAPT,
 F_MAX, T_START, T_RISE, REF_KIND, REF_F0, REF_A, REF_W_OR_T0, REF_T, K_E_RAMP) = range(NP)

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
    pl, env, d, imp, drc = (params.plant, params.environment, params.disturbance,
                            params.impedance, params.drc)
    pp, pf, ad, ref = params.pid_position, params.pid_force, params.adaptation, params.reference
    K_e = env.K_e if K_e is None else float(K_e)
    vals = dict(
        m_cyl=pl.m_cyl, m_load=pl.m_load, B_cyl=pl.B_cyl, K_s=pl.K_s, K_e=K_e,
        B_e=env.B_e if B_e is None else float(B_e), x_e=env.x_e, A1=pl.A1, A2=pl.A2,
        V_A0=pl.V_A0, V_B0=pl.V_B0, L_p=pl.L_p, D_p=pl.D_p if D_p is None else float(D_p),
        beta_p=pl.beta_e if beta_p is None else float(beta_p),
        form_p=1.0 if form == "printed" else 0.0,
        d1_a=d.a, d1_b=d.b, d1_c=d.c, d1_t0=d.t0, d1_omega=d.omega, d1_on=1.0 if d1_on else 0.0,
        x_lim1=pl.x_lim1, x_lim2=pl.x_lim2,
        K_e_final=K_e if K_e_final is None else float(K_e_final),
        t_switch=math.inf if t_switch is None else float(t_switch), F_div=float(F_div),
        beta_c=params.controller.beta_e if beta_c is None else float(beta_c),
        M_t=imp.M_t, B_t=imp.B_t, K_t=imp.K_t, k1=drc.k1, k2=drc.k2, k3=drc.k3, k3s2=drc.k3s2,
        drc_variant=float(DRC_VARIANTS.index(drc_variant)),
        drc_robust=0.0 if drc_robust == "corrected" else 1.0,
        kp2=pp.kp, ki2=pp.ki, kd2=pp.kd, sign2=pp.sign, kp3=pf.kp, ki3=pf.ki, kd3=pf.kd,
        sign3=pf.sign, gain_K=ad.gain_K, gain_B=ad.gain_B, adapt=1.0 if adapt else 0.0,
        F_max=ref.F_max, t_start=ref.t_start, t_rise=ref.t_rise,
        ref_kind=2.0, ref_F0=0.0, ref_a=0.0, ref_w_or_t0=0.0, ref_T=0.0,  # the paper's ramp
        K_e_ramp=float(K_e_ramp),
    )
    for name in ("K_e", "K_e_final", "D_p", "beta_p", "beta_c"):
        if not vals[name] > 0:
            raise ValueError(f"{name} must be > 0; got {vals[name]!r}")
    P = np.empty(NP)
    for n, v in vals.items():
        P[_IDX[n]] = v
    return P
