"""Batched polynomials of the loop: products and sums, bandwidth, closed-loop poles, Routh."""

from __future__ import annotations

import numpy as np

from ..linear.systems import RationalBatch, StateSpaceBatch, _roots, _trim
from .stability_margins import _bisect, _dc_response, _grid

__all__ = [
    "bandwidth",
    "closed_loop_poles",
    "routh_first_column",
    "routh_stable",
]


def _polymul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise product of two batches of polynomials (highest power first)."""
    a = np.atleast_2d(a)
    b = np.atleast_2d(b)
    n = max(a.shape[0], b.shape[0])
    out = np.zeros((n, a.shape[1] + b.shape[1] - 1))
    for i in range(a.shape[1]):
        out[:, i:i + b.shape[1]] += a[:, i:i + 1] * b
    return out


def _polyadd(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise sum of two batches of polynomials, aligned at the constant term."""
    a = np.atleast_2d(a)
    b = np.atleast_2d(b)
    w = max(a.shape[1], b.shape[1])
    n = max(a.shape[0], b.shape[0])
    out = np.zeros((n, w))
    out[:, w - a.shape[1]:] += a
    out[:, w - b.shape[1]:] += b
    return out



def bandwidth(batch: RationalBatch | StateSpaceBatch, dbdrop: float = -3.0,
              grid: np.ndarray | None = None) -> np.ndarray:
    """First frequency [rad/s] where ``|H|`` falls ``dbdrop`` dB below ``|H(0)|`` (per row).

    Same definition as :func:`control.bandwidth`: ``nan`` for an infinite DC gain,
    ``inf`` when the gain never drops that far.
    """
    if not dbdrop < 0:
        raise ValueError(f"dbdrop must be a negative number of dB; got {dbdrop!r}")
    n = batch.n
    g = _grid(batch) if grid is None else grid
    H = batch.response(g)
    dc = np.abs(_dc_response(batch))
    lvl = dc * 10 ** (dbdrop / 20)
    f = np.abs(H) - lvl[:, None]
    below = f < 0
    first = np.argmax(below, axis=1)
    has = below[np.arange(n), first] & (first > 0) & np.isfinite(dc)
    out = np.full(n, np.inf)
    out[~np.isfinite(dc)] = np.nan
    rows = np.nonzero(has)[0]
    j = first[rows]
    wb = _bisect(lambda rr, w: np.abs(batch.response(w, rows=rr)) - lvl[rr], rows,
                 g[rows, j - 1], g[rows, j], f[rows, j - 1])
    out[rows] = wb
    return out


# ============================================================================ poles and Routh


def closed_loop_poles(char: np.ndarray) -> np.ndarray:
    """Roots of each characteristic polynomial row (companion-matrix eigenvalues)."""
    return _roots(_trim(np.atleast_2d(char)))


# Poles within this relative distance of the j-omega axis (or the unit circle) count as on it:
# marginal stability (an undamped mode, e.g. B_e = 0) is reported as not asymptotically stable,
# as python-control's margins treat poles on the axis, rather than decided by rounding.
_AXIS_RTOL = 1e-13


def _asymptotically_stable(poles: np.ndarray, dt: float | None = None) -> np.ndarray:
    """Per row: every pole strictly inside the left half plane (unit disc for ``dt``),
    by more than :data:`_AXIS_RTOL` relative to the pole's magnitude (or to 1)."""
    poles = np.atleast_2d(poles)
    if dt is None:
        scale = np.maximum(np.abs(poles), 1e-300)
        return np.all(poles.real < -_AXIS_RTOL * scale, axis=1)
    return np.all(np.abs(poles) < 1.0 - _AXIS_RTOL, axis=1)


def _dominant(poles: np.ndarray, dt: float | None = None):
    """Max real part (s-plane), damping and natural frequency of the dominant pole or pair."""
    with np.errstate(all="ignore"):  # z = 0 maps to s = -inf; s = 0 and s = -inf are handled
        s = poles if dt is None else np.log(poles.astype(complex)) / dt
        i = np.argmax(s.real, axis=1)
        p = s[np.arange(s.shape[0]), i]
        wn = np.abs(p)
        zeta = _damping(p)
        zmin = np.min(_damping(s), axis=1)
    return s.real.max(axis=1), zeta, wn, zmin


def _damping(s: np.ndarray) -> np.ndarray:
    """Damping ratio ``-Re s / |s|`` of each pole: 1 at ``s = 0`` and at ``Re s = -inf`` (a
    discrete pole at z = 0), where the ratio is 0/0 or inf/inf."""
    return np.where((np.abs(s) > 0) & ~np.isneginf(s.real), -s.real / np.abs(s), 1.0)


def routh_first_column(char: np.ndarray) -> np.ndarray:
    """First column of the Routh array of each row of ``char`` (highest power first).

    Parameters
    ----------
    char : ndarray, shape (n, d+1)

    Returns
    -------
    ndarray, shape (n, d+1)
        The polynomial is Hurwitz iff every entry has the sign of the leading
        coefficient.  A zero pivot (a marginal case) propagates ``nan``/``inf``,
        which :func:`routh_stable` treats as not stable.
    """
    c = np.atleast_2d(np.asarray(char, float))
    n, d1 = c.shape
    width = (d1 + 1) // 2
    r0 = np.zeros((n, width + 1))
    r1 = np.zeros((n, width + 1))
    r0[:, :len(range(0, d1, 2))] = c[:, 0::2]
    r1[:, :len(range(1, d1, 2))] = c[:, 1::2]
    col = [r0[:, 0], r1[:, 0]]
    with np.errstate(all="ignore"):
        for _ in range(d1 - 2):
            r2 = np.zeros_like(r0)
            r2[:, :-1] = (r1[:, :1] * r0[:, 1:] - r0[:, :1] * r1[:, 1:]) / r1[:, :1]
            col.append(r2[:, 0])
            r0, r1 = r1, r2
    return np.stack(col[:d1], axis=1)


def routh_stable(char: np.ndarray) -> np.ndarray:
    """Routh-Hurwitz verdict per row: all first-column entries of one strict sign."""
    col = routh_first_column(char)
    sgn = np.sign(col[:, :1])
    return np.all(np.isfinite(col) & (col * sgn > 0), axis=1)
