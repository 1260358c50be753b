"""C3: direct force PID (38) on the measured contact force F_e."""

from __future__ import annotations

from numba import njit

from ..model.layout import BHAT, INTEG, KD3, KHAT, KI3, KP3, SIGN3, VP, XP
from .adaptive import estimator_rates

__all__ = ["law"]


@njit(cache=True, inline="always")
def law(t, x, c, r, fe, P, cdot):
    """C3 pump speed ``w_p = sign (kp e + ki int e + kd e')`` [rad/s], ``e = F_e - F_r`` (38).

    ``sign = +1`` is the printed law, ``-1`` the stabilising one; ``e'`` uses the measured
    ``F_e'`` (``fe[1]``).  Same call shape as :func:`hsea_analysis.controllers.drc.law`.
    """
    dK, dB = estimator_rates(x, fe[0], c[KHAT], c[BHAT], P)
    e = fe[0] - r[0]
    ed = fe[1] - r[1]
    w = P[SIGN3] * (P[KP3] * e + P[KI3] * c[INTEG] + P[KD3] * ed)
    cdot[XP] = 0.0
    cdot[VP] = 0.0
    cdot[INTEG] = e
    cdot[KHAT] = dK
    cdot[BHAT] = dB
    return w
