"""Compiled helpers shared by the control laws: the controller's hydraulic model and F_r(t)."""

from __future__ import annotations


from numba import njit

from ._layout import A1, A2, F_MAX, FORM_P, K_S, L_P, T_RISE, T_START, V_A0, V_B0, D_P

__all__ = ["hydraulics", "reference", "series_stiffness"]


@njit(cache=True, inline="always")
def hydraulics(x_cyl, beta, P):
    """``(alpha [N/rad], beta [N/m], phi [1/s])`` of eq. (2) at ``x_cyl`` [m] for bulk modulus ``beta``.

    Same formulas as :func:`hsea_analysis.plant.hydraulic_coefficients`: derived from chamber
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
def reference(t, P, r):
    """Write ``F_r`` and its first three derivatives [N, N/s, N/s^2, N/s^3] at ``t`` into ``r``.

    The septic smoothstep of :func:`hsea_analysis.reference.force_reference` (Fig. 3).
    """
    T = P[T_RISE]
    tau = (t - P[T_START]) / T
    F = P[F_MAX]
    if tau <= 0.0:
        r[0] = 0.0
        r[1] = 0.0
        r[2] = 0.0
        r[3] = 0.0
    elif tau >= 1.0:
        r[0] = F
        r[1] = 0.0
        r[2] = 0.0
        r[3] = 0.0
    else:
        t2 = tau * tau
        t3 = t2 * tau
        t4 = t3 * tau
        r[0] = F * t4 * (35.0 - 84.0 * tau + 70.0 * t2 - 20.0 * t3)
        r[1] = F / T * t3 * (140.0 - 420.0 * tau + 420.0 * t2 - 140.0 * t3)
        r[2] = F / (T * T) * t2 * (420.0 - 1680.0 * tau + 2100.0 * t2 - 840.0 * t3)
        r[3] = F / (T * T * T) * tau * (840.0 - 5040.0 * tau + 8400.0 * t2 - 4200.0 * t3)
    return r


@njit(cache=True, inline="always")
def series_stiffness(K_e_hat, P):
    """``K_es_hat = K_e_hat K_s / (K_e_hat + K_s)`` [N/m], eq. (29) with the estimate."""
    return K_e_hat * P[K_S] / (K_e_hat + P[K_S])
