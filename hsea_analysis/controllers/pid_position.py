"""C4: position PID (37) on x_r (28) without the impedance model (x_p = 0)."""

from __future__ import annotations

from numba import njit

from ..model.layout import BHAT, INTEG, KHAT, VP, XP
from .adaptive import estimator_rates, reference_position
from .pid_impedance import position_pid

__all__ = ["law"]


@njit(cache=True, inline="always")
def law(t, x, c, r, fe, P, cdot):
    """C4 pump speed [rad/s]; same call shape as :func:`hsea_analysis.controllers.drc.law`."""
    dK, dB = estimator_rates(x, fe[0], c[KHAT], c[BHAT], P)
    xr, xr1, _, _ = reference_position(r, c[KHAT], P)
    w, e = position_pid(x, c[INTEG], xr, xr1, P)
    cdot[XP] = 0.0
    cdot[VP] = 0.0
    cdot[INTEG] = e
    cdot[KHAT] = dK
    cdot[BHAT] = dB
    return w
