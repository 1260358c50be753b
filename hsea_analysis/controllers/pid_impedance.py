"""C2: position PID (37) tracking the impedance command x_c = x_r + x_p (27)."""

from __future__ import annotations

from numba import njit

from ..model.layout import BHAT, INTEG, KD2, KHAT, KI2, KP2, SIGN2, VP, XP
from .adaptive import estimator_rates, reference_position
from .impedance import force_error, impedance_rates

__all__ = ["law", "position_pid"]


@njit(cache=True, inline="always")
def position_pid(x, integral, xc, xc1, P):
    """``w_p = sign (kp e + ki int e + kd e')`` [rad/s], ``e = x_cyl - x_c`` (37).

    ``sign = +1`` is the printed law (positive feedback for ``D_p > 0``), ``-1`` the stabilising one.
    Returns ``(w_p, e)``; ``e`` is the integrator's rate.
    """
    e = x[1] - xc
    ed = x[3] - xc1
    return P[SIGN2] * (P[KP2] * e + P[KI2] * integral + P[KD2] * ed), e


@njit(cache=True, inline="always")
def law(t, x, c, r, fe, P, cdot):
    """C2 pump speed [rad/s]; same call shape as :func:`hsea_analysis.controllers.drc.law`."""
    E, Edot = force_error(x, r, P)
    xp1, xp2, _ = impedance_rates(E, Edot, c[XP], c[VP], P)
    dK, dB = estimator_rates(x, fe[0], c[KHAT], c[BHAT], P)
    xr, xr1, _, _ = reference_position(r, c[KHAT], P)
    w, e = position_pid(x, c[INTEG], xr + c[XP], xr1 + c[VP], P)
    cdot[XP] = xp1
    cdot[VP] = xp2
    cdot[INTEG] = e
    cdot[KHAT] = dK
    cdot[BHAT] = dB
    return w
