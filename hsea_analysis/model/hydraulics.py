"""The hydraulic coefficients alpha, beta, phi of eq. (2) and the series stiffness K_es (29), compiled."""

from __future__ import annotations

from numba import njit

from .layout import A1, A2, D_P, FORM_P, L_P, V_A0, V_B0

__all__ = ["hydraulics", "series_stiffness"]


@njit(cache=True, inline="always")
def hydraulics(x_cyl, beta, P):
    """``(alpha [N/rad], beta [N/m], phi [1/s])`` of eq. (2) at ``x_cyl`` [m] for bulk modulus ``beta``.

    Same formulas as the test oracle ``tests/oracles/plant_python.py``: derived from chamber
    continuity when ``P[form_p] == 0``, the printed (3)-(5) otherwise.
    """
    V1 = P[V_A0] + P[A1] * x_cyl
    V2 = P[V_B0] - P[A2] * x_cyl
    if P[FORM_P] == 0.0:
        iv1 = 1.0 / V1
        iv2 = 1.0 / V2
        a = beta * P[D_P] * (P[A1] * iv1 + P[A2] * iv2)
        b = -beta * (P[A1] * P[A1] * iv1 + P[A2] * P[A2] * iv2)
        f = -beta * P[L_P] * (iv1 + iv2)
    else:
        a = (V1 / P[A1] + V2 / P[A2]) * beta * P[D_P]
        b = (P[A1] * P[A1] / V1 + P[A2] * P[A2] / V2) * beta
        f = (1.0 / V1 + 1.0 / V2) * P[L_P] * beta
    return a, b, f


@njit(cache=True, inline="always")
def series_stiffness(K_e, K_s):
    """``K_es = K_e K_s / (K_e + K_s)`` [N/m], eq. (29) (the controller passes its estimate ``K_e_hat``)."""
    return K_e * K_s / (K_e + K_s)
