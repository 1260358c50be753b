"""Frequency responses, margins, poles and passivity of the HSEA force loop over K_e sweeps.

The loops analysed are

* the **ideal inner loop** of Theorem 1 (Proposition 1's ``x_cyl = x_c``): the
  impedance filter ``1/Z_t`` (26) closes a loop around the load-and-spring
  ``G(s) = Z_e K_s / (Z_e + K_s)`` (31) through the force error ``E = F_r - F_s`` (25);
* the same loop **sampled at** ``params.run.dt`` with a zero-order hold (ZOH) on
  the commanded position and the impedance filter implemented digitally;
* the **full-order** loop (the 5-state actuator with its inner controller), when
  :mod:`hsea_analysis.linearize` provides it.

Every sweep is vectorised: the loop is a batch of rational functions (polynomial
coefficients as arrays, one row per parameter point) or of state-space models
(stacked matrices), evaluated on a frequency grid for all points at once;
crossovers are found from sign changes on the grid and refined by bisection on
the exact function; poles are batched companion-matrix eigenvalues.  The
margin definitions are python-control's (:func:`control.stability_margins`),
so that the two can be compared point by point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .checks import Check
from .lti import (
    Margins,
    RationalBatch,
    StateSpaceBatch,
    _bisect,
    _dc_response,
    _grid,
    _roots,
    _trim,
    margins,
)
from .params import Params

__all__ = [
    "Margins",
    "RationalBatch",
    "StateSpaceBatch",
    "IdealLoop",
    "IdealSweep",
    "SampledLoop",
    "SampledSweep",
    "PassivityResult",
    "FullOrderLoop",
    "FullOrderStudy",
    "RobustnessStudy",
    "BodeData",
    "FrequencyAnalysis",
    "FULL_STATE_NAMES",
    "PM_LIMIT_DEG",
    "GM_LIMIT_DB",
    "ideal_loop",
    "ideal_sweep",
    "sampled_loop",
    "sampled_sweep",
    "margins",
    "bandwidth",
    "closed_loop_poles",
    "routh_first_column",
    "routh_stable",
    "driving_point_impedance",
    "passivity_ideal",
    "passivity_statespace",
    "pid_full_order",
    "numeric_full_order",
    "sample_full_order",
    "default_K_e_grid",
    "default_B_e_values",
    "analyse",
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
    s = poles if dt is None else np.log(poles.astype(complex)) / dt
    i = np.argmax(s.real, axis=1)
    p = s[np.arange(s.shape[0]), i]
    wn = np.abs(p)
    with np.errstate(all="ignore"):
        zeta = np.where(wn > 0, -p.real / wn, 1.0)
    zmin = np.min(np.where(np.abs(s) > 0, -s.real / np.abs(s), 1.0), axis=1)
    return s.real.max(axis=1), zeta, wn, zmin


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


# ============================================================================ ideal loop


def default_K_e_grid(n: int = 241, lo: float = 1e2, hi: float = 1e9) -> np.ndarray:
    """Log-spaced environment stiffnesses [N/m] for the sweep (default 1e2-1e9, 241 points)."""
    if n < 2 or not (0 < lo < hi):
        raise ValueError(f"need n >= 2 and 0 < lo < hi; got n={n}, lo={lo}, hi={hi}")
    return np.geomspace(lo, hi, n)


def default_B_e_values(params: Params) -> tuple[float, ...]:
    """Environment dampings [N s/m] for the sweep: 0.1, 1 and 10 times ``environment.B_e``.

    When the file's ``B_e`` is 0, the sweep uses the undamped environment only.
    """
    b = params.environment.B_e
    return (0.0,) if b == 0 else (0.1 * b, b, 10.0 * b)


@dataclass(frozen=True)
class IdealLoop:
    """The ideal-inner-loop transfer functions for a batch of ``(K_e, B_e)`` points.

    Every attribute is a :class:`RationalBatch` in ``s`` except the raw arrays.

    Attributes
    ----------
    K_e, B_e : ndarray
        Environment stiffness [N/m] and damping [N s/m] of each row.
    G : RationalBatch
        ``F_s/X_c = Z_e K_s / (Z_e + K_s)`` (31), the load-and-spring seen from the
        commanded piston position.
    L : RationalBatch
        The loop gain ``G/Z_t`` broken at the force error ``E``.
    S, T : RationalBatch
        Sensitivity ``1/(1+L) = E/(F_r - G X_r)`` and complementary sensitivity ``L/(1+L)``.
    Fs_Fr, E_Fr : RationalBatch
        ``F_s/F_r`` and ``E/F_r`` with the feedforward ``x_r = F_r/K_es_hat`` (28).
    char : ndarray, shape (n, 5)
        Characteristic polynomial ``Z_t Z_e + K_s (Z_t + Z_e)``.
    """

    K_e: np.ndarray
    B_e: np.ndarray
    K_es_hat: np.ndarray
    G: RationalBatch
    L: RationalBatch
    S: RationalBatch
    T: RationalBatch
    Fs_Fr: RationalBatch
    E_Fr: RationalBatch
    char: np.ndarray


def ideal_loop(params: Params, K_e, B_e, K_es_hat=None) -> IdealLoop:
    """Transfer functions of Theorem 1's loop (x_cyl = x_c) for each ``(K_e, B_e)``.

    Parameters
    ----------
    params : Params
        Uses ``plant.m_load``, ``plant.K_s`` and ``impedance`` (M_t, B_t, K_t).
    K_e : array_like
        Environment stiffness, N/m (broadcast against ``B_e``).
    B_e : array_like
        Environment damping, N s/m.
    K_es_hat : array_like, optional
        Series stiffness [N/m] used in the feedforward ``x_r = F_r/K_es_hat`` (28);
        defaults to the true ``K_e K_s/(K_e + K_s)`` (29).

    Returns
    -------
    IdealLoop

    Examples
    --------
    >>> from hsea_analysis import paper_params
    >>> loop = ideal_loop(paper_params(), [1e4], [200.0])
    >>> loop.char.shape  # the quartic Z_t Z_e + K_s (Z_t + Z_e)
    (1, 5)
    >>> bool(abs(loop.E_Fr.response(np.zeros(1), rows=np.array([0]))[0]) < 1e-12)
    True

    Notes
    -----
    With Proposition 1's ``x_cyl = x_c``, (30) gives the load equation
    ``m_load s^2 X_l = K_s (X_c - X_l) - (B_e s + K_e) X_l`` (x_e = 0), hence
    ``F_s = K_s (X_c - X_l) = Z_e K_s/(Z_e + K_s) X_c`` (31).  The controller is
    ``X_c = X_r + E/Z_t`` (26)-(27) with ``E = F_r - F_s`` (25).  The only feedback
    path is ``E -> 1/Z_t -> X_c -> G -> F_s -> -E``, so the loop is broken at the
    force error ``E``: ``L = G/Z_t``; because the loop is scalar, breaking it at
    ``x_c`` instead gives the same ``L``.  ``x_r`` is a feedforward and does not
    enter ``L``.
    """
    K_e, B_e = np.broadcast_arrays(np.asarray(K_e, float).ravel(), np.asarray(B_e, float).ravel())
    K_e = K_e.copy()
    B_e = B_e.copy()
    if np.any(K_e <= 0) or np.any(B_e < 0):
        raise ValueError("K_e must be > 0 N/m and B_e >= 0 N*s/m; got "
                         f"min K_e = {K_e.min():.3g}, min B_e = {B_e.min():.3g}")
    m, Ks = params.plant.m_load, params.plant.K_s
    imp = params.impedance
    n = K_e.size
    K_es = K_e * Ks / (K_e + Ks)
    Kh = K_es if K_es_hat is None else np.broadcast_to(np.asarray(K_es_hat, float), (n,)).copy()
    Ze = np.stack([np.full(n, m), B_e, K_e], axis=1)
    ZeKs = Ze + np.array([0.0, 0.0, Ks])
    Zt = np.broadcast_to(np.array([imp.M_t, imp.B_t, imp.K_t]), (n, 3))
    num_G = Ks * Ze
    char = _polyadd(_polymul(Zt, ZeKs), Ks * Ze)
    num_S = _polymul(Zt, ZeKs)
    ZtK = Zt + np.stack([np.zeros(n), np.zeros(n), Kh], axis=1)
    num_F = _polymul(num_G, ZtK)
    den_F = Kh[:, None] * char
    # E/F_r = 1 - F_s/F_r = Z_t (K_h K_s + Z_e (K_h - K_s)) / (K_h char), written factored so
    # that the DC term K_h K_s + K_e (K_h - K_s) (zero when K_h = K_es, eq. (29)) is not the
    # difference of two large numbers
    bracket = (Kh - Ks)[:, None] * Ze + np.stack([np.zeros(n), np.zeros(n), Kh * Ks], axis=1)
    num_E = _polymul(Zt, bracket)
    return IdealLoop(
        K_e=K_e, B_e=B_e, K_es_hat=Kh,
        G=RationalBatch(num_G, ZeKs),
        L=RationalBatch(num_G, _polymul(Zt, ZeKs)),
        S=RationalBatch(num_S, char),
        T=RationalBatch(num_G, char),
        Fs_Fr=RationalBatch(num_F, den_F),
        E_Fr=RationalBatch(num_E, den_F),
        char=char,
    )


def _loop_rows(K_e, B_e, mg: Margins, bw, poles, routh, dt=None) -> list[dict]:
    """JSON rows of the sweep table."""
    maxre, zeta, wn, zmin = _dominant(poles, dt)
    stable = _asymptotically_stable(poles, dt)
    rows = []
    for i in range(len(K_e)):
        gm = float(mg.gm[i])
        row = {
            "K_e": float(K_e[i]), "B_e": float(B_e[i]),
            "gain_margin": None if not math.isfinite(gm) else gm,
            "gain_margin_db": None if not math.isfinite(gm) else 20 * math.log10(gm),
            "phase_crossover_rad_s": _num(mg.wpc[i]),
            "phase_margin_deg": _num(mg.pm[i]),
            "crossover_rad_s": _num(mg.wgc[i]),
            "n_gain_crossovers": int(mg.n_gain_crossovers[i]),
            "stability_margin": _num(mg.sm[i]),
            "sensitivity_peak": _num(mg.sensitivity_peak[i]),
            "disk_margin": _num(mg.disk_margin[i]),
            "disk_gain_margin_db": _num(mg.disk_gain_margin_db[i]),
            "disk_phase_margin_deg": _num(mg.disk_phase_margin_deg[i]),
            "disk_margin_rad_s": _num(mg.w_disk[i]),
            "delay_margin_s": _num(mg.delay_margin[i]),
            "bandwidth_rad_s": _num(bw[i]),
            "max_real_pole": float(maxre[i]),
            "dominant_damping": float(zeta[i]),
            "dominant_wn_rad_s": float(wn[i]),
            "min_damping": float(zmin[i]),
            "stable": bool(stable[i]),
        }
        if routh is not None:
            row["routh_stable"] = bool(routh[i])
        if dt is not None:
            row["max_abs_z_pole"] = float(np.max(np.abs(poles[i])))
        rows.append(_round_row(row))
    return rows


def _round_row(row: dict, digits: int = 9) -> dict:
    """Round the floats of a JSON row to ``digits`` significant digits (small summary.json)."""
    return {k: (float(f"{v:.{digits}g}") if isinstance(v, float) else v) for k, v in row.items()}


def _num(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _file_K_e(params: Params) -> np.ndarray:
    """The parameter file's own stiffnesses [N/m]: ``K_e``, ``K_e_rigid``, ``K_e_final`` (> 0)."""
    env = params.environment
    vals = np.array([env.K_e, env.K_e_rigid, env.K_e_final], float)
    return np.unique(vals[np.isfinite(vals) & (vals > 0)])


