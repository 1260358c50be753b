"""Sweeps of the ideal loop, continuous and sampled at dt, over K_e x B_e; Bode data."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..checks import num
from ..linear.sampled import zoh
from ..linear.systems import StateSpaceBatch
from ..params import Params
from .ideal import IdealLoop, _ideal_loop_rows, _load_spring_ss, ideal_loop
from .polys import _asymptotically_stable, _dominant, bandwidth, closed_loop_poles, routh_stable
from .stability_margins import Margins, margins
from .study import (
    BODE_K_E_GRID,
    BODE_W_GRID,
    FILE_VALUE_RTOL,
    FILTER_COMPARISON_EVERY,
    FROM_FILE_RTOL,
    default_B_e_values,
    default_K_e_grid,
)

__all__ = [
    "BodeData",
    "IdealSweep",
    "SampledLoop",
    "SampledSweep",
    "ideal_margin_rows",
    "ideal_sweep",
    "sampled_loop",
    "sampled_sweep",
]


def _margin_fields(K_e, B_e, mg: Margins, i: int) -> dict:
    """The margin columns of row ``i`` of a sweep table (unrounded)."""
    gm = float(mg.gm[i])
    return {
        "K_e": float(K_e[i]), "B_e": float(B_e[i]),
        "gain_margin": None if not math.isfinite(gm) else gm,
        "gain_margin_db": None if not math.isfinite(gm) else 20 * math.log10(gm),
        "phase_crossover_rad_s": num(mg.wpc[i]),
        "phase_margin_deg": num(mg.pm[i]),
        "crossover_rad_s": num(mg.wgc[i]),
        "n_gain_crossovers": int(mg.n_gain_crossovers[i]),
        "stability_margin": num(mg.sm[i]),
        "sensitivity_peak": num(mg.sensitivity_peak[i]),
        "disk_margin": num(mg.disk_margin[i]),
        "disk_gain_margin_db": num(mg.disk_gain_margin_db[i]),
        "disk_phase_margin_deg": num(mg.disk_phase_margin_deg[i]),
        "disk_margin_rad_s": num(mg.w_disk[i]),
        "delay_margin_s": num(mg.delay_margin[i]),
    }


def _loop_rows(K_e, B_e, mg: Margins, bw, poles, routh, dt=None) -> list[dict]:
    """JSON rows of the sweep table."""
    maxre, zeta, wn, zmin = _dominant(poles, dt)
    stable = _asymptotically_stable(poles, dt)
    rows = []
    for i in range(len(K_e)):
        row = _margin_fields(K_e, B_e, mg, i)
        row.update({
            "bandwidth_rad_s": num(bw[i]),
            "max_real_pole": float(maxre[i]),
            "dominant_damping": float(zeta[i]),
            "dominant_wn_rad_s": float(wn[i]),
            "min_damping": float(zmin[i]),
            "stable": bool(stable[i]),
        })
        if routh is not None:
            row["routh_stable"] = bool(routh[i])
        if dt is not None:
            row["max_abs_z_pole"] = float(np.max(np.abs(poles[i])))
        rows.append(_round_row(row))
    return rows


#: rows per margins() call of :func:`ideal_margin_rows` (bounds the frequency grids' memory)
_MARGIN_BATCH_ROWS = 2048


def ideal_margin_rows(sweeps) -> list[list[dict]]:
    """The margin columns of :func:`ideal_sweep`'s rows for many sweeps, in batched calls.

    Parameters
    ----------
    sweeps : iterable of (Params, K_e, B_e_values)
        One :func:`ideal_sweep` each (``None`` for its default grid).

    Returns
    -------
    list of list of dict
        Per sweep, its rows' margin columns (the first columns of ``ideal_sweep(...).rows``,
        rounded as there: equal to them).  The loops of all sweeps are built and their margins
        found together; each row's loop, grid and root search depend on that row only.
    """
    cols, sizes = [], []
    for params, K_e, B_e_values in sweeps:
        Kv, Bv = _sweep_points(params, K_e, B_e_values)
        pl, imp = params.plant, params.impedance
        cols.append(np.stack(np.broadcast_arrays(pl.m_load, pl.K_s, imp.M_t, imp.B_t, imp.K_t,
                                                 Kv, Bv), axis=1))
        sizes.append(Kv.size)
    if not cols:
        return []
    X = np.concatenate(cols)
    rows: list = []
    for a in range(0, X.shape[0], _MARGIN_BATCH_ROWS):
        x = X[a:a + _MARGIN_BATCH_ROWS]
        loop = _ideal_loop_rows(*x.T)
        mg = margins(loop.L)
        rows += [_round_row(_margin_fields(loop.K_e, loop.B_e, mg, i)) for i in range(len(x))]
    ends = np.cumsum(sizes)
    return [rows[e - k:e] for e, k in zip(ends, sizes)]


def _round_row(row: dict, digits: int = 9) -> dict:
    """Round the floats of a JSON row to ``digits`` significant digits (small summary.json)."""
    return {k: (float(f"{v:.{digits}g}") if isinstance(v, float) else v) for k, v in row.items()}


def _file_K_e(params: Params) -> np.ndarray:
    """The parameter file's own stiffnesses [N/m]: ``K_e``, ``K_e_rigid``, ``K_e_final`` (> 0)."""
    env = params.environment
    vals = np.array([env.K_e, env.K_e_rigid, env.K_e_final], float)
    return np.unique(vals[np.isfinite(vals) & (vals > 0)])


