"""The plant of eq. (8) in compiled form: state layout, d1 (39), the rate, its fused RK4 step, F_e.

State ``x = (x_load, x_cyl, xdot_load, xdot_cyl, F_1)`` (eq. (8)), units :data:`STATE_UNITS`;
input ``w_p`` (pump speed, rad/s).  Every function takes the packed parameter vector ``P`` of
:func:`hsea_analysis.model.layout.pack`.  ``_f5`` is the one compiled rate of the derived
hydraulics (constants from ``plant_consts``); every path calls it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .hydraulics import hydraulics
from .layout import (
    A1,
    A2,
    B_CYL,
    B_E,
    BETA_P,
    D1_A,
    D1_B,
    D1_C,
    D1_OMEGA,
    D1_ON,
    D1_T0,
    D_P,
    FORM_P,
    K_E,
    K_E_FINAL,
    K_E_RAMP,
    K_S,
    L_P,
    M_CYL,
    M_LOAD,
    T_SWITCH,
    V_A0,
    V_B0,
    X_E,
)

__all__ = ["STATE_NAMES", "STATE_UNITS", "X_LOAD", "X_CYL", "V_LOAD", "V_CYL", "F1",
           "stiffness", "ramp_stiffness", "d1", "d1_table", "plant_rhs", "plant_rhs_d", "plant_consts",
           "derived_consts", "derived_hydraulics", "NPC", "consts_at", "rk4_plant", "measure"]

STATE_NAMES = ("x_load", "x_cyl", "xdot_load", "xdot_cyl", "F_1")
STATE_UNITS = ("m", "m", "m/s", "m/s", "N")
X_LOAD, X_CYL, V_LOAD, V_CYL, F1 = range(5)


@njit(cache=True, inline="always")
def stiffness(t, P):
    """Environment stiffness at ``t`` [N/m]: ``K_e``, or ``K_e_final`` from ``t_switch`` on
    (``K_e_ramp = 0``), or a linear ramp between them over ``K_e_ramp`` seconds from
    ``t_switch``."""
    return ramp_stiffness(t, P[K_E], P[K_E_FINAL], P[T_SWITCH], P[K_E_RAMP])


@njit(cache=True, inline="always")
def ramp_stiffness(t, K0, K1, t_switch, ramp):
    """The stiffness change of :func:`stiffness` from its four values (a step when
    ``ramp <= 0``)."""
    if ramp > 0.0 and t < t_switch + ramp:
        return K0 if t <= t_switch else K0 + (K1 - K0) * ((t - t_switch) / ramp)
    return K1 if t >= t_switch else K0


@njit(cache=True)
def d1(t, P):
    """Disturbance (39) [N/s]."""
    if P[D1_ON] == 0.0:
        return 0.0
    return (P[D1_A] + P[D1_B] * math.exp(-P[D1_C] * (t - P[D1_T0]))) * math.sin(P[D1_OMEGA] * t)


@njit(cache=True)
def plant_rhs(t, x, w, P, out):
    """Eq. (8) with the plant's bulk modulus; same model as the test oracle ``tests/oracles/plant_python.py``."""
    plant_rhs_d(t, x, w, d1(t, P), P, out)


@njit(cache=True)
def plant_rhs_d(t, x, w, dist, P, out):
    """:func:`plant_rhs` with the disturbance value ``dist`` [N/s] given (tabulated by the caller).

    Derived hydraulics (``P[form_p] == 0``): the one compiled rate :func:`_f5`.  The printed
    (3)-(5) hydraulics (``form_p == 1``) are a different model, written here once.
    """
    Ke = stiffness(t, P)
    if P[FORM_P] == 0.0:
        f1, f2, f3, f4, f5 = _f5(x[0], x[1], x[2], x[3], x[4], w, Ke, dist, plant_consts(P))
        out[0] = f1
        out[1] = f2
        out[2] = f3
        out[3] = f4
        out[4] = f5
        return
    a, b, f = hydraulics(x[1], P[BETA_P], P)
    out[0] = x[2]
    out[1] = x[3]
    out[2] = (-P[B_E] * x[2] - Ke * (x[0] - P[X_E]) + P[K_S] * (x[1] - x[0])) / P[M_LOAD]
    out[3] = (-P[B_CYL] * x[3] - P[K_S] * (x[1] - x[0]) + x[4]) / P[M_CYL]
    out[4] = a * w + b * x[3] + f * x[4] + dist


@njit(cache=True, inline="always")
def derived_consts(P):
    """Scalars of the derived-hydraulics rate :func:`_f5` as a tuple (passed by value into the
    hot loops), whatever ``P[form_p]`` says (:func:`plant_consts` checks it)."""
    b = P[BETA_P]
    return (1.0 / P[M_LOAD], 1.0 / P[M_CYL], P[B_CYL], P[K_S], P[B_E], P[X_E], P[V_A0], P[A1],
            P[V_B0], P[A2], b * P[D_P] * P[A1], b * P[D_P] * P[A2], b * P[A1] * P[A1],
            b * P[A2] * P[A2], b * P[L_P])


@njit(cache=True)
def plant_consts(P):
    """:func:`derived_consts` of a parameter set with the derived hydraulics (``form_p == 0``)."""
    if P[FORM_P] != 0.0:
        raise ValueError("the scalar RK4 path implements the derived hydraulics only")
    return derived_consts(P)


#: number of scalars in :func:`derived_consts`
NPC = 15