def _with_values(grid: np.ndarray, extra: np.ndarray, rtol: float = 1e-9) -> np.ndarray:
    """``grid`` with the values of ``extra`` merged in (sorted) unless already on it to ``rtol``."""
    grid = np.asarray(grid, float)
    add = [v for v in np.asarray(extra, float).ravel()
           if not np.any(np.abs(grid - v) <= rtol * abs(v))]
    return np.sort(np.concatenate([grid, np.asarray(add, float)]))


def _sweep_points(params: Params, K_e, B_e_values):
    # the default grid also carries the file's own K_e, K_e_rigid, K_e_final (rows flagged
    # "from_file"), whether or not they fall on the log grid
    K_e = (_with_values(default_K_e_grid(), _file_K_e(params)) if K_e is None
           else np.asarray(K_e, float))
    B_vals = default_B_e_values(params) if B_e_values is None else tuple(B_e_values)
    KK, BB = np.meshgrid(K_e, np.asarray(B_vals, float), indexing="xy")
    return KK.ravel(), BB.ravel()


@dataclass(frozen=True)
class IdealSweep:
    """Margins, bandwidth, poles and Routh verdicts of the ideal loop over a sweep."""

    loop: IdealLoop
    margins: Margins
    bandwidth: np.ndarray
    poles: np.ndarray
    routh: np.ndarray
    rows: list


def ideal_sweep(params: Params, K_e=None, B_e_values=None) -> IdealSweep:
    """Evaluate the ideal loop on the ``K_e x B_e`` sweep (vectorised)."""
    Kv, Bv = _sweep_points(params, K_e, B_e_values)
    loop = ideal_loop(params, Kv, Bv)
    mg = margins(loop.L)
    bw = bandwidth(loop.T)
    poles = closed_loop_poles(loop.char)
    routh = routh_stable(loop.char)
    rows = _loop_rows(Kv, Bv, mg, bw, poles, routh)
    fk = _file_K_e(params)
    for r in rows:
        r["loop"] = "ideal"
        r["from_file"] = bool(np.any(np.abs(fk - r["K_e"]) <= 1e-8 * r["K_e"]))
    return IdealSweep(loop, mg, bw, poles, routh, rows)


# ============================================================================ sampled loop


def _zoh(A: np.ndarray, B: np.ndarray, dt: float):
    """Batched zero-order-hold discretisation ``(Ad, Bd)`` via the block matrix exponential."""
    from scipy.linalg import expm

    n, k, m = B.shape
    M = np.zeros((n, k + m, k + m))
    M[:, :k, :k] = A * dt
    M[:, :k, k:] = B * dt
    E = expm(M)
    return E[:, :k, :k], E[:, :k, k:]


def _tustin_filter(params: Params, dt: float, method: str):
    """Discrete impedance filter ``X_p/E = 1/Z_t`` as ``(a, b, c, d)`` (controllable form)."""
    imp = params.impedance
    A = np.array([[0.0, 1.0], [-imp.K_t / imp.M_t, -imp.B_t / imp.M_t]])
    B = np.array([[0.0], [1.0 / imp.M_t]])
    C = np.array([[1.0, 0.0]])
    if method == "zoh":
        a, b = _zoh(A[None], B[None], dt)
        return a[0], b[0], C, np.zeros((1, 1))
    if method == "euler":
        # forward Euler, as the simulator advances its impedance-filter states
        return np.eye(2) + dt * A, dt * B, C, np.zeros((1, 1))
    if method != "tustin":
        raise ValueError(f"filter must be 'tustin', 'zoh' or 'euler'; got {method!r}")
    # bilinear (Tustin) map s = (2/T)(z - 1)/(z + 1), generalised-bilinear form with alpha = 1/2
    ima = np.linalg.inv(np.eye(2) - 0.5 * dt * A)
    Ad = ima @ (np.eye(2) + 0.5 * dt * A)
    Bd = ima @ B * dt
    Cd = C @ ima
    Dd = 0.5 * C @ Bd
    return Ad, Bd, Cd, Dd


@dataclass(frozen=True)
class SampledLoop:
    """The ideal loop with the controller at ``dt``: ZOH plant, digital impedance filter.

    Attributes
    ----------
    K_e, B_e : ndarray
        Environment of each row.
    dt : float
        Sample time, s.
    filter_method : str
        ``"tustin"`` or ``"zoh"`` discretisation of ``1/Z_t``.
    L : StateSpaceBatch
        Discrete loop gain broken at the sampled force error ``E[k]``.
    """

    K_e: np.ndarray
    B_e: np.ndarray
    dt: float
    filter_method: str
    L: StateSpaceBatch


def _load_spring_ss(params: Params, K_e: np.ndarray, B_e: np.ndarray):
    """Continuous ``F_s/X_c`` of (31) as state space, states ``(x_load, xdot_load)``."""
    m, Ks = params.plant.m_load, params.plant.K_s
    n = K_e.size
    A = np.zeros((n, 2, 2))
    A[:, 0, 1] = 1.0
    A[:, 1, 0] = -(K_e + Ks) / m
    A[:, 1, 1] = -B_e / m
    B = np.zeros((n, 2, 1))
    B[:, 1, 0] = Ks / m
    C = np.zeros((n, 1, 2))
    C[:, 0, 0] = -Ks
    D = np.full((n, 1, 1), Ks)
    return A, B, C, D


def sampled_loop(params: Params, K_e, B_e, dt: float | None = None,
                 filter_method: str = "tustin") -> SampledLoop:
    """The ideal impedance loop with a sampled controller (vectorised over ``(K_e, B_e)``).

    Parameters
    ----------
    params : Params
        ``run.dt`` is the default sample time.
    K_e, B_e : array_like
        Environment stiffness [N/m] and damping [N s/m].
    dt : float, optional
        Sample time, s.
    filter_method : {"tustin", "zoh", "euler"}
        How ``1/Z_t`` (26) is implemented digitally.  ``"tustin"`` (default)
        maps the left half plane onto the unit disc, keeps the DC gain
        ``1/K_t`` and acts on ``E[k]`` in the same period, which is how a
        digital filter is normally coded; ``"zoh"`` is the step-invariant
        equivalent, one sample later; ``"euler"`` is forward Euler, the way the
        simulator (:mod:`hsea_analysis.simulate`) advances its filter states.

    Returns
    -------
    SampledLoop

    Notes
    -----
    The commanded position ``x_c[k]`` is held over ``[t_k, t_k+1)`` and, by
    Proposition 1, the piston follows it; the load and spring are continuous
    and are discretised exactly with the ZOH.  The controller samples the
    spring force just before it updates ``x_c``, i.e. ``F_s(t_k^-) = K_s
    (x_c[k-1] - x_load(t_k))``: the spring's direct feed-through ``K_s`` thus
    acts one sample late, which the model carries as an extra state
    ``x_c[k-1]``.
    """
    K_e, B_e = np.broadcast_arrays(np.asarray(K_e, float).ravel(), np.asarray(B_e, float).ravel())
    K_e, B_e = K_e.copy(), B_e.copy()
    T = params.run.dt if dt is None else float(dt)
    if not T > 0:
        raise ValueError(f"dt must be > 0 s; got {T!r}")
    A, B, C, D = _load_spring_ss(params, K_e, B_e)
    Ad, Bd = _zoh(A, B, T)
    n = K_e.size
    # plant with the measurement at t_k^-: states (x_load, xdot_load, x_c[k-1])
    Ap = np.zeros((n, 3, 3))
    Ap[:, :2, :2] = Ad
    Bp = np.zeros((n, 3, 1))
    Bp[:, :2] = Bd
    Bp[:, 2, 0] = 1.0
    Cp = np.concatenate([C, D], axis=2)
    a, b, c, d = _tustin_filter(params, T, filter_method)
    # series: E -> filter (a, b, c, d) -> x_c -> plant (Ap, Bp, Cp, 0) -> F_s
    AL = np.zeros((n, 5, 5))
    AL[:, :2, :2] = a
    AL[:, 2:, :2] = Bp @ c
    AL[:, 2:, 2:] = Ap
    BL = np.zeros((n, 5, 1))
    BL[:, :2] = b
    BL[:, 2:] = Bp * d[0, 0]
    CL = np.zeros((n, 1, 5))
    CL[:, :, 2:] = Cp
    DL = np.zeros((n, 1, 1))
    return SampledLoop(K_e, B_e, T, filter_method, StateSpaceBatch(AL, BL, CL, DL, T))


@dataclass(frozen=True)
class SampledSweep:
    """Margins and poles of the sampled loop over the sweep, with the continuous values."""

    loop: SampledLoop
    margins: Margins
    poles: np.ndarray
    rows: list


def sampled_sweep(params: Params, ideal: "IdealSweep", filter_method: str = "tustin"
                  ) -> SampledSweep:
    """Evaluate :func:`sampled_loop` on the ideal sweep's points and compare."""
    loop = sampled_loop(params, ideal.loop.K_e, ideal.loop.B_e, filter_method=filter_method)
    mg = margins(loop.L)
    poles = np.linalg.eigvals(loop.L.closed_loop_A())
    rows = _loop_rows(loop.K_e, loop.B_e, mg, np.full(loop.K_e.size, np.nan), poles, None,
                      dt=loop.dt)
    for r, rc, dmi in zip(rows, ideal.rows, mg.delay_margin):
        r.pop("bandwidth_rad_s")
        r["delay_margin_samples"] = _num(dmi / loop.dt)
        r["dt_s"] = loop.dt
        r["filter"] = filter_method
        r["loop"] = "ideal_sampled"
        r["from_file"] = rc.get("from_file", False)
        for k in ("phase_margin_deg", "crossover_rad_s", "delay_margin_s", "disk_margin"):
            a, b = r[k], rc[k]
            r[f"delta_{k}"] = None if a is None or b is None else a - b
    return SampledSweep(loop, mg, poles, rows)


# ============================================================================ passivity