def _with_values(grid: np.ndarray, extra: np.ndarray, rtol: float = FILE_VALUE_RTOL) -> np.ndarray:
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
        r["from_file"] = bool(np.any(np.abs(fk - r["K_e"]) <= FROM_FILE_RTOL * r["K_e"]))
    return IdealSweep(loop, mg, bw, poles, routh, rows)


def _tustin_filter(params: Params, dt: float, method: str):
    """Discrete impedance filter ``X_p/E = 1/Z_t`` as ``(a, b, c, d)`` (controllable form)."""
    imp = params.impedance
    A = np.array([[0.0, 1.0], [-imp.K_t / imp.M_t, -imp.B_t / imp.M_t]])
    B = np.array([[0.0], [1.0 / imp.M_t]])
    C = np.array([[1.0, 0.0]])
    if method == "zoh":
        a, b = zoh(A[None], B[None], dt)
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
    Ad, Bd = zoh(A, B, T)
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


def sampled_sweep(params: Params, ideal: IdealSweep, filter_method: str = "tustin"
                  ) -> SampledSweep:
    """Evaluate :func:`sampled_loop` on the ideal sweep's points and compare."""
    loop = sampled_loop(params, ideal.loop.K_e, ideal.loop.B_e, filter_method=filter_method)
    mg = margins(loop.L)
    poles = np.linalg.eigvals(loop.L.closed_loop_A())
    rows = _loop_rows(loop.K_e, loop.B_e, mg, np.full(loop.K_e.size, np.nan), poles, None,
                      dt=loop.dt)
    for r, rc, dmi in zip(rows, ideal.rows, mg.delay_margin):
        r.pop("bandwidth_rad_s")
        r["delay_margin_samples"] = num(dmi / loop.dt)
        r["dt_s"] = loop.dt
        r["filter"] = filter_method
        r["loop"] = "ideal_sampled"
        r["from_file"] = rc.get("from_file", False)
        for k in ("phase_margin_deg", "crossover_rad_s", "delay_margin_s", "disk_margin"):
            a, b = r[k], rc[k]
            r[f"delta_{k}"] = None if a is None or b is None else a - b
    return SampledSweep(loop, mg, poles, rows)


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


def _arg_extreme(rows: list[dict], key: str, pick=min):
    vals = [(r[key], r) for r in rows if r.get(key) is not None]
    if not vals:
        return None
    v, r = pick(vals, key=lambda t: t[0])
    return {"value": v, "K_e": r["K_e"], "B_e": r["B_e"]}


def _margin_extremes(rows: list[dict]) -> dict:
    """Smallest margins over a sweep's rows (their margin columns suffice) and where they occur."""
    return {"min_phase_margin_deg": _arg_extreme(rows, "phase_margin_deg"),
            "min_gain_margin": _arg_extreme(rows, "gain_margin"),
            "min_disk_margin": _arg_extreme(rows, "disk_margin"),
            "min_delay_margin_s": _arg_extreme(rows, "delay_margin_s")}


def _extremes(rows: list[dict]) -> dict:
    """Smallest margins over a sweep and where they occur."""
    return {**_margin_extremes(rows),
            "max_real_pole": _arg_extreme(rows, "max_real_pole", max),
            "min_dominant_damping": _arg_extreme(rows, "dominant_damping"),
            "all_stable": all(r["stable"] for r in rows),
            "n_points": len(rows)}


def _bode_data(params: Params, K_e=None, B_e: float | None = None, w=None) -> BodeData:
    K = np.geomspace(*BODE_K_E_GRID) if K_e is None else np.asarray(K_e, float)
    b = params.environment.B_e if B_e is None else float(B_e)
    B = np.full(K.size, b)
    w = np.geomspace(*BODE_W_GRID) if w is None else np.asarray(w, float)
    loop = ideal_loop(params, K, B)
    W = np.broadcast_to(w, (K.size, w.size)).copy()
    sl = sampled_loop(params, K, B)
    nyq = math.pi / sl.dt
    Ls = np.full(W.shape, np.nan + 0j)
    cols = w < nyq
    Ls[:, cols] = sl.L.response(W[:, cols])
    return BodeData(w, K, B, loop.L.response(W), loop.S.response(W), loop.T.response(W),
                    loop.Fs_Fr.response(W), Ls, sl.dt)


def _filter_comparison(params: Params, ideal: IdealSweep, sampled: SampledSweep,
                       every: int = FILTER_COMPARISON_EVERY) -> dict:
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
        out[meth] = {"min_phase_margin_deg": num(np.min(pm[ok])) if ok.any() else None,
                     "min_delay_margin_s": num(np.min(dm)),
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
    out["continuous"] = {"min_phase_margin_deg": num(np.min(cont[np.isfinite(cont)])),
                         "min_delay_margin_s": num(np.min(ideal.margins.delay_margin[sel])),
                         "n_points": int(sel.size)}
    return out
