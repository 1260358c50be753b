"""Environment estimator (19)-(22) and the reference position x_r (18)/(28)."""

from __future__ import annotations

from numba import njit

from ..model.hydraulics import series_stiffness
from ..model.layout import ADAPT, GAIN_B, GAIN_K, K_S, X_E

__all__ = ["estimator_rates", "reference_position"]


@njit(cache=True, inline="always")
def estimator_rates(x, F_e, K_e_hat, B_e_hat, P):
    """``(K_e_hat', B_e_hat')`` of the adaptive law (22) [N/(m s), N/m].

    ``theta_hat' = -Gamma^-1 phi (F_e_hat - F_e)`` with ``phi = (x_load - x_e, xdot_load)``,
    ``F_e_hat = K_e_hat phi_1 + B_e_hat phi_2`` (19) and ``Gamma^-1 = diag(gain_K, gain_B)``
    (section 4.3's "[1000, 0; 0, 66]" read as Gamma^-1).  Zero when ``P[adapt] == 0``.
    """
    if P[ADAPT] == 0.0:
        return 0.0, 0.0
    phi1 = x[0] - P[X_E]
    phi2 = x[2]
    err = K_e_hat * phi1 + B_e_hat * phi2 - F_e
    return -P[GAIN_K] * phi1 * err, -P[GAIN_B] * phi2 * err


@njit(cache=True, inline="always")
def reference_position(r, K_e_hat, P):
    """``x_r`` [m] (28) and its first three derivatives, with ``K_es_hat`` frozen over the sample.

    ``x_r = x_e + F_r / K_es_hat``, ``K_es_hat = K_e_hat K_s / (K_e_hat + K_s)`` (29).  The
    estimate's own rate is neglected in the derivatives (quasi-static estimate).
    """
    Kes = series_stiffness(K_e_hat, P[K_S])
    return P[X_E] + r[0] / Kes, r[1] / Kes, r[2] / Kes, r[3] / Kes