def driving_point_impedance(params: Params) -> RationalBatch:
    """Impedance ``Z(s) = F_env/V_load`` the environment sees, ideal inner loop.

    Returns
    -------
    RationalBatch (one row)
        ``Z(s) = m_load s + K_s Z_t / (s (Z_t + K_s))``.

    Notes
    -----
    With the exogenous inputs at rest (``F_r = 0``, ``x_r`` fixed, ``x_e = 0``),
    (25)-(27) give ``X_c = -F_s/Z_t`` and ``F_s = K_s (X_c - X_l)``, so
    ``F_s = -K_s Z_t/(Z_t + K_s) X_l``; the load obeys
    ``m_load s^2 X_l = F_s + F_env`` with ``F_env`` the force the environment
    applies.  The controlled actuator is therefore the load mass in parallel
    with the impedance model ``Z_t/s`` (a mass-damper-spring) in series with the
    physical spring ``K_s/s``: ``Re Z(jw) = B_t (K_s/w)^2 / |K_s/(jw) + Z_t/(jw)|^2``,
    non-negative exactly when ``B_t >= 0``.  The environment ``B_e s + K_e``
    closes the loop with characteristic polynomial ``Z_t Z_e + K_s(Z_t + Z_e)``,
    the same as :func:`ideal_loop`'s.
    """
    m, Ks = params.plant.m_load, params.plant.K_s
    imp = params.impedance
    Zt = np.array([[imp.M_t, imp.B_t, imp.K_t]])
    ZtKs = Zt + np.array([[0.0, 0.0, Ks]])
    # Z = (m s^2 (Zt + Ks) + Ks Zt) / (s (Zt + Ks))
    num = _polyadd(_polymul(np.array([[m, 0.0, 0.0]]), ZtKs), Ks * Zt)
    den = _polymul(np.array([[1.0, 0.0]]), ZtKs)
    return RationalBatch(num, den)


@dataclass(frozen=True)
class PassivityResult:
    """Positive-realness of a driving-point admittance ``Y = V/F`` of the controlled actuator.

    Attributes
    ----------
    verdict : str
        ``"passive"`` (Y stable and ``Re Y(jw) >= 0`` on the whole axis) or
        ``"not passive"``.
    bands : list of (float, float)
        Frequency bands [rad/s] where ``Re Y(jw) < 0``.
    min_re : float
        Smallest ``Re Y(jw) / max|Y|`` found.
    stable : bool
        All poles of ``Y`` in the open left half plane (a pole on the axis, marginal
        stability, counts as not stable).
    w, re_Y : ndarray
        The frequency grid [rad/s] and ``Re Y(jw)`` [m/(N s)] for plotting.
    ispassive : bool or None
        :func:`control.ispassive` on the same model (``None`` where it cannot run).
    """

    verdict: str
    bands: list
    min_re: float
    stable: bool
    w: np.ndarray
    re_Y: np.ndarray
    ispassive: bool | None
    label: str = ""

    def summary(self) -> dict:
        return {"label": self.label, "verdict": self.verdict,
                "bands_rad_s": [list(b) for b in self.bands],
                "min_normalised_re_Y": self.min_re, "stable": self.stable,
                "control_ispassive": self.ispassive}


def _negative_bands(w, re, tol):
    neg = re < -tol
    bands = []
    if np.any(neg):
        edges = np.diff(np.concatenate([[0], neg.astype(int), [0]]))
        starts = np.nonzero(edges == 1)[0]
        ends = np.nonzero(edges == -1)[0] - 1
        bands = [(float(w[s]), float(w[e])) for s, e in zip(starts, ends)]
    return bands


def _ispassive(sys) -> bool | None:
    try:
        import control as ct

        return bool(ct.ispassive(sys))
    except (ImportError, ModuleNotFoundError):
        return None


def passivity_ideal(params: Params, rel_tol: float = 1e-9, use_control: bool = True
                    ) -> PassivityResult:
    """Positive-realness of the ideal loop's port admittance ``Y = 1/Z`` (see
    :func:`driving_point_impedance`), with the Colgate-Hogan reading.

    ``Re Y(jw)`` is evaluated on a grid that covers every pole and zero; a band
    is reported where ``Re Y < -rel_tol max|Y|``.  Stability of ``Y`` is checked
    from its poles (companion eigenvalues of ``Z``'s numerator).
    """
    Z = driving_point_impedance(params)
    Y = RationalBatch(Z.den, Z.num)
    g = _grid(Y, 200)
    w = g[0]
    Yw = Y.response(g)[0]
    re = Yw.real
    scale = np.max(np.abs(Yw))
    poles = _roots(_trim(Z.num))[0]
    stable = bool(_asymptotically_stable(poles[None])[0])
    bands = _negative_bands(w, re, rel_tol * scale)
    verdict = "passive" if stable and not bands else "not passive"
    isp = None
    if use_control:
        import control as ct

        isp = _ispassive(ct.ss(Y.to_control(0)))
    return PassivityResult(verdict, bands, float(np.min(re) / scale), stable, w, re, isp,
                           label="ideal inner loop")


def passivity_statespace(sys: StateSpaceBatch, label: str = "", rel_tol: float = 1e-9,
                         use_control: bool = True) -> PassivityResult:
    """Positive-realness of row 0 of a state-space admittance batch (frequency scan + poles)."""
    g = _grid(sys, 200)[:1]
    w = g[0]
    Yw = sys.response(g)[0]
    scale = np.max(np.abs(Yw))
    re = Yw.real
    lam = np.linalg.eigvals(sys.A[0])
    stable = bool(_asymptotically_stable(lam[None], sys.dt)[0])
    bands = _negative_bands(w, re, rel_tol * scale)
    verdict = "passive" if stable and not bands else "not passive"
    isp = _ispassive(sys.to_control(0)) if use_control else None
    return PassivityResult(verdict, bands, float(np.min(re) / scale), stable, w, re, isp, label)


# ============================================================================ full-order loop


FULL_STATE_NAMES = ("x_load", "x_cyl", "xdot_load", "xdot_cyl", "F_1", "x_p", "v_p", "integral")


@dataclass(frozen=True)
class FullOrderLoop:
    """Linearised 5-state actuator + impedance filter + position PID (C2), batched.

    States :data:`FULL_STATE_NAMES`.  All matrices have a leading batch axis.

    Attributes
    ----------
    A_cl : ndarray, shape (n, 8, 8)
        Closed-loop state matrix (environment attached, all loops closed).
    L_wp : StateSpaceBatch
        Loop gain broken at the pump speed ``w_p`` (the inner loop's actuator input).
    L_E : StateSpaceBatch
        Loop gain broken at the force error ``E``, the full-order counterpart of the ideal
        loop's ``G/Z_t`` (the inner loop closed, the impedance loop cut).
    Y_port : StateSpaceBatch
        Driving-point admittance ``V_load/F_env`` with the environment removed.
    op : dict of ndarray
        Operating point: ``F_op`` [N], ``x_cyl`` [m], ``x_e`` [m], ``w_p`` [rad/s], and the
        hydraulic coefficients ``alpha`` [N/rad], ``beta`` [N/m], ``phi`` [1/s] there.
    """

    K_e: np.ndarray
    B_e: np.ndarray
    A_cl: np.ndarray
    L_wp: StateSpaceBatch
    L_E: StateSpaceBatch
    Y_port: StateSpaceBatch
    op: dict


def _hydraulics_and_slopes(x, b, pl, D_p):
    """``(alpha, beta, phi)`` of the derived eqs. (3)-(5) and their x_cyl-derivatives."""
    V1 = pl.V_A0 + pl.A1 * x
    V2 = pl.V_B0 - pl.A2 * x
    A1, A2, L = pl.A1, pl.A2, pl.L_p
    alpha = b * D_p * (A1 / V1 + A2 / V2)
    beta = -b * (A1**2 / V1 + A2**2 / V2)
    phi = -b * L * (1 / V1 + 1 / V2)
    d_alpha = b * D_p * (-A1**2 / V1**2 + A2**2 / V2**2)
    d_beta = -b * (-A1**3 / V1**2 + A2**3 / V2**2)
    d_phi = -b * L * (-A1 / V1**2 + A2 / V2**2)
    return alpha, beta, phi, d_alpha, d_beta, d_phi


def pid_full_order(params: Params, K_e, B_e, F_op=0.0, x_cyl=0.0, *, beta_p=None, D_p=None,
                   m_load=None) -> FullOrderLoop:
    """Analytic linearisation of the plant (8) with C2 (impedance filter + position PID (37)).

    Parameters
    ----------
    params : Params
        Plant (derived hydraulics), impedance, ``pid_position`` (its ``sign`` is used).
    K_e, B_e : array_like
        Environment stiffness [N/m] and damping [N s/m] (broadcast with ``F_op``, ``x_cyl``).
    F_op : array_like
        Contact force at the operating point, N (= F_s = F_1 = F_e in equilibrium).
    x_cyl : array_like
        Piston position at the operating point, m (|x_cyl| < x_lim1); the environment
        location ``x_e = x_cyl - F_op/K_es`` is chosen to put the equilibrium there.
    beta_p, D_p, m_load : float, optional
        Override the plant's bulk modulus [Pa], pump displacement [m^3/rad], load mass [kg].

    Returns
    -------
    FullOrderLoop

    Notes
    -----
    Equilibrium: ``x_p = 0``, ``E = 0``, ``F_1 = F_s = F_op``, velocities zero, and the pump
    supplies the leakage, ``w_p = -phi F_op/alpha``, through the PID integrator.  Jacobian of
    ``F_1' = alpha(x) w_p + beta(x) x4 + phi(x) F_1``: ``d/dx_cyl = alpha' w_p + phi' F_op``,
    ``d/dx4 = beta``, ``d/dF_1 = phi``, ``d/dw_p = alpha``.  The PID acts on
    ``e = x_cyl - x_c``, ``x_c = x_r + x_p`` (27) with ``x_r`` fixed; ``w_p = sign (kp e +
    ki int e + kd e')``.  The estimator is frozen at the true environment (``scenario="known"``).
    """
    K_e, B_e, F_op, x_op = (np.asarray(a, float) for a in np.broadcast_arrays(
        np.asarray(K_e, float).ravel(), np.asarray(B_e, float).ravel(),
        np.asarray(F_op, float).ravel(), np.asarray(x_cyl, float).ravel()))
    pl, imp, pid = params.plant, params.impedance, params.pid_position
    if np.any(np.abs(x_op) >= pl.x_lim1):
        raise ValueError(f"x_cyl must lie inside the stroke |x_cyl| < x_lim1 = {pl.x_lim1:g} m; "
                         f"got max |x_cyl| = {np.max(np.abs(x_op)):g} m")
    if np.any(K_e < 0) or np.any(B_e < 0):
        raise ValueError("K_e and B_e must be >= 0")
    b = pl.beta_e if beta_p is None else float(beta_p)
    Dp = pl.D_p if D_p is None else float(D_p)
    ml = pl.m_load if m_load is None else float(m_load)
    mc, Ks, Bc = pl.m_cyl, pl.K_s, pl.B_cyl
    n = K_e.size
    alpha, beta, phi, da, db, dphi = _hydraulics_and_slopes(x_op, b, pl, Dp)
    w_op = -phi * F_op / alpha
    with np.errstate(divide="ignore", invalid="ignore"):
        K_es = np.where(K_e > 0, K_e * Ks / (K_e + Ks), 0.0)
        x_e = np.where(K_e > 0, x_op - F_op / np.where(K_es > 0, K_es, 1.0), np.nan)

    def build(Ke, Be):
        A = np.zeros((n, 8, 8))
        A[:, 0, 2] = 1.0
        A[:, 1, 3] = 1.0
        A[:, 2, 0] = -(Ke + Ks) / ml
        A[:, 2, 1] = Ks / ml
        A[:, 2, 2] = -Be / ml
        A[:, 3, 0] = Ks / mc
        A[:, 3, 1] = -Ks / mc
        A[:, 3, 3] = -Bc / mc
        A[:, 3, 4] = 1.0 / mc
        A[:, 4, 1] = da * w_op + phi * 0 + dphi * F_op
        A[:, 4, 3] = beta
        A[:, 4, 4] = phi
        A[:, 5, 6] = 1.0
        A[:, 6, 0] = Ks / imp.M_t
        A[:, 6, 1] = -Ks / imp.M_t
        A[:, 6, 5] = -imp.K_t / imp.M_t
        A[:, 6, 6] = -imp.B_t / imp.M_t
        A[:, 7, 1] = 1.0
        A[:, 7, 5] = -1.0
        return A

    del db  # beta' multiplies x4 = 0 at the equilibrium
    A = build(K_e, B_e)
    Bw = np.zeros((n, 8, 1))
    Bw[:, 4, 0] = alpha
    sg = pid.sign
    Kx = np.zeros((n, 1, 8))
    Kx[:, 0, 1] = sg * pid.kp
    Kx[:, 0, 3] = sg * pid.kd
    Kx[:, 0, 5] = -sg * pid.kp
    Kx[:, 0, 6] = -sg * pid.kd
    Kx[:, 0, 7] = sg * pid.ki
    zero = np.zeros((n, 1, 1))
    A_cl = A + Bw @ Kx
    # broken at w_p: w_in drives the pump, the loop returns w_out = Kx X; L = -w_out/w_in
    L_wp = StateSpaceBatch(A, Bw, -Kx, zero)
    # broken at E: remove the spring force from the filter input, inject E_in there instead
    A_E = A_cl.copy()
    A_E[:, 6, 0] = 0.0
    A_E[:, 6, 1] = 0.0
    BE = np.zeros((n, 8, 1))
    BE[:, 6, 0] = 1.0 / imp.M_t
    CF = np.zeros((n, 1, 8))
    CF[:, 0, 0] = -Ks
    CF[:, 0, 1] = Ks
    L_E = StateSpaceBatch(A_E, BE, CF, zero)
    # port admittance: environment removed, force on the load in, load velocity out
    A0 = build(np.zeros(n), np.zeros(n)) + Bw @ Kx
    Bf = np.zeros((n, 8, 1))
    Bf[:, 2, 0] = 1.0 / ml
    Cv = np.zeros((n, 1, 8))
    Cv[:, 0, 2] = 1.0
    Y = StateSpaceBatch(A0, Bf, Cv, zero)
    op = {"F_op": F_op, "x_cyl": x_op, "x_e": x_e, "w_p": w_op, "alpha": alpha, "beta": beta,
          "phi": phi}
    return FullOrderLoop(K_e, B_e, A_cl, L_wp, L_E, Y, op)


