"""The plant of eq. (8) in compiled form: state layout, d1 (39), the rate, its fused RK4 step, F_e.

State ``x = (x_load, x_cyl, xdot_load, xdot_cyl, F_1)`` (eq. (8)), units :data:`STATE_UNITS`;
input ``w_p`` (pump speed, rad/s).  Every function takes the packed parameter vector ``P`` of
:func:`hsea_analysis.model.layout.pack`.  ``_f5`` is the one compiled rate of the derived
hydraulics (``P``'s values as a tuple, ``plant_consts``); every path calls it.  The hydraulic
coefficients are written once, in :mod:`hsea_analysis.model.hydraulics`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.core import cgutils, types
from numba.extending import intrinsic

from .hydraulics import derived, hydraulics
from .layout import (
    B_CYL,
    B_E,
    BETA_P,
    D1_A,
    D1_B,
    D1_C,
    D1_OMEGA,
    D1_ON,
    D1_T0,
    FORM_P,
    K_E,
    K_E_FINAL,
    K_E_RAMP,
    K_S,
    M_CYL,
    M_LOAD,
    NP,
    T_SWITCH,
    X_E,
)

__all__ = ["STATE_NAMES", "STATE_UNITS", "X_LOAD", "X_CYL", "V_LOAD", "V_CYL", "F1",
           "stiffness", "ramp_stiffness", "d1", "d1_table", "plant_rhs", "plant_rhs_d", "plant_consts",
           "derived_consts", "NPC", "consts_at", "rk4_plant", "measure"]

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


@intrinsic
def _fixed_tuple(typingctx, a, j, n):
    """``(a[0], .., a[n-1])`` of a 1-D ``a`` (``j`` unused) or ``(a[0, j], .., a[n-1, j])`` of a
    2-D ``a``, as a tuple of ``n`` (a literal) loads, no array view made.

    numba's own ``to_fixed_tuple`` takes about 1 us a call (measured in a loop over the runs of
    the struct-of-arrays kernel: 100 times slower than the loads).  No bounds check: ``n`` is
    ``NPC`` and the arrays are ``P`` (length ``NP``) or the ``(NPC, m)`` constants.
    """
    if not (isinstance(a, types.Array) and a.ndim in (1, 2) and isinstance(n, types.IntegerLiteral)):
        return None
    size = n.literal_value
    ret = types.UniTuple(a.dtype, size)

    def codegen(context, builder, sig, args):
        aty = sig.args[0]
        arr = context.make_array(aty)(context, builder, args[0])
        jv = context.cast(builder, args[1], sig.args[1], types.intp)
        shape = cgutils.unpack_tuple(builder, arr.shape)
        strides = cgutils.unpack_tuple(builder, arr.strides)
        items = []
        for i in range(size):
            ind = [context.get_constant(types.intp, i)] + ([jv] if aty.ndim == 2 else [])
            ptr = cgutils.get_item_pointer2(context, builder, arr.data, shape, strides, aty.layout, ind)
            items.append(builder.load(ptr))
        return context.make_tuple(builder, ret, items)

    return ret(a, j, n), codegen


@njit(cache=True, inline="always")
def derived_consts(P):
    """The values of ``P`` as a tuple (passed by value into the hot loops, so the rate's constant
    products are hoisted out of them), whatever ``P[form_p]`` says (:func:`plant_consts` checks it)."""
    return _fixed_tuple(P, 0, NPC)


@njit(cache=True)
def plant_consts(P):
    """:func:`derived_consts` of a parameter set with the derived hydraulics (``form_p == 0``)."""
    if P[FORM_P] != 0.0:
        raise ValueError("the scalar RK4 path implements the derived hydraulics only")
    return derived_consts(P)


#: number of scalars in :func:`derived_consts`: every slot of ``P``
NPC = NP


@njit(cache=True, inline="always")
def consts_at(c, j):
    """The :func:`derived_consts` tuple stored as column ``j`` of ``c`` (shape ``(NPC, m)``)."""
    return _fixed_tuple(c, j, NPC)


@njit(cache=True, inline="always")
def _f5(x1, x2, x3, x4, x5, w, Ke, dist, pc):
    """Scalar eq. (8), derived hydraulics; ``pc`` from :func:`plant_consts` (slots of ``P``).

    THE compiled plant rate of the derived form: :func:`plant_rhs_d`, :func:`rk4_plant`, the
    kernel's continuous loop and the struct-of-arrays batch (``sim.kernel_soa._soa_rk4``) call it.
    The coefficients are :func:`hsea_analysis.model.hydraulics.derived`.
    """
    alpha, beta, phi = derived(x2, pc[BETA_P], pc)
    fs = pc[K_S] * (x2 - x1)
    return (x3, x4, (-pc[B_E] * x3 - Ke * (x1 - pc[X_E]) + fs) * (1.0 / pc[M_LOAD]),
            (-pc[B_CYL] * x4 - fs + x5) * (1.0 / pc[M_CYL]), alpha * w + beta * x4 + phi * x5 + dist)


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