@njit(cache=True, inline="always")
def consts_at(c, j):
    """The :func:`derived_consts` tuple stored as column ``j`` of ``c`` (shape ``(NPC, m)``)."""
    return (c[0, j], c[1, j], c[2, j], c[3, j], c[4, j], c[5, j], c[6, j], c[7, j], c[8, j],
            c[9, j], c[10, j], c[11, j], c[12, j], c[13, j], c[14, j])


@njit(cache=True, inline="always")
def derived_hydraulics(x2, pc):
    """``(alpha [N/rad], beta [N/m], phi [1/s])`` of eq. (2), derived from chamber continuity,
    at ``x_cyl = x2`` [m] with the plant's bulk modulus; ``pc`` from :func:`derived_consts`."""
    VA0, a1, VB0, a2, ca1, ca2, cb1, cb2, cf = pc[6:]
    iv1 = 1.0 / (VA0 + a1 * x2)
    iv2 = 1.0 / (VB0 - a2 * x2)
    return ca1 * iv1 + ca2 * iv2, -(cb1 * iv1 + cb2 * iv2), -(cf * (iv1 + iv2))


@njit(cache=True, inline="always")
def _f5(x1, x2, x3, x4, x5, w, Ke, dist, pc):
    """Scalar eq. (8), derived hydraulics; ``pc`` from :func:`plant_consts`.

    THE compiled plant rate of the derived form: :func:`plant_rhs_d`, :func:`rk4_plant`, the
    kernel's continuous loop and the struct-of-arrays batch (``sim.kernel_soa._soa_rk4``) call it.
    """
    iml, imc, Bc, Ks, Be, xe = pc[:6]
    alpha, beta, phi = derived_hydraulics(x2, pc)
    fs = Ks * (x2 - x1)
    return (x3, x4, (-Be * x3 - Ke * (x1 - xe) + fs) * iml, (-Bc * x4 - fs + x5) * imc,
            alpha * w + beta * x4 + phi * x5 + dist)


@njit(cache=True)
def rk4_plant(x, w, Ke, h, da, dm, de, pc):
    """One classical RK4 step of the plant with ``w_p`` held and tabulated d1 (start, mid, end)."""
    x1, x2, x3, x4, x5 = x[0], x[1], x[2], x[3], x[4]
    a1, a2, a3, a4, a5 = _f5(x1, x2, x3, x4, x5, w, Ke, da, pc)
    hh = 0.5 * h
    b1, b2, b3, b4, b5 = _f5(x1 + hh * a1, x2 + hh * a2, x3 + hh * a3, x4 + hh * a4,
                             x5 + hh * a5, w, Ke, dm, pc)
    c1, c2, c3, c4, c5 = _f5(x1 + hh * b1, x2 + hh * b2, x3 + hh * b3, x4 + hh * b4,
                             x5 + hh * b5, w, Ke, dm, pc)
    d1_, d2, d3, d4, d5 = _f5(x1 + h * c1, x2 + h * c2, x3 + h * c3, x4 + h * c4, x5 + h * c5,
                              w, Ke, de, pc)
    h6 = h / 6.0
    x[0] = x1 + h6 * (a1 + 2.0 * (b1 + c1) + d1_)
    x[1] = x2 + h6 * (a2 + 2.0 * (b2 + c2) + d2)
    x[2] = x3 + h6 * (a3 + 2.0 * (b3 + c3) + d3)
    x[3] = x4 + h6 * (a4 + 2.0 * (b4 + c4) + d4)
    x[4] = x5 + h6 * (a5 + 2.0 * (b5 + c5) + d5)


@njit(cache=True, inline="always")
def measure(t, x, P, fe):
    """Measured contact force ``F_e = K_e (x_load - x_e) + B_e xdot_load`` [N] and its rate [N/s]."""
    Ke = stiffness(t, P)
    acc = (-P[B_E] * x[2] - Ke * (x[0] - P[X_E]) + P[K_S] * (x[1] - x[0])) / P[M_LOAD]
    fe[0] = Ke * (x[0] - P[X_E]) + P[B_E] * x[2]
    fe[1] = Ke * x[2] + P[B_E] * acc
    return fe


@njit(cache=True)
def d1_table(P, dt, n, substeps):
    """d1 (39) at the RK4 stage times ``t_i = i h / 2``, ``h = dt / substeps`` [N/s].

    Entry ``2 (k substeps + j) + s`` is the start (s=0), middle (1) or end (2) of substep ``j``
    of period ``k``.  The exponential and the sine are advanced by exact geometric/rotation
    recurrences, re-anchored with ``exp``/``sin`` every 256 entries (relative error ~1e-14).
    """
    m = 2 * n * substeps + 1
    out = np.zeros(m)
    if P[D1_ON] == 0.0:
        return out
    hh = 0.5 * dt / substeps
    q = math.exp(-P[D1_C] * hh)
    cw = math.cos(P[D1_OMEGA] * hh)
    sw = math.sin(P[D1_OMEGA] * hh)
    e = 0.0
    sn = 0.0
    cs = 1.0
    for i in range(m):
        if i % 256 == 0:
            t = i * hh
            e = math.exp(-P[D1_C] * (t - P[D1_T0]))
            sn = math.sin(P[D1_OMEGA] * t)
            cs = math.cos(P[D1_OMEGA] * t)
        out[i] = (P[D1_A] + P[D1_B] * e) * sn
        e *= q
        sn, cs = sn * cw + cs * sw, cs * cw - sn * sw
    return out