def numeric_full_order(params: Params, controller: str, K_e: float, B_e: float,
                       F_op: float = 0.0, x_cyl: float = 0.0, rel_step: float = 1e-6
                       ) -> FullOrderLoop:
    """Finite-difference linearisation of the simulated closed loop (plant.rhs + compiled law).

    Parameters
    ----------
    params : Params
        Parameter set (plant bulk modulus, ``controller.beta_e``, ``D_p``, ``m_load`` ... as in
        the file; sweep them with ``params.replace``).
    controller : {"C1", "C2"}
        C1: DRC (9)-(13) with the simulator's defaults; C2: position PID (37).
    K_e, B_e : float
        Environment, N/m and N s/m.
    F_op, x_cyl : float
        Operating point: contact force [N] and piston position [m] (``x_e`` is placed so that
        the equilibrium is there).
    rel_step : float
        Central-difference step relative to each state's scale.

    Returns
    -------
    FullOrderLoop
        One row; ``L_E`` is the loop broken at the force error for C2 and ``None`` for C1
        (the DRC also uses the derivative of E, so the cut is not a proper loop gain).

    Notes
    -----
    The plant is :func:`hsea_analysis.plant.rhs` (d1 off) and the law is the compiled one the
    simulator runs (:mod:`hsea_analysis.controllers`), estimator frozen at the true
    environment.  The equilibrium is ``x_p = v_p = 0``, ``F_1 = F_s = F_op``, velocities zero,
    ``w_p = -phi F_op/alpha`` (leakage; the DRC's model gives the same ratio phi/alpha for any
    bulk modulus, so it is an equilibrium of C1 too); it is checked by the residual of the
    closed-loop rate, which must vanish.
    """
    from .controllers import drc, pid_impedance
    from .model.layout import NC
    from .model.plant_python import plant_model, rhs
    from .sim import scenario_setup

    if controller not in ("C1", "C2"):
        raise ValueError(f"controller must be 'C1' or 'C2'; got {controller!r}")
    if not K_e > 0:
        raise ValueError(f"K_e must be > 0 N/m; got {K_e!r}")
    pl = params.plant
    if abs(x_cyl) >= pl.x_lim1:
        raise ValueError(f"x_cyl must lie inside the stroke |x_cyl| < {pl.x_lim1:g} m; got {x_cyl}")
    Ks = pl.K_s
    K_es = K_e * Ks / (K_e + Ks)
    x_e = x_cyl - F_op / K_es
    p = params.replace("environment", x_e=x_e) if abs(x_e) < pl.x_lim2 else None
    if p is None:
        raise ValueError(f"operating point needs x_e = {x_e:g} m outside |x_e| < x_lim2")
    P, _ = scenario_setup(p, "known", K_e=K_e, B_e=B_e, d1_on=False)
    m = plant_model(p, K_e=K_e, B_e=B_e, d1_on=False)
    law = drc.law if controller == "C1" else pid_impedance.law
    alpha, _, phi = _hydraulics_and_slopes(np.array(x_cyl), pl.beta_e, pl, pl.D_p)[:3]
    w_op = float(-phi * F_op / alpha)
    x1 = x_e + F_op / K_e
    X = np.zeros(5 + NC)
    X[:5] = (x1, x1 + F_op / Ks, 0.0, 0.0, F_op)
    if controller == "C2":
        from .linear import pid_integral_state

        X[5 + 2] = pid_integral_state(w_op, params.pid_position.ki,
                                      params.pid_position.sign)
    X[5 + 3], X[5 + 4] = K_e, B_e
    r = np.array([F_op, 0.0, 0.0, 0.0])
    fe = np.empty(2)
    cd = np.zeros(NC)
    active = [0, 1, 2, 3, 4, 5, 6] + ([7] if controller == "C2" else [])
    k = len(active)

    def parts(Xv, w_in=None):
        x, c = Xv[:5], Xv[5:]
        fe[0] = K_e * (x[0] - x_e) + B_e * x[2]
        fe[1] = K_e * x[2]
        w = law(0.0, x, c, r, fe, P, cd)
        u = w if w_in is None else w_in
        return np.concatenate([rhs(0.0, x, u, m), cd])[active], w

    f0, w0 = parts(X)
    scale0 = np.array([1e-3, 1e-3, 1e-2, 1e-2, 1e2, 1e-3, 1e-2, 1e-3])[:k]
    resid = np.abs(f0) / (np.abs(scale0) * 1e3)
    if np.max(resid) > 1e-6 or abs(w0 - w_op) > 1e-6 * max(1.0, abs(w_op)):
        raise ValueError(f"{controller}: no equilibrium at F_op = {F_op} N, x_cyl = {x_cyl} m "
                         f"(rate residual {f0}, w_p = {w0} vs {w_op})")
    A_open = np.zeros((k, k))
    Kx = np.zeros((1, k))
    for jj, j in enumerate(active):
        h = rel_step * scale0[jj]
        d = np.zeros_like(X)
        d[5 + j - 5 if j >= 5 else j] = h
        fp, wpl = parts(X + d, w_in=w_op)
        fm, wmi = parts(X - d, w_in=w_op)
        A_open[:, jj] = (fp - fm) / (2 * h)
        Kx[0, jj] = (wpl - wmi) / (2 * h)
    hw = 1e-6 * max(1.0, abs(w_op))
    Bw = ((parts(X, w_in=w_op + hw)[0] - parts(X, w_in=w_op - hw)[0]) / (2 * hw))[:, None]
    A_cl = A_open + Bw @ Kx
    zero = np.zeros((1, 1, 1))
    L_wp = StateSpaceBatch(A_open[None], Bw[None], -Kx[None], zero)
    L_E = None
    if controller == "C2":
        A_E = A_cl.copy()
        A_E[6, 0] = 0.0
        A_E[6, 1] = 0.0
        BE = np.zeros((k, 1))
        BE[6, 0] = 1.0 / params.impedance.M_t
        CF = np.zeros((1, k))
        CF[0, 0], CF[0, 1] = -Ks, Ks
        L_E = StateSpaceBatch(A_E[None], BE[None], CF[None], zero)
    A0 = A_cl.copy()
    A0[2, 0] += K_e / m.m_load
    A0[2, 2] += B_e / m.m_load
    Bf = np.zeros((k, 1))
    Bf[2, 0] = 1.0 / m.m_load
    Cv = np.zeros((1, k))
    Cv[0, 2] = 1.0
    Y = StateSpaceBatch(A0[None], Bf[None], Cv[None], zero)
    op = {"F_op": np.array([F_op]), "x_cyl": np.array([x_cyl]), "x_e": np.array([x_e]),
          "w_p": np.array([w_op]), "alpha": np.array([float(alpha)]),
          "phi": np.array([float(phi)]), "controller": controller}
    return FullOrderLoop(np.array([K_e]), np.array([B_e]), A_cl[None], L_wp, L_E, Y, op)


def sample_full_order(fo: FullOrderLoop, dt: float) -> tuple[StateSpaceBatch, np.ndarray]:
    """The full-order loop with the law sampled at ``dt``: ZOH on ``w_p``, Euler controller.

    Parameters
    ----------
    fo : FullOrderLoop
        Continuous linearisation (plant states first, then controller states).
    dt : float
        Sample time, s.

    Returns
    -------
    L : StateSpaceBatch
        Discrete loop gain broken at ``w_p``.
    A_cl : ndarray
        Discrete closed-loop state matrices (stable iff all ``|eig| < 1``).

    Notes
    -----
    As in the simulator: at ``t_k`` the law reads the plant state, ``w_p[k]`` is held
    over the period (the plant is discretised exactly, ZOH), and the controller states
    (impedance filter, integrator) advance by one forward-Euler step.
    """
    if not dt > 0:
        raise ValueError(f"dt must be > 0 s; got {dt!r}")
    A = fo.L_wp.A
    B = fo.L_wp.B
    n, k, _ = A.shape
    Ad, Bd = _zoh(A[:, :5, :5], B[:, :5], dt)
    Aod = np.zeros_like(A)
    Aod[:, :5, :5] = Ad
    Aod[:, 5:, :5] = dt * A[:, 5:, :5]
    Aod[:, 5:, 5:] = np.eye(k - 5) + dt * A[:, 5:, 5:]
    Bod = np.zeros_like(B)
    Bod[:, :5] = Bd
    C = fo.L_wp.C
    L = StateSpaceBatch(Aod, Bod, C, fo.L_wp.D, dt)
    return L, L.closed_loop_A()


# ============================================================================ the analysis

