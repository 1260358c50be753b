"""C1: direct robust control (DRC) by backstepping, eqs. (9)-(13), with the impedance outer loop.

``law(t, x, c, r, fe, P, cdot) -> w_p`` is the call shape of every control law:

* ``t`` time [s]; ``x`` plant state (``hsea_analysis.model.plant.STATE_NAMES``); ``c`` controller state
  (``model.layout.CTRL_STATE_NAMES``); ``r`` = ``(F_r, F_r', F_r'', F_r''')``; ``fe`` = measured
  ``(F_e [N], F_e' [N/s])``; ``P`` packed parameters (:func:`~hsea_analysis.model.layout.pack`);
* writes the controller-state rates into ``cdot`` and returns the pump speed ``w_p`` [rad/s].

The controller uses **its own** bulk modulus ``P[beta_c]`` (section 4.1.2), the plant ``P[beta_p]``.
"""

from __future__ import annotations

from numba import njit

from ..model.hydraulics import hydraulics, series_stiffness
from ..model.layout import (
    B_CYL,
    B_T,
    BETA_C,
    BHAT,
    DRC_ROBUST,
    DRC_VARIANT,
    INTEG,
    K1,
    K2,
    K3,
    K3S2,
    K_S,
    K_T,
    KHAT,
    M_CYL,
    M_T,
    VP,
    X_E,
    XP,
)
from . import _drc_generated as _g
from .adaptive import estimator_rates
from .impedance import force_error, impedance_rates

__all__ = ["law", "drc_terms", "robust_gain"]

_consistent = njit(cache=True)(_g.drc_terms_consistent)
_backstepping = njit(cache=True)(_g.drc_terms_backstepping)
_printed = njit(cache=True)(_g.drc_terms_printed)


@njit(cache=True, inline="always")
def drc_terms(x, xp, vp, r, Kes, P):
    """``(z1, z2, x5eq, xdot5eq)`` of (9)-(11) for the variant in ``P[drc_variant]``.

    ``xdot_4eq`` and ``xdot_5eq`` are the sympy-generated exact derivatives
    (:mod:`hsea_analysis.controllers._codegen`).
    """
    v = P[DRC_VARIANT]
    if v == 0.0:
        return _consistent(x[0], x[1], x[2], x[3], x[4], xp, vp, r[0], r[1], r[2], r[3], Kes,
                           P[X_E], P[M_CYL], P[B_CYL], P[K_S], P[M_T], P[B_T], P[K_T], P[K1],
                           P[K2])
    if v == 1.0:
        return _backstepping(x[0], x[1], x[2], x[3], x[4], xp, vp, r[0], r[1], r[2], r[3], Kes,
                             P[X_E], P[M_CYL], P[B_CYL], P[K_S], P[M_T], P[B_T], P[K_T], P[K1],
                             P[K2])
    return _printed(x[0], x[1], x[2], x[3], x[4], xp, vp, r[0], r[1], r[2], r[3], Kes,
                    P[X_E], P[M_CYL], P[B_CYL], P[K_S], P[M_T], P[B_T], P[K_T], P[K1], P[K2])


@njit(cache=True, inline="always")
def robust_gain(P):
    """Robust gain ``k_s2`` in ``w_s2 = -k_s2 z3`` [1/s]: ``|k3s2|`` (corrected) or ``k3s2`` (printed)."""
    if P[DRC_ROBUST] == 0.0:
        return abs(P[K3S2])
    return P[K3S2]


@njit(cache=True, inline="always")
def law(t, x, c, r, fe, P, cdot):
    """C1 pump speed ``w_p`` [rad/s], eq. (13); writes ``cdot``.

    Notes
    -----
    ``w_p = (w_a + w_s1 + w_s2) / alpha_c`` with ``w_a = -beta_c x4 - phi_c x5 + xdot_5eq``
    (``- z2 / m_cyl`` for the backstepping variant), ``w_s1 = -k3 z3``, ``w_s2 = -k_s2 z3``,
    ``z3 = x5 - x5eq``; ``(alpha_c, beta_c, phi_c)`` from the controller's bulk modulus.
    """
    xp = c[XP]
    vp = c[VP]
    E, Edot = force_error(x, r, P)
    xp1, xp2, xp3 = impedance_rates(E, Edot, xp, vp, P)
    dK, dB = estimator_rates(x, fe[0], c[KHAT], c[BHAT], P)
    Kes = series_stiffness(c[KHAT], P[K_S])
    z1, z2, x5eq, xdot5eq = drc_terms(x, xp, vp, r, Kes, P)
    alpha, beta, phi = hydraulics(x[1], P[BETA_C], P)
    z3 = x[4] - x5eq
    wa = -beta * x[3] - phi * x[4] + xdot5eq
    if P[DRC_VARIANT] == 1.0:
        wa -= z2 / P[M_CYL]
    w = (wa - P[K3] * z3 - robust_gain(P) * z3) / alpha
    # stores last: a store into cdot may alias P, x or c and would force their reloads
    cdot[XP] = xp1
    cdot[VP] = xp2
    cdot[INTEG] = 0.0
    cdot[KHAT] = dK
    cdot[BHAT] = dB
    return w
