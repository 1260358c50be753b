"""The force reference F_r(t) of Fig. 3: a septic ramp from 0 to F_max with three continuous derivatives."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..params import Reference
from .layout import F_MAX, NP, REF_A, REF_F0, REF_KIND, REF_T, REF_W_OR_T0, T_RISE, T_START

__all__ = ["REF_KINDS", "REF_PAPER", "REF_SINE", "REF_STEP", "force_reference", "reference",
           "reference_samples", "septic", "set_reference", "sine"]

#: Reference kinds of the packed slot ``ref_kind``: a sine ``F0 + a sin(w t)``, a septic step
#: of ``a`` from ``F0`` at ``t0`` over ``T``, the paper's ramp (the default of ``pack``).
REF_KINDS = ("sine", "step", "paper")
REF_SINE, REF_STEP, REF_PAPER = range(3)

# Septic smoothstep s(tau) = 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7: s(0)=0, s(1)=1 and
# the first three derivatives vanish at both ends, so F_r is C^3 as section 4.1.2 requires.
# One implementation, :func:`septic` (compiled); :func:`force_reference` evaluates it too.


def force_reference(t, ref: Reference, order: int = 3) -> np.ndarray:
    """F_r and its time derivatives up to ``order`` at times ``t``.

    Parameters
    ----------
    t : float or array_like
        Time, s.
    ref : Reference
        Ramp amplitude ``F_max`` [N], start ``t_start`` [s] and duration ``t_rise`` [s].
    order : int
        Highest derivative returned (0-3).

    Returns
    -------
    numpy.ndarray, shape (order + 1, *t.shape)
        Row k is d^k F_r / dt^k in N/s^k: the values the simulator's controllers see, bitwise
        (:func:`septic` through :func:`reference_samples`).

    Examples
    --------
    >>> from hsea_analysis.params import paper_params
    >>> r = paper_params().reference
    >>> float(force_reference(r.t_start + r.t_rise, r)[0])
    100.0
    """
    if order not in (0, 1, 2, 3):
        raise ValueError(f"order must be 0, 1, 2 or 3; got {order!r}")
    t = np.asarray(t, dtype=float)
    P = np.zeros(NP)
    P[REF_KIND] = float(REF_PAPER)
    P[F_MAX], P[T_START], P[T_RISE] = ref.F_max, ref.t_start, ref.t_rise
    out = reference_samples(np.ascontiguousarray(t.ravel()), P)
    return np.ascontiguousarray(out.T[:order + 1]).reshape((order + 1,) + t.shape)


@njit(cache=True, inline="always")
def septic(tau, F0, dF, T, r):
    """Write the septic step ``F0 + dF s(tau)`` and its first three time derivatives into ``r``.

    ``tau = (t - t0) / T`` is the normalised time of a rise of duration ``T`` [s] starting at
    ``t0``; ``s`` is the smoothstep of :func:`force_reference` (0 before, 1 after, C^3).
    """
    if tau <= 0.0:
        r[0] = F0
        r[1] = 0.0
        r[2] = 0.0
        r[3] = 0.0
    elif tau >= 1.0:
        r[0] = F0 + dF
        r[1] = 0.0
        r[2] = 0.0
        r[3] = 0.0
    else:
        t2 = tau * tau
        t3 = t2 * tau
        t4 = t3 * tau
        r[0] = F0 + dF * t4 * (35.0 - 84.0 * tau + 70.0 * t2 - 20.0 * t3)
        r[1] = dF / T * t3 * (140.0 - 420.0 * tau + 420.0 * t2 - 140.0 * t3)
        r[2] = dF / (T * T) * t2 * (420.0 - 1680.0 * tau + 2100.0 * t2 - 840.0 * t3)
        r[3] = dF / (T * T * T) * tau * (840.0 - 5040.0 * tau + 8400.0 * t2 - 4200.0 * t3)
    return r


@njit(cache=True, inline="always")
def sine(t, F0, a, w, r):
    """Write ``F0 + a sin(w t)`` and its first three time derivatives into ``r``."""
    s = math.sin(w * t)
    c = math.cos(w * t)
    r[0] = F0 + a * s
    r[1] = a * w * c
    r[2] = -a * w * w * s
    r[3] = -a * w * w * w * c
    return r


@njit(cache=True, inline="always")
def reference(t, P, r):
    """Write ``F_r`` and its first three derivatives [N, N/s, N/s^2, N/s^3] at ``t`` into ``r``.

    By ``P[ref_kind]`` (:data:`REF_KINDS`): the paper's ramp from 0 to ``F_max`` (Fig. 3, the
    septic step of :func:`septic`), a sine or a septic step of the ``ref_*`` slots.
    """
    kind = P[REF_KIND]
    if kind == 2.0:
        T = P[T_RISE]
        return septic((t - P[T_START]) / T, 0.0, P[F_MAX], T, r)
    if kind == 1.0:
        T = P[REF_T]
        return septic((t - P[REF_W_OR_T0]) / T, P[REF_F0], P[REF_A], T, r)
    return sine(t, P[REF_F0], P[REF_A], P[REF_W_OR_T0], r)


@njit(cache=True)
def reference_samples(t, P):
    """``F_r`` and its first three derivatives (:func:`reference`) at the times ``t``, ``(n, 4)``."""
    out = np.empty((t.shape[0], 4))
    for i in range(t.shape[0]):
        reference(t[i], P, out[i])
    return out


def set_reference(P, kind: int, rp) -> np.ndarray:
    """Copy of the packed vector ``P`` with the reference ``kind`` and parameters ``rp``.

    ``rp = (F0, a, w)`` for :data:`REF_SINE`, ``(F0, dF, t0, T)`` for :data:`REF_STEP`; ignored
    for :data:`REF_PAPER`.
    """
    if kind not in (REF_SINE, REF_STEP, REF_PAPER):
        raise ValueError(f"reference kind must be one of 0, 1, 2 {REF_KINDS}; got {kind!r}")
    rp = np.asarray(rp, float).ravel()[:4]
    P = np.array(P, float)
    P[REF_KIND] = float(kind)
    P[REF_F0:REF_T + 1] = 0.0
    P[REF_F0:REF_F0 + rp.size] = rp
    return P