PM_LIMIT_DEG = 30.0
GM_LIMIT_DB = 6.0


@dataclass(frozen=True)
class BodeData:
    """Frequency responses of the ideal loop at a few stiffnesses, for Bode plots.

    ``w`` [rad/s]; ``K_e`` [N/m] and ``B_e`` [N s/m] per curve; ``L``, ``S``, ``T``,
    ``Fs_Fr`` complex arrays of shape (curves, len(w)); ``L_sampled`` is the
    1 kHz loop at the same points (``nan`` above the Nyquist frequency).
    """

    w: np.ndarray
    K_e: np.ndarray
    B_e: np.ndarray
    L: np.ndarray
    S: np.ndarray
    T: np.ndarray
    Fs_Fr: np.ndarray
    L_sampled: np.ndarray
    dt: float


@dataclass(frozen=True)
class FrequencyAnalysis:
    """Results of :func:`analyse`; ``summary()`` is the ``frequency`` section of summary.json."""

    params_title: str
    ideal: IdealSweep
    sampled: SampledSweep
    passivity: PassivityResult
    bode: BodeData
    full_order: Any = None
    robustness: Any = None
    notes: tuple = ()
    filter_comparison: dict = field(default_factory=dict)
    params: Any = field(default=None, repr=False)

    def summary(self) -> dict:
        """JSON-ready ``frequency`` section (field names of issue 4)."""
        fo = self.full_order
        rb = self.robustness
        pas = {"verdict": self.passivity.verdict,
               "bands": [list(b) for b in self.passivity.bands],
               "ideal": self.passivity.summary(),
               "colgate_hogan": _colgate_hogan_text(self.passivity)}
        if fo is not None and getattr(fo, "passivity", None):
            pas["full_order"] = [p.summary() for p in fo.passivity]
        return {
            "ideal_inner_loop": self.ideal.rows,
            "full_order": [] if fo is None else fo.rows,
            "sampled": self.sampled.rows + ([] if fo is None else fo.sampled_rows),
            "passivity": pas,
            "robustness": None if rb is None else rb.summary(),
            "limits": {"phase_margin_deg": PM_LIMIT_DEG, "gain_margin_db": GM_LIMIT_DB},
            "notes": list(self.notes) + ([] if fo is None else list(fo.notes)),
            "ideal_extremes": _extremes(self.ideal.rows),
            "sampled_extremes": _extremes(self.sampled.rows),
            "sampled_filter_comparison": self.filter_comparison,
        }

    def checks(self) -> list[Check]:
        """Ledger verdicts of the frequency analysis."""
        out = [_check_stability(self), _check_margins(self), _check_ess(self),
               _check_sampled(self), _check_passivity(self)]
        if self.full_order is not None:
            out += self.full_order.checks(self)
        if self.robustness is not None:
            out += self.robustness.checks()
        return out


def _extremes(rows: list[dict]) -> dict:
    """Smallest margins over a sweep and where they occur."""
    def arg(key, pick=min):
        vals = [(r[key], r) for r in rows if r.get(key) is not None]
        if not vals:
            return None
        v, r = pick(vals, key=lambda t: t[0])
        return {"value": v, "K_e": r["K_e"], "B_e": r["B_e"]}

    return {"min_phase_margin_deg": arg("phase_margin_deg"),
            "min_gain_margin": arg("gain_margin"),
            "min_disk_margin": arg("disk_margin"),
            "min_delay_margin_s": arg("delay_margin_s"),
            "max_real_pole": arg("max_real_pole", max),
            "min_dominant_damping": arg("dominant_damping"),
            "all_stable": all(r["stable"] for r in rows),
            "n_points": len(rows)}


def _colgate_hogan_text(p: PassivityResult) -> str:
    if p.verdict == "passive":
        return ("The port admittance is positive real, so (Colgate and Hogan) the loop stays "
                "stable when coupled to any passive environment, whatever K_e >= 0, B_e >= 0.")
    return ("The port admittance is not positive real" +
            (f" (Re Y < 0 on {len(p.bands)} band(s))" if p.bands else " (unstable)") +
            ": some passive environment destabilises the coupled system (Colgate and Hogan); "
            "stability then depends on the environment and must be checked case by case.")


def _bode_data(params: Params, K_e=None, B_e: float | None = None, w=None) -> BodeData:
    K = np.geomspace(1e2, 1e9, 8) if K_e is None else np.asarray(K_e, float)
    b = params.environment.B_e if B_e is None else float(B_e)
    B = np.full(K.size, b)
    w = np.geomspace(1e-1, 1e4, 600) if w is None else np.asarray(w, float)
    loop = ideal_loop(params, K, B)
    W = np.broadcast_to(w, (K.size, w.size)).copy()
    sl = sampled_loop(params, K, B)
    nyq = math.pi / sl.dt
    Ls = np.full(W.shape, np.nan + 0j)
    cols = w < nyq
    Ls[:, cols] = sl.L.response(W[:, cols])
    return BodeData(w, K, B, loop.L.response(W), loop.S.response(W), loop.T.response(W),
                    loop.Fs_Fr.response(W), Ls, sl.dt)


def analyse(params: Params, K_e=None, B_e_values=None, full_order: bool = True,
            robustness: bool = True) -> FrequencyAnalysis:
    """Frequency-domain analysis of the paper's loop over environment stiffness.

    Parameters
    ----------
    params : Params
        Parameter set; everything is computed from it.
    K_e : array_like, optional
        Stiffness sweep [N/m]; default :func:`default_K_e_grid` (241 points, 1e2-1e9) plus
        the file's ``K_e``, ``K_e_rigid`` and ``K_e_final`` where they are not on it (their
        rows carry ``"from_file": true``).
    B_e_values : sequence of float, optional
        Dampings [N s/m]; default :func:`default_B_e_values`.
    full_order, robustness : bool
        Include the full-order loop and the robustness sweeps (when available).

    Returns
    -------
    FrequencyAnalysis
    """
    ideal = ideal_sweep(params, K_e, B_e_values)
    sampled = sampled_sweep(params, ideal)
    pas = passivity_ideal(params)
    notes = [
        "Ideal inner loop (Proposition 1, x_cyl = x_c): L = G/Z_t broken at the force error E, "
        "G = Z_e K_s/(Z_e + K_s); x_r = F_r/K_es is a feedforward and does not enter L.",
        "Margins follow python-control's stability_margins: gain margin as a ratio (null when "
        "infinite), phase margin in degrees at the gain crossover with the smallest |pm|.",
        "Bandwidth is that of T = L/(1+L); F_s/F_r itself is biproper with high-frequency gain "
        "K_s/K_es >= 1 (the feedforward acts through the spring at once), so it has none.",
        "m_load enters the ideal loop through Z_e; the bulk moduli and the pump displacement "
        "D_p do not appear in it at all (Proposition 1 removes the hydraulics).",
        f"Sampled loop: dt = {params.run.dt:g} s, ZOH on x_c, spring force sampled at t_k^-, "
        "impedance filter 1/Z_t by Tustin (the simulator advances its filter by forward "
        "Euler; sampled_filter_comparison gives the Tustin, ZOH and Euler loops).",
        "The default K_e grid also carries the file's K_e, K_e_rigid and K_e_final (rows with "
        "from_file = true).",
    ]
    fo = None
    if full_order:
        fo = _full_order(params)
    rb = None
    if robustness:
        rb = _robustness(params, ideal)
    return FrequencyAnalysis(params.title, ideal, sampled, pas, _bode_data(params), fo, rb,
                             tuple(notes), _filter_comparison(params, ideal, sampled), params)


_FILTER_EVERY = 6


def _filter_comparison(params: Params, ideal: IdealSweep, sampled: SampledSweep,
                       every: int = _FILTER_EVERY) -> dict:
    """Smallest margins of the 1 kHz loop with the Tustin, ZOH and forward-Euler filter."""
    sel = np.arange(0, ideal.loop.K_e.size, every)
    K, B = ideal.loop.K_e[sel], ideal.loop.B_e[sel]
    out = {}
    for meth in ("tustin", "zoh", "euler"):
        if meth == sampled.loop.filter_method:
            pm, dm = sampled.margins.pm[sel], sampled.margins.delay_margin[sel]
        else:
            mg = margins(sampled_loop(params, K, B, filter_method=meth).L)
            pm, dm = mg.pm, mg.delay_margin
        ok = np.isfinite(pm)
        out[meth] = {"min_phase_margin_deg": _num(np.min(pm[ok])) if ok.any() else None,
                     "min_delay_margin_s": _num(np.min(dm)),
                     "n_points": int(sel.size)}
        if meth != sampled.loop.filter_method:
            lp = sampled_loop(params, K, B, filter_method=meth).L
            out[meth]["all_stable"] = bool(np.all(
                _asymptotically_stable(np.linalg.eigvals(lp.closed_loop_A()), lp.dt)))
        else:
            out[meth]["all_stable"] = bool(np.all(
                _asymptotically_stable(np.linalg.eigvals(sampled.loop.L.closed_loop_A()[sel]),
                                       sampled.loop.dt)))
    cont = ideal.margins.pm[sel]
    out["continuous"] = {"min_phase_margin_deg": _num(np.min(cont[np.isfinite(cont)])),
                         "min_delay_margin_s": _num(np.min(ideal.margins.delay_margin[sel])),
                         "n_points": int(sel.size)}
    return out


def _full_order_points(params: Params):
    """Operating points ``(F_op [N], x_cyl [m])`` and stiffnesses [N/m] of the full-order study."""
    F = params.reference.F_max
    xl = params.plant.x_lim1
    ops = ((0.0, 0.0), (0.5 * F, 0.0), (F, 0.5 * xl), (F, -0.5 * xl))
    K = tuple(float(k) for k in np.geomspace(1e3, 1e7, 5))
    return ops, K


@dataclass(frozen=True)
class FullOrderStudy:
    """Full-order (C1, C2) loops at several operating points and stiffnesses, continuous and
    sampled; rows for summary.json, port passivity, and the comparison with the ideal loop."""

    rows: list
    sampled_rows: list
    passivity: tuple
    loops: tuple
    skipped: tuple
    notes: tuple
    dt: float
    passivity_point: dict = field(default_factory=dict)

    def checks(self, a: "FrequencyAnalysis") -> list[Check]:
        return [_check_prop1(a, self), _check_c2_stability(self), _check_c1_sampled(self),
                _check_fo_passivity(self, "C1"), _check_fo_passivity(self, "C2")]


def _fo_row(fo: FullOrderLoop, L: StateSpaceBatch, controller: str, loop: str, dt=None,
            A_cl=None) -> dict:
    mg = margins(L)
    A = fo.A_cl if A_cl is None else A_cl
    poles = np.linalg.eigvals(A)
    row = _loop_rows(fo.K_e, fo.B_e, mg, np.full(1, np.nan), poles, None, dt=dt)[0]
    row.pop("bandwidth_rad_s", None)
    row.update({"controller": controller, "loop": loop, "F_op": float(fo.op["F_op"][0]),
                "x_cyl": float(fo.op["x_cyl"][0]), "w_p_op_rad_s": float(fo.op["w_p"][0])})
    if dt is not None:
        row["dt_s"] = dt
        row["delay_margin_samples"] = _num(mg.delay_margin[0] / dt)
    return _round_row(row)


