"""Batched SISO LTI systems, rational and state-space: frequency responses, poles, conversion."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = [
    "RationalBatch",
    "StateSpaceBatch",
]


def _horner(c: np.ndarray, s: np.ndarray, deriv: bool = False):
    """Evaluate polynomials ``c`` (rows, highest power first) at ``s`` (rows, points).

    Returns ``p`` and, with ``deriv``, ``dp/ds``.
    """
    p = np.zeros(s.shape, dtype=complex) + c[:, :1]
    dp = np.zeros(s.shape, dtype=complex)
    for k in range(1, c.shape[1]):
        if deriv:
            dp = dp * s + p
        p = p * s + c[:, k:k + 1]
    return (p, dp) if deriv else p


@njit(cache=True)
def _rational_jw_kernel(num, den, w, rows, deriv, h, dh):  # pragma: no cover - compiled
    """``h = num(jw)/den(jw)`` (and ``dh/dw``) by complex Horner; ``rows[i]`` picks the
    coefficient row of ``w[i, :]``."""
    n, m = w.shape
    pn = num.shape[1]
    pd = den.shape[1]
    for i in range(n):
        r = rows[i]
        for k in range(m):
            s = 1j * w[i, k]
            N = num[r, 0] + 0j
            dN = 0j
            for c in range(1, pn):
                if deriv:
                    dN = dN * s + N
                N = N * s + num[r, c]
            D = den[r, 0] + 0j
            dD = 0j
            for c in range(1, pd):
                if deriv:
                    dD = dD * s + D
                D = D * s + den[r, c]
            if D == 0:
                # a pole exactly on the j-omega axis (e.g. an undamped environment, B_e = 0):
                # the response is unbounded there, as numpy's N/0 would give; the margin
                # searches skip non-finite samples
                h[i, k] = complex(math.nan, math.nan)
                if deriv:
                    dh[i, k] = complex(math.nan, math.nan)
                continue
            h[i, k] = N / D
            if deriv:
                dh[i, k] = 1j * (dN * D - N * dD) / (D * D)


def _rational_jw(num, den, w, rows, deriv):
    """Continuous-time response of a rational batch through :func:`_rational_jw_kernel`."""
    w = np.ascontiguousarray(w, dtype=float)
    h = np.empty(w.shape, complex)
    dh = np.empty(w.shape if deriv else (1, 1), complex)
    _rational_jw_kernel(np.ascontiguousarray(num, float), np.ascontiguousarray(den, float), w,
                        np.ascontiguousarray(rows, np.int64), deriv, h, dh)
    return h, (dh if deriv else None)


def _roots(c: np.ndarray) -> np.ndarray:
    """Roots of each row of ``c`` by companion eigenvalues, shape (n, columns - 1).

    Leading zeros of a row lower its degree (a batch may mix degrees); the missing roots
    of a lower-degree row are ``nan``.  Each row's roots depend on that row only.
    """
    c = np.atleast_2d(np.asarray(c, dtype=float))
    n, d1 = c.shape
    nz = c != 0
    lead = np.argmax(nz, axis=1)
    deg = np.where(nz.any(axis=1), d1 - 1 - lead, 0)
    out = np.full((n, max(d1 - 1, 0)), np.nan + 0j)
    for d in np.unique(deg[deg > 0]):
        rows = np.nonzero(deg == d)[0]
        cc = c[rows[:, None], lead[rows, None] + np.arange(d + 1)]
        comp = np.zeros((rows.size, d, d))
        comp[:, 0, :] = -cc[:, 1:] / cc[:, :1]
        if d > 1:
            comp[:, np.arange(1, d), np.arange(d - 1)] = 1.0
        out[rows, :d] = np.linalg.eigvals(comp)
    return out


@dataclass(frozen=True)
class RationalBatch:
    """A batch of SISO transfer functions ``num(s)/den(s)`` (or of ``z`` when ``dt``).

    Attributes
    ----------
    num, den : ndarray, shape (n, p+1) and (n, q+1)
        Coefficients, highest power first, one row per parameter point.
    dt : float or None
        Sample time in s for a discrete-time batch; ``None`` for continuous time.
    engine : {"numba", "numpy"}
        How continuous-time responses are evaluated: a compiled Horner kernel
        (default) or numpy array Horner; both give the same numbers to rounding.
    """

    num: np.ndarray
    den: np.ndarray
    dt: float | None = None
    engine: str = "numba"

    def __post_init__(self):
        if self.engine not in ("numba", "numpy"):
            raise ValueError(f"engine must be 'numba' or 'numpy'; got {self.engine!r}")

    @classmethod
    def stack(cls, nums, dens, dt: float | None = None) -> RationalBatch:
        """Batch of ``num_i/den_i`` of any degrees (highest power first), zero-padded on the left."""
        def pad(rows):
            rows = [np.atleast_1d(np.asarray(r, float)) for r in rows]
            w = max(r.size for r in rows)
            return np.array([np.concatenate([np.zeros(w - r.size), r]) for r in rows])
        return cls(pad(nums), pad(dens), dt)

    @property
    def n(self) -> int:
        return self.den.shape[0]

    def _var(self, w):
        """The transform variable at ``w`` and its derivative d/dw."""
        if self.dt is None:
            return 1j * w, 1j * np.ones_like(w)
        z = np.exp(1j * w * self.dt)
        return z, 1j * self.dt * z

    def response(self, w: np.ndarray, rows: np.ndarray | None = None, deriv: bool = False):
        """Frequency response at ``w`` [rad/s]; ``w`` shape (n, m), or (k,) with ``rows``.

        With ``deriv`` also returns ``dH/dw``.
        """
        w = np.asarray(w, dtype=float)
        flat = w.ndim == 1
        if flat:
            w = w[:, None]
        if self.dt is None and self.engine == "numba":
            idx = np.arange(self.n) if rows is None else np.asarray(rows)
            h, dh = _rational_jw(self.num, self.den, w, idx, deriv)
            if not deriv:
                return h[:, 0] if flat else h
            return (h[:, 0], dh[:, 0]) if flat else (h, dh)
        num, den = (self.num, self.den) if rows is None else (self.num[rows], self.den[rows])
        s, ds = self._var(w)
        N, dN = _horner(num, s, True) if deriv else (_horner(num, s), None)
        D, dD = _horner(den, s, True) if deriv else (_horner(den, s), None)
        if deriv:
            dN, dD = dN * ds, dD * ds
        with np.errstate(all="ignore"):
            h = N / D
            if not deriv:
                return h[:, 0] if flat else h
            dh = (dN * D - N * dD) / D ** 2
        return (h[:, 0], dh[:, 0]) if flat else (h, dh)

    def roots_for_grid(self) -> np.ndarray:
        """Poles and zeros (rows, k) in the s-plane, used to place grid points."""
        r = np.concatenate([_roots(self.num), _roots(self.den)], axis=1)
        if self.dt is not None:
            with np.errstate(all="ignore"):
                r = np.log(r.astype(complex)) / self.dt
        return r

    def asymptotic_crossings(self) -> np.ndarray:
        """Frequencies [rad/s] where the low- and high-frequency asymptotes of ``|H|`` equal 1.

        ``H ~ (n_k/d_j) s^(k-j)`` below every break frequency and
        ``(n_p/d_q) s^(p-q)`` above; gain crossovers can lie beyond the poles and
        zeros when these gains are large, so the search grid must reach them.
        """
        if self.dt is not None:
            return np.zeros(0)
        out = []
        for pick in (_lowest, _highest):
            kn, cn = pick(self.num)
            kd, cd = pick(self.den)
            r = kn - kd
            with np.errstate(all="ignore"):
                w = np.abs(cn / cd) ** (-1.0 / np.where(r != 0, r, 1))
            out.append(np.where((r != 0) & (cn != 0), w, np.nan))
        return np.concatenate(out)

    def to_control(self, i: int):
        """Row ``i`` as a :class:`control.TransferFunction` (for cross-checks)."""
        import control as ct

        num = np.trim_zeros(self.num[i], "f")
        return ct.tf(num if num.size else [0.0], np.trim_zeros(self.den[i], "f"),
                     *(() if self.dt is None else (self.dt,)))


def _lowest(c: np.ndarray):
    """Power and coefficient of the lowest non-zero term of each row."""
    d = c.shape[1] - 1
    nz = c != 0
    j = d - np.argmax(nz[:, ::-1], axis=1)  # column of lowest non-zero power
    return d - j, c[np.arange(c.shape[0]), j]


def _highest(c: np.ndarray):
    """Power and coefficient of the highest non-zero term of each row."""
    d = c.shape[1] - 1
    j = np.argmax(c != 0, axis=1)
    return d - j, c[np.arange(c.shape[0]), j]


def _trim(c: np.ndarray) -> np.ndarray:
    """Drop leading columns that are zero in every row."""
    nz = np.nonzero(np.any(c != 0, axis=0))[0]
    return c[:, nz[0]:] if nz.size else c[:, -1:]


def _solve_or_nan(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Batched ``solve(M, b)``; where ``M`` is singular (``s`` exactly at an eigenvalue on the
    j-omega axis or the unit circle, e.g. an undamped environment) the result is ``nan``."""
    try:
        return np.linalg.solve(M, b)
    except np.linalg.LinAlgError:
        pass
    shape = M.shape[:-2]
    Mf = M.reshape((-1,) + M.shape[-2:])
    bf = np.broadcast_to(b, shape + b.shape[-2:]).reshape((-1,) + b.shape[-2:])
    out = np.full(bf.shape, np.nan + 0j)
    for i in range(Mf.shape[0]):
        try:
            out[i] = np.linalg.solve(Mf[i], bf[i])
        except np.linalg.LinAlgError:
            continue
    return out.reshape(shape + b.shape[-2:])


