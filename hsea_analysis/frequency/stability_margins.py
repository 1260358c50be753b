"""Stability margins of batched loop gains (python-control's definitions): grids, crossovers."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..linear.systems import RationalBatch, StateSpaceBatch, _highest, _horner, _lowest

__all__ = [
    "Margins",
    "margins",
]


# Refinement of a bracketed root or extremum, in log(omega): a few bisections to
# isolate it, then Illinois regula-falsi steps (superlinear); 4 + 14 steps reach
# the double-precision spacing from a bracket of one grid cell.
_BISECT_STEPS = 4
_ILLINOIS_STEPS = 14


# ============================================================================ grids and root search


#: relative spacing below which two grid points count as one (far below the 1e-9 of the points
#: placed beside a j-omega-axis pole or zero)
_TWIN = 1e-12


def _grid(batch, base_points_per_decade: int = 30) -> np.ndarray:
    """Per-row sorted frequency grid [rad/s], shape (n, m), padded on the right with ``nan``.

    Each row's grid depends on that row only: a log-spaced base grid spanning its break
    frequencies (and its asymptotic gain crossovers), plus, for every pole and zero, points
    at its natural frequency and at +-(0.25, 0.5, 1, 2, 4) times its real part, so that
    lightly damped resonances narrower than the base spacing are not stepped over.
    """
    r = batch.roots_for_grid()
    n = batch.n
    mag = np.abs(r)
    ok = np.isfinite(mag) & (mag > 0)
    has = ok.any(axis=1)
    lo = np.where(has, np.min(np.where(ok, mag, np.inf), axis=1) / 1e2, 1e-3)
    hi = np.where(has, np.max(np.where(ok, mag, 0.0), axis=1) * 1e2, 1e3)
    asym = getattr(batch, "asymptotic_crossings", None)
    wa = np.zeros(0) if asym is None else asym()
    if wa.size:
        wa = wa.reshape(-1, n)
        wok = np.isfinite(wa) & (wa > 0)
        lo = np.minimum(lo, np.min(np.where(wok, wa, np.inf), axis=0) / 10)
        hi = np.maximum(hi, np.max(np.where(wok, wa, 0.0), axis=0) * 10)
    if batch.dt is not None:
        nyq = math.pi / batch.dt
        hi = np.full(n, nyq * (1 - 1e-12))
        lo = np.minimum(lo, nyq * 1e-6)
    llo, lhi = np.log(lo), np.log(hi)
    ndec = np.maximum((lhi - llo) / math.log(10.0), 1.0)
    m = (ndec * base_points_per_decade).astype(int) + 1
    k = np.arange(int(m.max()))
    with np.errstate(all="ignore"):
        base = np.exp(llo[:, None] + (lhi - llo)[:, None] * (k / (m[:, None] - 1)))
    base[:, 0] = lo
    base[np.arange(n), m - 1] = hi
    base[k >= m[:, None]] = np.nan
    w0 = np.where(ok, np.abs(r.imag), 0.0)
    w0 = np.where(w0 > 0, w0, np.where(ok, mag, 0.0))
    sig = np.where(ok, np.abs(r.real), 0.0)
    offs = np.array([0.0, -0.25, 0.25, -0.5, 0.5, -1.0, 1.0, -2.0, 2.0, -4.0, 4.0])
    extra = (w0[:, :, None] + offs * sig[:, :, None]).reshape(n, -1)
    # poles and zeros on (or numerically at) the j-omega axis (an undamped environment): the
    # response is unbounded or zero there, and a crossover or an extremum of |1 + L| can sit
    # arbitrarily close (a zero-pole pair K_s/K_e apart); add points at w0 (1 +- 10^-k)
    axis = ok & (sig <= 1e-9 * np.where(ok, mag, 1.0))
    rel = np.concatenate([-np.logspace(-1, -9, 17), np.logspace(-9, -1, 17)])
    near = np.where(axis[:, :, None], w0[:, :, None] * (1.0 + rel), np.nan)
    extra = np.concatenate([extra, near.reshape(n, -1)], axis=1)
    extra = np.where((extra > lo[:, None]) & (extra < hi[:, None]), extra, np.nan)
    g = np.sort(np.concatenate([base, extra], axis=1), axis=1)  # nan sorts last
    g = g[:, :int(np.max(np.sum(np.isfinite(g), axis=1)))]
    # move repeated points (a pole and a zero, or a conjugate pair, at one frequency, equal or
    # a few ulps apart) to the geometric mean of their neighbours, so that the grid is strictly
    # increasing by more than rounding: a local extremum of |1 + L| at a point one ulp right
    # of its twin would be bracketed by [twin, next], with the true extremum left of it
    for _ in range(4):
        dup = np.zeros(g.shape, bool)
        dup[:, 1:-1] = g[:, 1:-1] <= g[:, :-2] * (1.0 + _TWIN)
        if not dup.any():
            break
        mid = np.sqrt(g[:, :-2] * g[:, 2:])
        g[:, 1:-1] = np.where(dup[:, 1:-1], mid, g[:, 1:-1])
    return g


#: |sin(angle L)| below which L counts as real at both ends of a bracket (rounding level)
_REAL_AXIS_NOISE = 1e-12


def _brackets(f: np.ndarray):
    """Row and column indices ``j`` where ``f[:, j]`` and ``f[:, j+1]`` differ in sign.

    A value that is exactly zero on the grid (a root at a grid point: a pole-zero pair at
    the crossover, say) takes the sign of the last nonzero value before it, so that a
    crossing through it is bracketed once, by ``[j, j+1]`` with the root at ``j``, and a
    touch that does not cross is not.
    """
    fin = np.isfinite(f)
    s = np.sign(f)
    cols = np.arange(f.shape[1])
    last = np.maximum.accumulate(np.where(s != 0, cols, 0), axis=1)
    s = np.take_along_axis(s, last, axis=1)
    hit = (s[:, :-1] * s[:, 1:] < 0) & fin[:, :-1] & fin[:, 1:]
    return np.nonzero(hit)


def _bisect(fun, rows, lo, hi, f_lo):
    """Vectorised root refinement of ``fun(rows, w)`` over sign-change brackets ``[lo, hi]``.

    A few bisection steps in log(w), then the Illinois variant of regula falsi,
    which keeps the bracket and converges superlinearly to a simple root.
    """
    a = np.log(lo)
    b = np.log(hi)
    fa = np.asarray(f_lo, float)
    s_lo = np.sign(fa)
    for _ in range(_BISECT_STEPS):
        mid = 0.5 * (a + b)
        fm = fun(rows, np.exp(mid))
        same = np.sign(fm) == s_lo
        a = np.where(same, mid, a)
        b = np.where(same, b, mid)
    fa = fun(rows, np.exp(a))
    fb = fun(rows, np.exp(b))
    for _ in range(_ILLINOIS_STEPS):
        with np.errstate(all="ignore"):
            c = b - fb * (b - a) / (fb - fa)
        inside = np.isfinite(c) & (c >= np.minimum(a, b)) & (c <= np.maximum(a, b))
        c = np.where(fb == 0, b, np.where(inside, c, 0.5 * (a + b)))
        fc = fun(rows, np.exp(c))
        flip = np.sign(fc) != np.sign(fb)
        a, fa = np.where(flip, b, a), np.where(flip, fb, 0.5 * fa)
        b, fb = c, fc
    return np.exp(b)


def _group_min(rows, key, n):
    """Index (into ``rows``) of the smallest ``key`` in each row, -1 where a row has none."""
    out = np.full(n, -1)
    if rows.size == 0:
        return out
    order = np.lexsort((key, rows))
    r_sorted = rows[order]
    first = np.ones(r_sorted.size, bool)
    first[1:] = r_sorted[1:] != r_sorted[:-1]
    out[r_sorted[first]] = order[first]
    return out


# ============================================================================ margins


@dataclass(frozen=True)
class Margins:
    """Margins of a batch of loop gains (python-control's definitions), one entry per row.

    Attributes
    ----------
    gm : ndarray
        Gain margin as a ratio, ``1/|L(j w_pc)|`` at the phase crossover whose
        margin is closest to 1 in the log sense; ``inf`` when the Nyquist curve
        never meets the negative real axis.
    pm : ndarray
        Phase margin, deg, ``mod(angle L(j w_gc), 360) - 180`` at the gain
        crossover with the smallest ``|pm|``; ``inf`` when ``|L|`` never crosses 1.
    sm : ndarray
        Stability margin ``min |1 + L|`` over the interior local minima (w > 0);
        ``inf`` when there is none.
    wpc, wgc, wms : ndarray
        The frequencies [rad/s] of ``gm``, ``pm`` and ``sm`` (``nan`` when absent).
    sensitivity_peak : ndarray
        ``max |S(jw)| = 1/min |1 + L|`` over all frequencies including the ends.
    disk_margin : ndarray
        Balanced (skew 0) disk margin ``alpha = 1/max |S - 1/2|``, frequencies
        including the ends; ``w_disk`` its frequency.
    disk_gain_margin_db, disk_phase_margin_deg : ndarray
        The gain (dB) and phase (deg) ranges the disk guarantees:
        ``20 log10((2 + alpha)/(2 - alpha))`` (``inf`` for ``alpha >= 2``) and
        ``2 atan(alpha/2)``.
    delay_margin : ndarray
        Smallest pure delay [s] that destabilises the loop,
        ``min_i (pm_i mod 360, in rad) / w_gc_i`` over all gain crossovers.
    n_gain_crossovers, n_phase_crossovers : ndarray of int
    all_wgc, all_pm, all_wpc, all_gm, all_wms, all_sm : tuple of ndarray
        Per row, every gain crossover, phase crossover and interior minimum of ``|1 + L|``
        with its margin, by increasing frequency (python-control's ``returnall``).
    all_w_real, all_L_real : tuple of ndarray
        Per row, every crossing of the real axis (either sign) and ``L`` there, by increasing
        frequency (python-control's ``phase_crossover_frequencies``).

    Notes
    -----
    Band edges follow python-control: ``w = 0`` is a phase crossover when ``L(0)`` is
    finite and ``<= 0``; a pole at ``s = 0`` (``z = 1``) makes ``L(0) = +inf``, not a
    crossover (so a type-2 loop has no gain margin there).  Beyond python-control, the
    Nyquist frequency ``pi/dt`` of a discrete loop and ``w = inf`` of a continuous one are
    phase crossovers when ``L`` is negative there (``gm = 1/|L(-1)|``, ``1/|L(inf)|``).
    """

    gm: np.ndarray
    pm: np.ndarray
    sm: np.ndarray
    wpc: np.ndarray
    wgc: np.ndarray
    wms: np.ndarray
    sensitivity_peak: np.ndarray
    disk_margin: np.ndarray
    w_disk: np.ndarray
    disk_gain_margin_db: np.ndarray
    disk_phase_margin_deg: np.ndarray
    delay_margin: np.ndarray
    n_gain_crossovers: np.ndarray
    n_phase_crossovers: np.ndarray
    all_wgc: tuple = field(default=(), repr=False)
    all_pm: tuple = field(default=(), repr=False)
    all_wpc: tuple = field(default=(), repr=False)
    all_gm: tuple = field(default=(), repr=False)
    all_wms: tuple = field(default=(), repr=False)
    all_sm: tuple = field(default=(), repr=False)
    all_w_real: tuple = field(default=(), repr=False)
    all_L_real: tuple = field(default=(), repr=False)


def margins(batch: RationalBatch | StateSpaceBatch, grid: np.ndarray | None = None) -> Margins:
    """Gain, phase, stability, disk and delay margins of every loop in ``batch``.

    Parameters
    ----------
    batch : RationalBatch or StateSpaceBatch
        The loop gains ``L`` (unity negative feedback).
    grid : ndarray, shape (n, m), optional
        Frequencies [rad/s] at which to look for sign changes; by default
        :func:`_grid` of the batch.

    Returns
    -------
    Margins

    Examples
    --------
    ``L = 4/(s + 1)^3``: phase crossover at ``sqrt(3)`` rad/s where ``|L| = 1/2``.

    >>> L = RationalBatch(np.array([[0.0, 0.0, 0.0, 4.0]]), np.array([[1.0, 3.0, 3.0, 1.0]]))
    >>> m = margins(L)
    >>> round(float(m.gm[0]), 12), round(float(m.wpc[0]) ** 2, 12)
    (2.0, 3.0)

    Notes
    -----
    Crossovers are the sign changes, on the grid, of ``log|L|`` (gain
    crossover), of ``Im L / |L|`` restricted to ``Re L <= 0`` (phase crossover,
    plus ``w = 0`` when ``L(0)`` is real and ``<= 0``, as python-control counts
    it), and of ``d|1+L|/dw`` and ``d|S - 1/2|/dw`` (extrema); each is refined
    by :data:`_BISECT_STEPS` bisections of the exact response.
    """
    n = batch.n
    g = _grid(batch) if grid is None else np.asarray(grid, float)
    H = batch.response(g)
    hr, hi = H.real, H.imag
    mag2 = hr * hr + hi * hi
    p2 = (1 + hr) ** 2 + hi * hi  # |1 + L|^2
    with np.errstate(all="ignore"):
        q2 = ((1 - hr) ** 2 + hi * hi) / p2  # 4 |S - 1/2|^2

    # --- brackets of the four kinds of root, all refined together
    r0, j0 = _brackets(mag2 - 1.0)          # gain crossovers |L| = 1
    r1, j1 = _brackets(hi)                  # real-axis crossings Im L = 0
    r2, j2 = _local_extrema(p2, minima=True)   # interior minima of |1 + L|
    r3, j3 = _local_extrema(q2, minima=False)  # interior maxima of |S - 1/2|
    rows = np.concatenate([r0, r1, r2, r3])
    kind = np.concatenate([np.full(r0.size, 0), np.full(r1.size, 1), np.full(r2.size, 2),
                           np.full(r3.size, 3)])
    lo = np.concatenate([g[r0, j0], g[r1, j1], g[r2, j2 - 1], g[r3, j3 - 1]])
    hi_ = np.concatenate([g[r0, j0 + 1], g[r1, j1 + 1], g[r2, j2 + 1], g[r3, j3 + 1]])

    def fun(rr, w, kk=kind):
        h, dh = batch.response(w, rows=rr, deriv=True)
        with np.errstate(all="ignore"):
            a = np.abs(h)
            f0 = np.log(a)
            f1 = h.imag / a
            f2 = np.real(np.conj(1 + h) * dh)
            f3 = np.real(-dh / (1 - h)) - np.real(dh / (1 + h))
        return np.select([kk == 0, kk == 1, kk == 2], [f0, f1, f2], f3)

    f_lo = fun(rows, lo)
    f_hi = fun(rows, hi_)
    # a root exactly at a grid point (f = 0 at a bracket end) is kept: bisection converges to
    # that end; the same root found from both of its brackets is counted once (below)
    good = (np.sign(f_lo) * np.sign(f_hi) <= 0) & ~((f_lo == 0) & (f_hi == 0))
    good &= np.where(kind == 2, f_lo < 0, True) & np.where(kind == 3, f_lo > 0, True)
    # Im L / |L| = sin(angle L) at rounding level at both ends: L is real over the whole
    # bracket (e.g. a cancelled pair leaving K/s^2), no isolated crossing of the real axis
    good &= np.where(kind == 1, np.maximum(np.abs(f_lo), np.abs(f_hi)) > _REAL_AXIS_NOISE, True)
    rows, kind, lo, hi_, f_lo = rows[good], kind[good], lo[good], hi_[good], f_lo[good]
    w_root = _bisect(lambda rr, w: fun(rr, w, kind), rows, lo, hi_, f_lo)
    order = np.lexsort((w_root, kind, rows))
    rows, kind, w_root = rows[order], kind[order], w_root[order]
    again = np.zeros(rows.size, bool)
    again[1:] = ((rows[1:] == rows[:-1]) & (kind[1:] == kind[:-1])
                 & (np.abs(w_root[1:] - w_root[:-1]) <= 1e-12 * w_root[1:]))
    rows, kind, w_root = rows[~again], kind[~again], w_root[~again]
    h_root = batch.response(w_root, rows=rows)

    def pick(k):
        m = kind == k
        return rows[m], w_root[m], h_root[m]

    # --- gain crossovers |L| = 1
    r, wc, Lc = pick(0)
    ok = np.isfinite(Lc) & (np.abs(np.log(np.abs(Lc))) < 1e-6)
    r_gc, wc, Lc = r[ok], wc[ok], Lc[ok]
    pm_all = np.remainder(np.angle(Lc, deg=True), 360.0) - 180.0
    pm, wgc = _pick_min(r_gc, np.abs(pm_all), pm_all, wc, n, np.inf)
    pm_pos = np.deg2rad(np.remainder(pm_all, 360.0))
    with np.errstate(all="ignore"):
        delay, _ = _pick_min(r_gc, pm_pos / wc, pm_pos / wc, wc, n, np.inf)
    n_gc = np.bincount(r_gc, minlength=n)

    # --- real-axis crossings Im L = 0, plus the band edges, where L is real
    L0, Lend, wend = _edge_responses(batch)
    r, wre, Lre = pick(1)
    with np.errstate(all="ignore"):
        ok = np.isfinite(Lre) & (np.abs(Lre.imag) <= 1e-6 * np.abs(Lre))
    # w = 0 is a root of Im L(jw) for every real-rational L (python-control lists it, with
    # L(0) = +inf for a pole at s = 0); the far edge only where L < 0 there (a true crossing)
    far = np.isfinite(Lend) & (Lend.real < 0)
    r_re = np.concatenate([r[ok], np.arange(n), np.nonzero(far)[0]])
    w_re = np.concatenate([wre[ok], np.zeros(n), np.full(int(far.sum()), wend)])
    L_re = np.concatenate([Lre[ok].real, L0.real, Lend[far].real])
    # phase crossovers: the crossings of the negative real axis, w = 0 included when L(0) <= 0
    neg = np.isfinite(L_re) & (L_re <= 0)
    r_pc, w180, L180 = r_re[neg], w_re[neg], L_re[neg]
    with np.errstate(all="ignore"):
        gm_all = 1.0 / np.abs(L180)
        key = np.where(np.isfinite(gm_all), np.abs(np.log(gm_all)), np.inf)
    gm, wpc = _pick_min(r_pc, key, gm_all, w180, n, np.inf)
    n_pc = np.bincount(r_pc, minlength=n)

    # --- stability margin: interior minima of |1 + L|
    r_sm, wst, hst = pick(2)
    sm_all = np.abs(1 + hst)
    sm, wms = _pick_min(r_sm, sm_all, sm_all, wst, n, np.inf)
    with np.errstate(all="ignore"):
        ends = np.minimum(np.abs(1 + L0), np.abs(1 + Lend))
        s_peak = 1.0 / np.minimum(sm, ends)

    # --- balanced disk margin: max |S - 1/2| = max |1 - L| / (2 |1 + L|), interior or edges
    r, wk, hk = pick(3)
    Hend = np.stack([L0, Lend], axis=1)
    with np.errstate(all="ignore"):
        dk = np.abs(1 - hk) / (2 * np.abs(1 + hk))
        dv = np.where(np.isinf(Hend), 0.5, np.abs(1 - Hend) / (2 * np.abs(1 + Hend)))
    dv = np.where(np.isnan(dv), -np.inf, dv)
    jmax = np.argmax(dv, axis=1)
    peak = dv[np.arange(n), jmax]
    w_disk = np.where(jmax == 0, 0.0, wend)
    pk, wpk = _pick_min(r, -dk, dk, wk, n, -np.inf)
    better = pk > peak
    peak = np.where(better, pk, peak)
    w_disk = np.where(better, wpk, w_disk)
    with np.errstate(all="ignore"):
        alpha = 1.0 / peak
        dgm = np.where(alpha < 2, 20 * np.log10((2 + alpha) / (2 - alpha)), np.inf)
    dpm = np.rad2deg(2 * np.arctan(alpha / 2))

    return Margins(gm=gm, pm=pm, sm=sm, wpc=wpc, wgc=wgc, wms=wms, sensitivity_peak=s_peak,
                   disk_margin=alpha, w_disk=w_disk, disk_gain_margin_db=dgm,
                   disk_phase_margin_deg=dpm, delay_margin=delay,
                   n_gain_crossovers=n_gc, n_phase_crossovers=n_pc,
                   all_wgc=_split_rows(r_gc, wc, n, wc), all_pm=_split_rows(r_gc, pm_all, n, wc),
                   all_wpc=_split_rows(r_pc, w180, n, w180),
                   all_gm=_split_rows(r_pc, gm_all, n, w180),
                   all_wms=_split_rows(r_sm, wst, n, wst), all_sm=_split_rows(r_sm, sm_all, n, wst),
                   all_w_real=_split_rows(r_re, w_re, n, w_re),
                   all_L_real=_split_rows(r_re, L_re, n, w_re))


def _pick_min(rows, key, value, w, n, missing):
    """Per row, ``value`` and ``w`` at the smallest finite ``key`` (``missing``, ``nan`` if none)."""
    key = np.where(np.isnan(key), np.inf, key)
    i = _group_min(rows, key, n)
    sel = i >= 0
    sel[sel] &= np.isfinite(key[i[sel]])
    out, wout = np.full(n, missing, float), np.full(n, np.nan)
    out[sel] = value[i[sel]]
    wout[sel] = w[i[sel]]
    return out, wout


def _edge_responses(batch):
    """``L`` at ``w = 0`` and at the far band edge (``w = inf``, or ``pi/dt`` for ``dt``), and
    that edge's frequency; real-valued (complex dtype), ``+inf`` at a pole."""
    L0 = _dc_response(batch)
    if batch.dt is None:
        wend = np.inf
        if isinstance(batch, RationalBatch):
            kn, cn = _highest(batch.num)
            kd, cd = _highest(batch.den)
            with np.errstate(all="ignore"):
                Lend = np.where(kn < kd, 0.0, np.where(kn > kd, np.inf, cn / cd))
        else:
            Lend = batch.D[:, 0, 0]
    else:
        wend = math.pi / batch.dt
        if isinstance(batch, RationalBatch):
            zm = -np.ones((batch.n, 1))
            with np.errstate(all="ignore"):
                N, D = _horner(batch.num, zm)[:, 0].real, _horner(batch.den, zm)[:, 0].real
                Lend = np.where(D == 0, np.inf, N / np.where(D == 0, 1.0, D))
        else:
            Lend = batch.response(np.full(batch.n, wend), rows=np.arange(batch.n)).real
            Lend = np.where(np.isnan(Lend), np.inf, Lend)
    return L0, np.asarray(Lend, complex), wend


def _dc_response(batch) -> np.ndarray:
    """``H(w = 0)`` per row, real-valued (complex dtype); ``+inf`` where the loop has a pole at
    s = 0 (z = 1), as python-control evaluates it."""
    n = batch.n
    if isinstance(batch, RationalBatch):
        if batch.dt is None:
            kn, cn = _lowest(batch.num)
            kd, cd = _lowest(batch.den)
            with np.errstate(all="ignore"):
                h = np.where(kn > kd, 0.0, np.where(kn < kd, np.inf, cn / cd))
        else:
            N, D = batch.num.sum(axis=1), batch.den.sum(axis=1)
            with np.errstate(all="ignore"):
                h = np.where(D == 0, np.where(N == 0, np.nan, np.inf), N / np.where(D == 0, 1, D))
        h = np.where(np.isnan(h), np.inf, h)
        return np.asarray(h, complex)
    h = batch.response(np.zeros(n), rows=np.arange(n)).real
    return np.where(np.isfinite(h), h, np.inf).astype(complex)


def _split_rows(rows, values, n, w=None):
    """Per-row tuples of ``values`` (rows given per value), by increasing ``w`` within a row."""
    order = np.lexsort((w,) + (rows,)) if w is not None else np.argsort(rows, kind="stable")
    cuts = np.searchsorted(rows[order], np.arange(1, n))
    return tuple(np.split(values[order], cuts))


def _local_extrema(f: np.ndarray, minima: bool):
    """Rows and interior grid columns ``j`` where ``f`` has a strict-left local extremum."""
    a, b, c = f[:, :-2], f[:, 1:-1], f[:, 2:]
    with np.errstate(invalid="ignore"):
        hit = (a > b) & (b <= c) if minima else (a < b) & (b >= c)
    hit &= np.isfinite(a) & np.isfinite(b) & np.isfinite(c)
    r, j = np.nonzero(hit)
    return r, j + 1
