"""Validation's own equilibrium of the closed loop at a contact force F0.

To be replaced (issue 11, round 2) by the one operating point of ``model``: this duplicates
:func:`hsea_analysis.linearize.operating_point` (``w_op`` computed by other operations, 1-2 ulp
off).
"""

from __future__ import annotations

from ..model.layout import INTEG, idx
from ..params import Params

__all__ = ["operating_point"]


def operating_point(params: Params, controller: str, F0: float, *, K_e: float | None = None,
                    B_e: float | None = None, **overrides):
    """Packed parameters and the equilibrium augmented state at contact force ``F0`` [N].

    The estimate is frozen at the true ``K_e``, ``B_e`` (scenario ``known``), d1 off unless
    ``d1_on=True`` is passed.  Equilibrium: velocities zero, ``F_1 = F_s = F_e = F0``,
    ``x_load = x_e + F0/K_e``, ``x_cyl = x_load + F0/K_s``, ``x_p = v_p = 0``; the pump supplies
    the leakage, ``w_p = -phi F0/alpha`` (through the PID integrator for C2/C4).

    Returns
    -------
    P : ndarray
    X0 : ndarray, shape (10,)
    """
    from ..sim import scenario_setup

    overrides.setdefault("d1_on", False)
    env = params.environment
    K_e = env.K_e if K_e is None else float(K_e)
    B_e = env.B_e if B_e is None else float(B_e)
    P, X0 = scenario_setup(params, "known", K_e=K_e, B_e=B_e, **overrides)
    Ks = P[idx("K_s")]
    x1 = P[idx("x_e")] + F0 / K_e
    x2 = x1 + F0 / Ks
    if abs(x2) >= 0.9 * P[idx("x_lim1")]:
        raise ValueError(f"operating point F0 = {F0} N puts x_cyl = {x2:.4g} m beyond 90 % of "
                         f"the stroke x_lim1 = {P[idx('x_lim1')]:.4g} m; lower F0")
    X0[:5] = (x1, x2, 0.0, 0.0, F0)
    V1 = P[idx("V_A0")] + P[idx("A1")] * x2
    V2 = P[idx("V_B0")] - P[idx("A2")] * x2
    a = P[idx("D_p")] * (P[idx("A1")] / V1 + P[idx("A2")] / V2)
    f = -P[idx("L_p")] * (1.0 / V1 + 1.0 / V2)
    w_op = -f * F0 / a
    if controller in ("C2", "C4"):
        from ..linear import pid_integral_state

        X0[5 + INTEG] = pid_integral_state(w_op, P[idx("ki2")], P[idx("sign2")])
    elif controller == "C3":
        raise ValueError("C3 (force PID) has no position inner loop to validate here")
    return P, X0