@dataclass(frozen=True)
class StateSpaceBatch:
    """A batch of SISO state-space models ``(A, B, C, D)``, continuous or discrete.

    Attributes
    ----------
    A : ndarray, shape (n, k, k)
    B : ndarray, shape (n, k, 1)
    C : ndarray, shape (n, 1, k)
    D : ndarray, shape (n, 1, 1)
    dt : float or None
        Sample time in s, ``None`` for continuous time.
    order : ndarray of int, optional
        Number of states of each row when the batch mixes orders (:meth:`stack`): row ``i``
        is its leading ``order[i]`` states; the others are decoupled padding (``B = C = 0``).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float | None = None
    order: np.ndarray | None = None

    @classmethod
    def stack(cls, systems, dt: float | None = None) -> StateSpaceBatch:
        """Batch of ``(A, B, C, D)`` SISO models of any orders, padded with decoupled states.

        The padding has ``B = C = 0`` and eigenvalue -1 (continuous) or 0 (discrete), which
        is never on the j-omega axis or the unit circle, so the responses are the models'.
        """
        mats = [[np.atleast_2d(np.asarray(x, float)) for x in sysm] for sysm in systems]
        order = np.array([m[0].shape[0] if m[0].size else 0 for m in mats])
        k = max(int(order.max()), 1)
        n = len(mats)
        A = np.zeros((n, k, k))
        A[:, np.arange(k), np.arange(k)] = -1.0 if dt is None else 0.0
        B, C, D = np.zeros((n, k, 1)), np.zeros((n, 1, k)), np.zeros((n, 1, 1))
        for i, (a, b, c, d) in enumerate(mats):
            q = order[i]
            A[i, :q, :q] = a.reshape(q, q)
            B[i, :q] = b.reshape(q, 1)
            C[i, :, :q] = c.reshape(1, q)
            D[i] = d.reshape(1, 1)
        return cls(A, B, C, D, dt, order)

    @property
    def n(self) -> int:
        return self.A.shape[0]

    def response(self, w: np.ndarray, rows: np.ndarray | None = None, deriv: bool = False):
        """Frequency response ``C (sI - A)^-1 B + D`` at ``w`` [rad/s] (and ``dH/dw``)."""
        A, B, C, D = ((self.A, self.B, self.C, self.D) if rows is None else
                      (self.A[rows], self.B[rows], self.C[rows], self.D[rows]))
        w = np.asarray(w, dtype=float)
        flat = w.ndim == 1
        if flat:
            w = w[:, None]
        if self.dt is None:
            s, ds = 1j * w, 1j * np.ones_like(w)
        else:
            s = np.exp(1j * w * self.dt)
            ds = 1j * self.dt * s
        k = A.shape[-1]
        M = s[..., None, None] * np.eye(k) - A[:, None]
        X = _solve_or_nan(M, np.broadcast_to(B[:, None], M.shape[:-1] + (1,)))
        h = (C[:, None] @ X)[..., 0, 0] + D[:, None, 0, 0]
        if not deriv:
            return h[:, 0] if flat else h
        Y = _solve_or_nan(M, X)
        dh = -(C[:, None] @ Y)[..., 0, 0] * ds
        return (h[:, 0], dh[:, 0]) if flat else (h, dh)

    def roots_for_grid(self) -> np.ndarray:
        """Open- and closed-loop eigenvalues in the s-plane, used to place grid points
        (``nan`` for the padding states of a mixed-order batch)."""
        with np.errstate(all="ignore"):
            Acl = self.A - self.B @ self.C / (1.0 + self.D)
        k = self.A.shape[-1]
        order = np.full(self.n, k) if self.order is None else np.asarray(self.order)
        lam = np.full((self.n, 2 * k), np.nan + 0j)
        for q in np.unique(order[order > 0]):
            rows = np.nonzero(order == q)[0]
            lam[rows, :q] = np.linalg.eigvals(self.A[rows, :q, :q])
            lam[rows, k:k + q] = np.linalg.eigvals(Acl[rows, :q, :q])
        if self.dt is not None:
            with np.errstate(all="ignore"):
                lam = np.log(lam.astype(complex)) / self.dt
        return lam

    def closed_loop_A(self) -> np.ndarray:
        """State matrix of the unity negative-feedback loop ``u = r - y``."""
        return self.A - self.B @ self.C / (1.0 + self.D)

    def to_control(self, i: int):
        """Row ``i`` as a :class:`control.StateSpace` (for cross-checks)."""
        import control as ct

        return ct.ss(self.A[i], self.B[i], self.C[i], self.D[i],
                     *(() if self.dt is None else (self.dt,)))