def _linearize_crosscheck(params, fo, ctrl, K, B, F, x, ideal, i) -> dict:
    """Compare with :mod:`hsea_analysis.linearize` (analytic Jacobians) when it is present.

    Returns the largest relative difference of ``L(jw)`` at the pump input over 0.1-1e4 rad/s
    and the largest relative deviation of the full-order ``F_s/F_r`` from the ideal loop's up
    to twice the ideal crossover.
    """
    from .linear import full_order_loop

    ll = full_order_loop(params, ctrl, F_op=F, K_e=K, B_e=B, x_cyl=x)
    w = np.geomspace(0.1, 1e4, 200)
    L1 = ll.loop_frequency_response(w)
    L2 = fo.L_wp.response(w, rows=np.zeros(w.size, int))
    out = {"linearize_loop_max_rel_diff": float(np.max(np.abs(L1 - L2) / np.abs(L2)))}
    w_hi = 2 * float(margins(RationalBatch(ideal.L.num[i:i + 1], ideal.L.den[i:i + 1])).wgc[0])
    if np.isfinite(w_hi):
        ww = np.geomspace(0.1, w_hi, 200)
        Tf = ll.frequency_response(ww)[:, 0]
        Ti = ideal.Fs_Fr.response(ww, rows=np.full(ww.size, i))
        out["Fs_Fr_max_rel_dev_from_ideal"] = float(np.max(np.abs(Tf - Ti) / np.abs(Ti)))
    return out


def _full_order(params: Params) -> FullOrderStudy:
    """Linearise C1 and C2 about the operating points of :func:`_full_order_points`."""
    ops, Ks = _full_order_points(params)
    B = params.environment.B_e
    dt = params.run.dt
    ideal = ideal_loop(params, np.array(Ks), np.full(len(Ks), B))
    mi = margins(ideal.L)
    ideal_pm = dict(zip(Ks, mi.pm))
    ideal_poles = dict(zip(Ks, closed_loop_poles(ideal.char)))
    rows, srows, loops, skipped = [], [], [], []
    for ctrl in ("C1", "C2"):
        for K in Ks:
            for F, x in ops:
                try:
                    fo = numeric_full_order(params, ctrl, K, B, F, x)
                except ValueError as exc:
                    skipped.append({"controller": ctrl, "K_e": K, "F_op": F, "x_cyl": x,
                                    "reason": str(exc)})
                    continue
                loops.append(fo)
                r = _fo_row(fo, fo.L_wp, ctrl, "w_p")
                r["ideal_phase_margin_deg"] = _num(ideal_pm[K])
                # how closely the full-order loop keeps the ideal loop's four poles
                q = np.linalg.eigvals(fo.A_cl[0])
                pi = ideal_poles[K]
                r["ideal_max_real_pole"] = float(pi.real.max())
                r["ideal_pole_match_rel"] = float(np.max(
                    np.min(np.abs(pi[:, None] - q[None, :]), axis=1) / np.abs(pi)))
                if fo.L_E is not None:
                    mE = margins(fo.L_E)
                    r["E_loop_gain_margin"] = _num(mE.gm[0])
                    r["E_loop_phase_margin_deg"] = _num(mE.pm[0])
                    r["E_loop_crossover_rad_s"] = _num(mE.wgc[0])
                    r["E_loop_disk_margin"] = _num(mE.disk_margin[0])
                    pmE, pmI = mE.pm[0], ideal_pm[K]
                    r["phase_margin_survival"] = (_num(pmE / pmI) if np.isfinite(pmE)
                                                  and np.isfinite(pmI) else None)
                r.update(_linearize_crosscheck(params, fo, ctrl, K, B, F, x, ideal, Ks.index(K)))
                rows.append(_round_row(r))
                Ld, Ad = sample_full_order(fo, dt)
                sr = _fo_row(fo, Ld, ctrl, "w_p_sampled", dt=dt, A_cl=Ad)
                srows.append(sr)
    # port passivity of each controller at the mid operating point and the nominal stiffness
    pas = []
    F_mid, x_mid = ops[1]
    for ctrl in ("C1", "C2"):
        try:
            fo = numeric_full_order(params, ctrl, params.environment.K_e, B, F_mid, x_mid)
        except ValueError:
            continue
        pas.append(passivity_statespace(fo.Y_port, label=f"full order {ctrl}"))
    notes = (
        "Full order: central finite differences of plant.rhs (derived hydraulics, d1 off) and "
        "of the compiled control law the simulator runs (estimator frozen at the true "
        "environment); C2's Jacobian agrees with the analytic one of pid_full_order.",
        "Loop 'w_p' is broken at the pump speed; for C2 'E_loop_*' break the outer loop at the "
        "force error, the counterpart of the ideal L = G/Z_t (C1's law also uses dE/dt, so "
        "that cut is not a proper loop gain for it).",
        f"Sampled full order: w_p held over dt = {dt:g} s (ZOH), controller states advanced "
        "by forward Euler, as in the simulator.",
    )
    return FullOrderStudy(rows, srows, tuple(pas), tuple(loops), tuple(skipped), notes, dt,
                          {"K_e": params.environment.K_e, "B_e": B, "F_op": F_mid,
                           "x_cyl": x_mid})


def _check_prop1(a: "FrequencyAnalysis", s: FullOrderStudy) -> Check:
    c1 = [r for r in s.rows if r["controller"] == "C1"]
    c2 = [r for r in s.rows if r["controller"] == "C2"]
    c1s = [r for r in s.sampled_rows if r["controller"] == "C1"]
    c1_ok = all(r["stable"] for r in c1)
    c2_ok = all(r["stable"] for r in c2)
    c1s_ok = all(r["stable"] for r in c1s)
    surv = [r["phase_margin_survival"] for r in c2 if r.get("phase_margin_survival") is not None]
    worst_c1 = max(c1, key=lambda r: r["max_real_pole"]) if c1 else None
    wc1 = min((r["crossover_rad_s"] for r in c1 if r["crossover_rad_s"]), default=None)
    match = max((r["ideal_pole_match_rel"] for r in c1), default=None)
    dev = max((r["Fs_Fr_max_rel_dev_from_ideal"] for r in c1
               if r.get("Fs_Fr_max_rel_dev_from_ideal") is not None), default=None)
    ok = c1_ok and c1s_ok
    return Check(
        id="freq-prop1-inner-loop", equations=(9, 13, 16, 17),
        claim="Proposition 1: the inner position loop is 'almost perfect', x_cyl ~ x_c, so the "
              "outer loop behaves as the ideal one.",
        verdict="confirmed" if ok else "gap",
        evidence=(f"C1 linearised about {len(c1)} points (K_e 1e3-1e7 N/m, several F_op, x_cyl): "
                  f"continuous stable at all = {c1_ok} (largest real pole "
                  f"{_fmt(worst_c1 and worst_c1['max_real_pole'], ' 1/s')}; it keeps the "
                  f"ideal loop's four poles to {_fmt(match)} relative and its F_s/F_r "
                  f"to {_fmt(dev)} up to twice the crossover); at dt = {s.dt:g} s "
                  f"stable at all = {c1s_ok} (largest |z| "
                  f"{_fmt(max((r['max_abs_z_pole'] for r in c1s), default=None))}); w_p-loop "
                  f"crossover {_fmt(wc1, ' rad/s')} "
                  f"vs Nyquist {math.pi / s.dt:.4g} rad/s. C2: stable at all = {c2_ok}; outer-loop "
                  f"phase margin kept from the ideal loop: "
                  f"{_fmt(min(surv) if surv else None)} to {_fmt(max(surv) if surv else None)} "
                  f"(ratio full/ideal)."),
        consequence=("The DRC inner loop reproduces the ideal outer loop in continuous time, but "
                     "its crossover lies above the 1 kHz Nyquist frequency: sampled at the "
                     "paper's 1 ms the linearised C1 loop is unstable, so Proposition 1 holds "
                     "only for (near-)continuous control." if c1_ok and not c1s_ok else
                     "Proposition 1 is borne out by the full-order loop." if ok else
                     "The full-order C1 loop is unstable: Proposition 1 fails."),
        section="frequency")


def _check_c2_stability(s: FullOrderStudy) -> Check:
    c2 = [r for r in s.rows if r["controller"] == "C2"]
    n_unst = sum(1 for r in c2 if not r["stable"])
    worst = max(c2, key=lambda r: r["max_real_pole"]) if c2 else None
    return Check(
        id="freq-c2-full-order", equations=(37,),
        claim="Section 4.2: C2 (PID inner loop with the impedance model) tracks the force, only "
              "with a larger error and slower convergence than C1.",
        verdict="confirmed" if n_unst == 0 else "not-reproduced",
        evidence=(f"{n_unst} of {len(c2)} C2 linearisations unstable; largest real pole "
                  f"{_fmt(worst and worst['max_real_pole'], ' 1/s')} at K_e = "
                  f"{_fmt(worst and worst['K_e'])} N/m, F_op = {_fmt(worst and worst['F_op'])} N "
                  f"(pump displacement D_p is assumed, see paper.toml; the PID gain acts "
                  f"through D_p, see the robustness sweep)."),
        consequence=("With the assumed D_p the PID inner loop is too slow for the impedance "
                     "loop around it: the linearised C2 loop has a slowly growing oscillation, "
                     "visible in a long simulation." if n_unst else
                     "C2 is stable at every operating point examined."),
        section="frequency")


def _check_fo_passivity(s: FullOrderStudy, ctrl: str) -> Check:
    """Port passivity of the full-order (continuous) loop of ``ctrl`` (C1 or C2)."""
    p = next((q for q in s.passivity if q.label == f"full order {ctrl}"), None)
    name = {"C1": "the DRC (9)-(13)", "C2": "the position PID (37) with the impedance model"}[ctrl]
    if p is None:
        verdict, ev = "untestable", "the operating point could not be linearised."
        cons = "No full-order passivity verdict: the linearisation failed."
    else:
        verdict = "confirmed" if p.verdict == "passive" else "gap"
        ev = (f"port admittance Y = V_load/F_env of the linearised continuous loop (environment "
              f"removed; K_e = {s.passivity_point.get('K_e', float('nan')):g} N/m sets the "
              f"operating point, F_op = {s.passivity_point.get('F_op', float('nan')):g} N): "
              f"stable = {p.stable}; min Re Y/max|Y| = {p.min_re:.3g}; bands with Re Y < 0: "
              f"{p.bands or 'none'}; control.ispassive: {p.ispassive}.")
        cons = (f"With {name} the full-order actuator port is " +
                ("positive real: coupled stability with every passive environment holds beyond "
                 "the ideal loop." if p.verdict == "passive" else
                 ("not positive real" + (f" (Re Y < 0 on {len(p.bands)} band(s))" if p.bands
                                         else "") + ("" if p.stable else
                                                     " and the uncoupled port is unstable") +
                  ": the ideal loop's passivity does not carry over; coupled stability must be "
                  "checked environment by environment.")))
    return Check(
        id=f"freq-port-passivity-{ctrl.lower()}", equations=(13, 26, 27, 30) if ctrl == "C1"
        else (26, 27, 37),
        claim=f"The controller interacts safely with an unknown environment (title, Remark 3), "
              f"read for the full-order continuous loop of {ctrl} ({name}).",
        verdict=verdict, evidence=ev, consequence=cons, section="frequency")


