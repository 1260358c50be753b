"""Impedance model (26)/(35): the 2-state filter x_p = E / Z_t(s), Z_t = M_t s^2 + B_t s + K_t."""

from __future__ import annotations

from numba import njit

from ..model.layout import B_T, K_S, K_T, M_T

__all__ = ["force_error", "impedance_rates"]


@njit(cache=True, inline="always")
def force_error(x, r, P):
    """``E = F_r - F_s`` [N] (25) and ``E' = F_r' - K_s (x4 - x3)`` [N/s], ``F_s = K_s (x2 - x1)``."""
    E = r[0] - P[K_S] * (x[1] - x[0])
    Edot = r[1] - P[K_S] * (x[3] - x[2])
    return E, Edot


@njit(cache=True, inline="always")
def impedance_rates(E, Edot, x_p, v_p, P):
    """Derivatives ``(x_p', x_p'', x_p''')`` of the impedance output for state ``(x_p, v_p)``.

    Parameters
    ----------
    E, Edot : float
        Force error [N] and its rate [N/s].
    x_p, v_p : float
        Filter state: position perturbation [m] and its rate [m/s].
    P : numpy.ndarray
        Packed parameters (``M_t`` [kg], ``B_t`` [N s/m], ``K_t`` [N/m]).

    Notes
    -----
    Eq. (26) with (35): ``M_t x_p'' + B_t x_p' + K_t x_p = E``; ``x_p'''`` differentiates it once
    more with ``E'`` from the measured velocities, which the DRC needs for ``x_c'''``.
    """
    xp2 = (E - P[B_T] * v_p - P[K_T] * x_p) / P[M_T]
    xp3 = (Edot - P[B_T] * xp2 - P[K_T] * v_p) / P[M_T]
    return v_p, xp2, xp3
