"""Force reference of Fig. 3: a ramp from 0 to F_max with three continuous derivatives."""

from __future__ import annotations

import numpy as np

from .params import Reference

__all__ = ["force_reference"]

# Septic smoothstep s(tau) = 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7: s(0)=0, s(1)=1 and
# the first three derivatives vanish at both ends, so F_r is C^3 as section 4.1.2 requires.
_C = np.array([0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0])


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
        Row k is d^k F_r / dt^k in N/s^k.

    Examples
    --------
    >>> from hsea_analysis.params import paper_params
    >>> r = paper_params().reference
    >>> float(force_reference(r.t_start + r.t_rise, r)[0])
    100.0
    """
    t = np.asarray(t, dtype=float)
    tau = np.clip((t - ref.t_start) / ref.t_rise, 0.0, 1.0)
    inside = (t > ref.t_start) & (t < ref.t_start + ref.t_rise)
    out = np.empty((order + 1,) + t.shape)
    coeffs = _C.copy()
    for k in range(order + 1):
        val = np.polyval(coeffs[::-1], tau) * ref.F_max / ref.t_rise ** k
        out[k] = val if k == 0 else np.where(inside, val, 0.0)
        coeffs = np.array([i * coeffs[i] for i in range(1, len(coeffs))] + [0.0])
    return out