def _check_c1_sampled(s: FullOrderStudy) -> Check:
    c1s = [r for r in s.sampled_rows if r["controller"] == "C1"]
    ok = all(r["stable"] for r in c1s)
    zmax = max((r["max_abs_z_pole"] for r in c1s), default=None)
    return Check(
        id="freq-c1-sampled-1khz", equations=(13, 36),
        claim="Section 4.1: the controllers run at the fundamental sample time 0.001 s.",
        verdict="confirmed" if ok else "not-reproduced",
        evidence=(f"C1 sampled at {s.dt:g} s (ZOH on w_p, Euler filter): stable at "
                  f"{sum(r['stable'] for r in c1s)} of {len(c1s)} points; largest |z| = "
                  f"{_fmt(zmax)}."),
        consequence=("The DRC with the gains (36) cannot run at 1 kHz with a zero-order hold; "
                     "the paper's Simulink model must have evaluated it (nearly) continuously."
                     if not ok else "C1 runs stably at 1 kHz."),
        section="frequency")


@dataclass(frozen=True)
class RobustnessStudy:
    """Margins against the plant/controller bulk-modulus ratio, m_load and D_p.

    ``sweeps[name]`` holds ``values`` (the swept quantity), ``unit``, and per loop label
    (``ideal``, ``C1 w_p``, ``C2 w_p``, ``C2 E``, ``C1 w_p 1 kHz`` ...) the lists
    ``phase_margin_deg``, ``gain_margin_db`` and ``stable``.
    """

    sweeps: dict
    point: dict
    pm_limit: float = PM_LIMIT_DEG
    gm_limit_db: float = GM_LIMIT_DB

    def summary(self) -> dict:
        out = {"operating_point": self.point, "limits": {"phase_margin_deg": self.pm_limit,
                                                         "gain_margin_db": self.gm_limit_db}}
        for name, sw in self.sweeps.items():
            out[name] = {**sw, "below_limits": self.below(name)}
        return out

    def below(self, name: str) -> dict:
        """Swept values where a loop is unstable or has pm < limit or |gm| < limit (dB)."""
        sw = self.sweeps[name]
        res = {}
        for lab in sw["phase_margin_deg"]:
            bad = []
            for v, pm, gm, st in zip(sw["values"], sw["phase_margin_deg"][lab],
                                     sw["gain_margin_db"][lab], sw["stable"][lab]):
                if st is None:  # operating point not computable: no verdict either way
                    continue
                if (not st) or (pm is not None and pm < self.pm_limit) or (
                        gm is not None and abs(gm) < self.gm_limit_db):
                    bad.append(v)
            res[lab] = bad
        return res

    def checks(self) -> list[Check]:
        out = self._check_beta()
        dp = self.sweeps.get("D_p")
        if dp is not None and "C2 w_p" in dp["stable"]:
            out.append(self._check_pump_displacement(dp))
        return out

    def _check_pump_displacement(self, dp: dict) -> Check:
        vals = dp["values"]
        st = dp["stable"]["C2 w_p"]
        st_d = dp["stable"].get("C2 w_p 1 kHz", [None] * len(vals))
        D0 = self.point.get("D_p", float("nan"))
        known = [(v, s) for v, s in zip(vals, st) if s is not None]
        ok_v = [v for v, s in known if s]
        ok_d = [v for v, s in zip(vals, st_d) if s]
        n_excl = len(vals) - len(known)
        i0 = int(np.argmin([abs(math.log(v / D0)) for v in vals])) if vals and D0 > 0 else -1
        at_file = st[i0] if i0 >= 0 and abs(vals[i0] - D0) <= 1e-9 * D0 else None
        # contiguous runs of stable sweep points (computable points only)
        runs, cur = [], []
        for v, s_ in known:
            if s_:
                cur.append(v)
            elif cur:
                runs.append(cur)
                cur = []
        if cur:
            runs.append(cur)
        rng = (" and ".join(f"[{r[0]:.3g}, {r[-1]:.3g}]" for r in runs) if runs else "empty")
        if at_file is None:
            verdict = "untestable"
            cons = ("The C2 loop could not be linearised at the file's D_p, so the sweep gives "
                    "no verdict on it.")
        else:
            verdict = "confirmed" if at_file else "not-reproduced"
            cons = ("Whether C2 works as the paper shows depends on the unstated D_p; with the "
                    "file's value " + ("the linearised C2 loop is stable." if at_file else
                                       "it is not (see freq-c2-full-order).") +
                    (f" C2 is stable for D_p in {rng} m^3/rad of the sweep." if ok_v else
                     " C2 is unstable at every D_p swept."))
        return Check(
            id="freq-robust-pump-displacement", equations=(2, 3, 37),
            claim="Section 4.1.1: the PID gains of C2 were tuned for the best tracking "
                  "(the pump displacement D_p they act through is not given): with the file's "
                  "D_p the tuned C2 loop is stable.",
            verdict=verdict,
            evidence=(f"D_p swept over {min(vals):.3g}-{max(vals):.3g} m^3/rad (file value "
                      f"{D0:.3g}, stable there: {at_file}): C2 stable (continuous) at "
                      f"{len(ok_v)} of {len(known)} computable points, stable runs of the sweep "
                      f"{rng}, D_p = {[float(f'{v:.3g}') for v in ok_v]}; at 1 kHz at "
                      f"{[float(f'{v:.3g}') for v in ok_d]}; {n_excl} point(s) excluded "
                      f"(no equilibrium could be computed); C1 divides D_p out (its margins do "
                      f"not change)."),
            consequence=cons,
            section="frequency")

    def _check_beta(self) -> list[Check]:
        sw = self.sweeps.get("beta_ratio")
        if sw is None:
            return []
        ideal_pm = [v for v in sw["phase_margin_deg"]["ideal"] if v is not None]
        c1_all = sw["stable"].get("C1 w_p", [])
        c1 = [s for s in c1_all if s is not None]
        c1d = [s for s in sw["stable"].get("C1 w_p 1 kHz", []) if s is not None]
        n_excl = len(c1_all) - len(c1)
        spread = (max(ideal_pm) - min(ideal_pm)) if ideal_pm else None
        ok = bool(c1) and all(c1)
        if not c1:
            verdict = "untestable"
            cons = "No operating point of the sweep could be linearised: no verdict."
        else:
            verdict = "confirmed" if ok else "gap"
            cons = (("In continuous time the mismatch is absorbed by the DRC at every ratio "
                     "swept" if ok else
                     f"The DRC is unstable at {len(c1) - sum(c1)} of {len(c1)} bulk-modulus "
                     "ratios swept: the mismatch is not absorbed") +
                    ("; it does not change the ideal loop at all, which Proposition 1 takes as "
                     "the model." if spread is not None and spread <= 1e-9 * max(
                         1.0, max(abs(v) for v in ideal_pm)) else
                     f"; the ideal loop's phase margin moves by {_fmt(spread, ' deg')}."))
        return [Check(
            id="freq-robust-bulk-modulus", equations=(3, 4, 5, 13),
            claim="Section 4.1.2 / Remark 1: the controller's bulk modulus (7e8 Pa) differs from "
                  "the plant's, and the DRC is robust to it.",
            verdict=verdict,
            evidence=(f"plant/controller bulk-modulus ratio {min(sw['values']):.3g}-"
                      f"{max(sw['values']):.3g}: continuous C1 stable at "
                      f"{sum(c1)} of {len(c1)} computable points ({n_excl} excluded: no "
                      f"equilibrium could be computed); C1 at 1 kHz stable at "
                      f"{sum(c1d)} of {len(c1d)}; ideal-loop phase margin "
                      f"varies by {_fmt(spread, ' deg')} (the bulk moduli do not appear in it)."),
            consequence=cons,
            section="frequency")]


def _robustness(params: Params, ideal: "IdealSweep" = None, n: int = 7) -> RobustnessStudy:
    """Sweep the bulk-modulus ratio, m_load and D_p about the nominal operating point."""
    K, B = params.environment.K_e, params.environment.B_e
    F, x = 0.5 * params.reference.F_max, 0.0
    dt = params.run.dt
    pl = params.plant
    sweeps = {
        "beta_ratio": ("", np.geomspace(0.25, 4.0, n),
                       lambda p, v: p.replace("plant", beta_e=v * p.controller.beta_e)),
        "m_load": ("kg", pl.m_load * np.geomspace(0.1, 10.0, n),
                   lambda p, v: p.replace("plant", m_load=v)),
        "D_p": ("m^3/rad", _with_values(pl.D_p * np.geomspace(0.1, 100.0, n), [pl.D_p]),
                lambda p, v: p.replace("plant", D_p=v)),
    }
    out = {}
    for name, (unit, values, apply) in sweeps.items():
        res = {k: {} for k in ("phase_margin_deg", "gain_margin_db", "stable")}

        def put(lab, pm, gm, st):
            res["phase_margin_deg"].setdefault(lab, []).append(_num(pm))
            g = float(gm)
            res["gain_margin_db"].setdefault(lab, []).append(
                _num(20 * math.log10(g)) if math.isfinite(g) and g > 0 else None)
            res["stable"].setdefault(lab, []).append(None if st is None else bool(st))

        for v in values:
            p = apply(params, float(v))
            il = ideal_loop(p, [K], [B])
            mi = margins(il.L)
            put("ideal", mi.pm[0], mi.gm[0], bool(_asymptotically_stable(closed_loop_poles(il.char))[0]))
            for ctrl in ("C1", "C2"):
                try:
                    fo = numeric_full_order(p, ctrl, K, B, F, x)
                except ValueError:
                    # no equilibrium there: recorded as not computed (None), not as unstable
                    put(f"{ctrl} w_p", np.nan, np.nan, None)
                    if ctrl == "C2":
                        put(f"{ctrl} E", np.nan, np.nan, None)
                    put(f"{ctrl} w_p 1 kHz", np.nan, np.nan, None)
                    continue
                m = margins(fo.L_wp)
                put(f"{ctrl} w_p", m.pm[0], m.gm[0],
                    bool(_asymptotically_stable(np.linalg.eigvals(fo.A_cl[0])[None])[0]))
                if fo.L_E is not None:
                    mE = margins(fo.L_E)
                    put(f"{ctrl} E", mE.pm[0], mE.gm[0],
                        bool(_asymptotically_stable(np.linalg.eigvals(fo.A_cl[0])[None])[0]))
                Ld, Ad = sample_full_order(fo, dt)
                md = margins(Ld)
                put(f"{ctrl} w_p 1 kHz", md.pm[0], md.gm[0],
                    bool(_asymptotically_stable(np.linalg.eigvals(Ad[0])[None], dt)[0]))
        out[name] = {"values": [float(v) for v in values], "unit": unit, **res}
    point = {"K_e": K, "B_e": B, "F_op": F, "x_cyl": x,
             "controller_beta_e": params.controller.beta_e, "D_p": pl.D_p,
             "m_load": pl.m_load, "plant_beta_e": pl.beta_e}
    return RobustnessStudy(out, point)


# ----------------------------------------------------------------------------- checks


def _fmt(x, unit="", digits=4):
    return "n/a" if x is None else f"{x:.{digits}g}{unit}"


def _check_stability(a: FrequencyAnalysis) -> Check:
    rows = a.ideal.rows
    ex = _extremes(rows)
    agree = all(r["stable"] == r["routh_stable"] for r in rows)
    ok = ex["all_stable"] and agree
    mrp = ex["max_real_pole"]
    return Check(
        id="freq-thm1-ideal-stability", equations=(26, 27, 31, 33),
        claim="Theorem 1: with x_c = x_r + x_p and the impedance filter (26), the force error "
              "converges for any environment (implicitly: the ideal loop is stable for every K_e).",
        verdict="confirmed" if ok else "gap",
        derived=r"Z_t Z_e + K_s (Z_t + Z_e) \text{ Hurwitz}",
        evidence=(f"{ex['n_points']} points, K_e in [{min(r['K_e'] for r in rows):.3g}, "
                  f"{max(r['K_e'] for r in rows):.3g}] N/m, B_e in "
                  f"{sorted({r['B_e'] for r in rows})} N s/m: all stable = {ex['all_stable']}; "
                  f"largest real part of a closed-loop pole {_fmt(mrp and mrp['value'], ' 1/s')} "
                  f"(K_e = {_fmt(mrp and mrp['K_e'])} N/m); Routh-Hurwitz agrees with the "
                  f"poles at every point: {agree}."),
        consequence=("The ideal loop is stable for every stiffness swept, as Theorem 1 needs; "
                     "it is a quartic with positive coefficients whose Hurwitz determinants stay "
                     "positive." if ok else
                     "Theorem 1's convergence fails where the ideal loop is unstable."),
        section="frequency")


def _check_margins(a: FrequencyAnalysis) -> Check:
    ex = _extremes(a.ideal.rows)
    pm = ex["min_phase_margin_deg"]
    gm = ex["min_gain_margin"]
    dm = ex["min_disk_margin"]
    gm_db = None if gm is None else 20 * math.log10(gm["value"])
    low_pm = pm is not None and pm["value"] < PM_LIMIT_DEG
    low_gm = gm_db is not None and gm_db < GM_LIMIT_DB
    n_low = sum(1 for r in a.ideal.rows if r["phase_margin_deg"] is not None
                and r["phase_margin_deg"] < PM_LIMIT_DEG)
    zmin = ex["min_dominant_damping"]
    return Check(
        id="freq-robust-stiffness-margins", equations=(26, 35),
        claim="Introduction and Remark 3: the method is robust with respect to uncertainty in "
              "the environment stiffness.",
        verdict="gap" if (low_pm or low_gm) else "confirmed",
        derived=r"L(s) = \frac{K_s Z_e}{Z_t (Z_e + K_s)}",
        evidence=(f"smallest phase margin {_fmt(pm and pm['value'], ' deg')} at K_e = "
                  f"{_fmt(pm and pm['K_e'])} N/m, B_e = {_fmt(pm and pm['B_e'])} N s/m; "
                  f"{n_low} of {len(a.ideal.rows)} points below {PM_LIMIT_DEG:g} deg; gain "
                  f"margin {'infinite everywhere' if gm is None else _fmt(gm_db, ' dB')}; "
                  f"smallest disk margin {_fmt(dm and dm['value'])}; least damping of the "
                  f"dominant pair {_fmt(zmin and zmin['value'])}."),
        consequence=("Stability holds for every K_e but the margins are small: with (35) the "
                     "loop crosses over where |Z_t| = K_s and Z_t's phase is near 160 deg, so "
                     "the paper's robustness is nominal stability, not a margin; the design gives "
                     "no guarantee against unmodelled lag (sampling, the real inner loop)."
                     if (low_pm or low_gm) else
                     "The ideal loop keeps at least the usual margins over the whole sweep."),
        section="frequency")


def _static_force_error(params: Params, K_e: np.ndarray, F_r: float, x_e: float,
                        K_es_hat=None) -> np.ndarray:
    """Static force error [N] of the ideal loop with the environment at ``x_e`` [m].

    Solves the DC equations of the derived loop, not a closed form: load balance
    ``K_s (x_c - x_l) - K_e (x_l - x_e) = 0`` (30), ``F_s = K_s (x_c - x_l)``,
    ``x_c = x_r + E/K_t`` (26)-(27) at s = 0, ``E = F_r - F_s`` (25), with the feedforward
    ``x_r = x_e + F_r/K_es`` (28), ``K_es`` of (29) unless ``K_es_hat`` [N/m] is given.
    Unknowns ``(x_l, x_c, F_s, E)``.
    """
    Ks, Kt = params.plant.K_s, params.impedance.K_t
    K_e = np.asarray(K_e, float)
    n = K_e.size
    K_es = K_e * Ks / (K_e + Ks) if K_es_hat is None else np.broadcast_to(
        np.asarray(K_es_hat, float), (n,))
    x_r = x_e + F_r / K_es
    M = np.zeros((n, 4, 4))
    rhs = np.zeros((n, 4))
    M[:, 0, 0], M[:, 0, 1] = -(Ks + K_e), Ks
    rhs[:, 0] = -K_e * x_e
    M[:, 1, 0], M[:, 1, 1], M[:, 1, 2] = Ks, -Ks, 1.0
    M[:, 2, 1], M[:, 2, 3] = 1.0, -1.0 / Kt
    rhs[:, 2] = x_r
    M[:, 3, 2], M[:, 3, 3] = 1.0, 1.0
    rhs[:, 3] = F_r
    return np.linalg.solve(M, rhs[..., None])[:, 3, 0]


def _check_ess(a: FrequencyAnalysis) -> Check:
    loop = a.ideal.loop
    n = loop.K_e.size
    e0 = np.abs(loop.E_Fr.response(np.zeros(n), rows=np.arange(n)))
    p = a.params
    Ku = np.unique(loop.K_e)
    if p is not None:
        F_r = p.reference.F_max
        x_e = p.environment.x_e if p.environment.x_e != 0 else 0.01 * p.plant.x_lim2
        e_xe = np.abs(_static_force_error(p, Ku, F_r, x_e)) / F_r
    else:  # an analysis assembled without its parameters: the transfer function only
        F_r, x_e, e_xe = float("nan"), float("nan"), np.zeros(0)
    ok = bool(np.all(e0 < 1e-9)) and bool(np.all(e_xe < 1e-9))
    return Check(
        id="freq-eq33-dc-error", equations=(25, 28, 29, 33),
        claim="The derived (sign-corrected) force error E(s) of (33), with the feedforward "
              "x_r = x_e + F_r/K_es (28) and the true K_es (29), has no static error "
              "(the printed (34) is checked by the ledger's eq34-ess).",
        verdict="confirmed" if ok else "not-reproduced",
        derived=r"rac{E}{F_r}(0) = rac{Z_t(0)\,(K_{es}K_s + K_e(K_{es} - K_s))}"
                r"{K_{es}\,\chi(0)} = 0",
        evidence=(f"max |E/F_r(0)| of the derived transfer function over {n} points (x_e = 0) = "
                  f"{float(e0.max()):.3g}; static equations of the derived loop solved with "
                  f"x_e = {x_e:g} m, F_r = {F_r:g} N at {Ku.size} stiffnesses: max |e_ss|/F_r = "
                  f"{float(e_xe.max()):.3g}."),
        consequence=("With the true K_es in (28) the derived loop has zero static force error for "
                     "every K_e and any x_e; the x_e term left in the printed (34) comes from the "
                     "sign error in (31), not from the design." if ok else
                     "The derived loop keeps a static force error: the feedforward (28) does not "
                     "cancel it."),
        section="frequency")


def _check_sampled(a: FrequencyAnalysis) -> Check:
    rows = a.sampled.rows
    ex = _extremes(rows)
    pm = ex["min_phase_margin_deg"]
    dpm = [r["delta_phase_margin_deg"] for r in rows if r["delta_phase_margin_deg"] is not None]
    gm = ex["min_gain_margin"]
    dmin = ex["min_delay_margin_s"]
    eul = a.filter_comparison.get("euler") or {}
    ok_euler = eul.get("all_stable")
    ok = ex["all_stable"] and ok_euler is not False
    return Check(
        id="freq-sampled-1khz", equations=(26, 27),
        claim="Section 4.1: the controller runs at the fundamental sample time 0.001 s; the "
              "continuous-time proof is taken to carry over.",
        verdict="confirmed" if ok else "gap",
        evidence=(f"dt = {a.sampled.loop.dt:g} s, ZOH on x_c, impedance filter 1/Z_t discretised "
                  f"by {a.sampled.loop.filter_method} (the simulator advances its filter by "
                  f"forward Euler: with the Euler filter smallest phase margin "
                  f"{_fmt((a.filter_comparison.get('euler') or {}).get('min_phase_margin_deg'), ' deg')}"
                  f" on every {_FILTER_EVERY}th point): all stable = {ok}; "
                  f"smallest phase margin {_fmt(pm and pm['value'], ' deg')}; phase margin lost "
                  f"to sampling between {_fmt(-max(dpm) if dpm else None, ' deg')} and "
                  f"{_fmt(-min(dpm) if dpm else None, ' deg')}; the sampled loop gains a finite "
                  f"gain margin, smallest {_fmt(gm and 20 * math.log10(gm['value']), ' dB')}; "
                  f"smallest delay margin {_fmt(dmin and dmin['value'], ' s')} = "
                  f"{_fmt(dmin and dmin['value'] / a.sampled.loop.dt, ' samples')}; with the "
                  f"Euler filter all stable = {ok_euler}."),
        consequence=(f"At {a.sampled.loop.dt:g} s the ideal loop stays stable over the sweep "
                     f"(Tustin and Euler filter), with "
                     f"{_fmt(-max(dpm) if dpm else None, ' deg')} to "
                     f"{_fmt(-min(dpm) if dpm else None, ' deg')} less phase margin (Tustin) "
                     f"than in continuous time." if ok else
                     "Sampling destabilises the loop for part of the sweep."),
        section="frequency")


def _check_passivity(a: FrequencyAnalysis) -> Check:
    p = a.passivity
    return Check(
        id="freq-port-passivity-ideal", equations=(26, 27, 30),
        claim="The controller interacts safely with an unknown environment (title, Remark 3), "
              "read for the ideal inner loop (x_cyl = x_c) of Theorem 1.",
        verdict="confirmed" if p.verdict == "passive" else "gap",
        derived=r"Z(s) = m_{load}s + \frac{K_s Z_t}{s\,(Z_t + K_s)},\quad "
                r"\mathrm{Re}\,Z(j\omega) = "
                r"\frac{B_t K_s^2/\omega^2}{|K_s/j\omega + Z_t/j\omega|^2}",
        evidence=(f"port admittance Y = 1/Z: stable = {p.stable}; min Re Y/max|Y| = "
                  f"{p.min_re:.3g}; bands with Re Y < 0: {p.bands or 'none'}; "
                  f"control.ispassive: {p.ispassive}."),
        consequence=_colgate_hogan_text(p),
        section="frequency")
