"""The full-order study: the 5-state actuator with C1 or C2 linearised, continuous and sampled.

The loops are :func:`hsea_analysis.linear.full_order_loop` (analytic, sympy-generated
Jacobians); the sampled ones :meth:`~hsea_analysis.linear.LinearLoop.loop_wp` at ``dt``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..checks import Check
from ..linear import LinearLoop, full_order_loop
from ..linear.fd_check import loop_max_rel_diff
from ..linear.systems import RationalBatch, StateSpaceBatch
from ..model.equilibrium import x_e_for
from ..params import Params
from .claims import _check_c1_sampled, _check_c2_stability, _check_fo_passivity, _check_prop1
from .ideal import ideal_loop
from .passivity import passivity_statespace
from .polys import closed_loop_poles
from .stability_margins import margins
from .study import FULL_ORDER_K_E_GRID, FULL_ORDER_POINTS
from ..checks import num
from .sweeps import _loop_rows, _round_row

__all__ = ["FullOrderStudy", "port_passivity", "study_loop"]


def study_loop(params: Params, controller: str, K_e: float, B_e: float, F_op: float = 0.0,
               x_cyl: float = 0.0) -> LinearLoop:
    """:func:`~hsea_analysis.linear.full_order_loop` at one point of the study.

    Parameters
    ----------
    params : Params
        Parameter set (sweep it with ``params.replace``).
    controller : {"C1", "C2"}
    K_e, B_e : float
        Environment [N/m, N s/m], known to the controller.
    F_op, x_cyl : float
        Contact force [N] and piston position [m] of the equilibrium (``x_e`` is placed so
        that the equilibrium is there).

    Raises
    ------
    ValueError
        When the point has no equilibrium of the loop (its message is the skip reason).
    """
    if controller not in ("C1", "C2"):
        raise ValueError(f"controller must be 'C1' or 'C2'; got {controller!r}")
    if not K_e > 0:
        raise ValueError(f"K_e must be > 0 N/m; got {K_e!r}")
    pl = params.plant
    if abs(x_cyl) >= pl.x_lim1:
        raise ValueError(f"x_cyl must lie inside the stroke |x_cyl| < {pl.x_lim1:g} m; got {x_cyl}")
    x_e = x_e_for(x_cyl, F_op, K_e, pl.K_s)
    if not abs(x_e) < pl.x_lim2:
        raise ValueError(f"operating point needs x_e = {x_e:g} m outside |x_e| < x_lim2")
    try:
        return full_order_loop(params, controller, F_op=F_op, K_e=K_e, B_e=B_e, x_e=x_e)
    except RuntimeError as exc:
        raise ValueError(f"{controller}: no equilibrium at F_op = {F_op} N, x_cyl = {x_cyl} m "
                         f"({exc})") from exc


def _full_order_points(params: Params):
    """Operating points ``(F_op [N], x_cyl [m])`` and stiffnesses [N/m] of the full-order study."""
    F = params.reference.F_max
    xl = params.plant.x_lim1
    ops = tuple((fF * F, fx * xl) for fF, fx in FULL_ORDER_POINTS)
    K = tuple(float(k) for k in np.geomspace(*FULL_ORDER_K_E_GRID))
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

    def checks(self, a) -> list[Check]:
        """Verdicts of the study; ``a`` is the :class:`FrequencyAnalysis` it is part of."""
        return [_check_prop1(a, self), _check_c2_stability(self), _check_c1_sampled(self),
                _check_fo_passivity(self, "C1"), _check_fo_passivity(self, "C2")]


def _fo_row(fo: LinearLoop, L: StateSpaceBatch, controller: str, loop: str, F: float,
            x: float, dt=None, A_cl=None) -> dict:
    mg = margins(L)
    A = fo.A[None] if A_cl is None else A_cl
    poles = np.linalg.eigvals(A)
    row = _loop_rows(np.array([fo.K_e]), np.array([fo.B_e]), mg, np.full(1, np.nan), poles, None,
                     dt=dt)[0]
    row.pop("bandwidth_rad_s", None)
    row.update({"controller": controller, "loop": loop, "F_op": float(F), "x_cyl": float(x),
                "w_p_op_rad_s": float(fo.w_op)})
    if dt is not None:
        row["dt_s"] = dt
        row["delay_margin_samples"] = num(mg.delay_margin[0] / dt)
    return _round_row(row)


def _ideal_crosscheck(params, fo: LinearLoop, ideal, i) -> dict:
    """Verification fields: the re-check of the Jacobians and the distance to the ideal loop.

    ``linearize_loop_max_rel_diff``: the largest relative difference of ``L(jw)`` at the pump
    input over 0.1-1e4 rad/s between the analytic loop and central differences of the compiled
    plant and law (:mod:`hsea_analysis.linear.fd_check`); ``Fs_Fr_max_rel_dev_from_ideal``: the
    largest relative deviation of the full-order ``F_s/F_r`` from the ideal loop's up to twice
    the ideal crossover.
    """
    out = {"linearize_loop_max_rel_diff": loop_max_rel_diff(fo, params)}
    w_hi = 2 * float(margins(RationalBatch(ideal.L.num[i:i + 1], ideal.L.den[i:i + 1])).wgc[0])
    if np.isfinite(w_hi):
        ww = np.geomspace(0.1, w_hi, 200)
        Tf = fo.frequency_response(ww)[:, 0]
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
                    fo = study_loop(params, ctrl, K, B, F, x)
                except ValueError as exc:
                    skipped.append({"controller": ctrl, "K_e": K, "F_op": F, "x_cyl": x,
                                    "reason": str(exc)})
                    continue
                loops.append(fo)
                r = _fo_row(fo, fo.loop_wp(), ctrl, "w_p", F, x)
                r["ideal_phase_margin_deg"] = num(ideal_pm[K])
                # how closely the full-order loop keeps the ideal loop's four poles
                q = np.linalg.eigvals(fo.A)
                pi = ideal_poles[K]
                r["ideal_max_real_pole"] = float(pi.real.max())
                r["ideal_pole_match_rel"] = float(np.max(
                    np.min(np.abs(pi[:, None] - q[None, :]), axis=1) / np.abs(pi)))
                if ctrl == "C2":
                    mE = margins(fo.loop_E())
                    r["E_loop_gain_margin"] = num(mE.gm[0])
                    r["E_loop_phase_margin_deg"] = num(mE.pm[0])
                    r["E_loop_crossover_rad_s"] = num(mE.wgc[0])
                    r["E_loop_disk_margin"] = num(mE.disk_margin[0])
                    pmE, pmI = mE.pm[0], ideal_pm[K]
                    r["phase_margin_survival"] = (num(pmE / pmI) if np.isfinite(pmE)
                                                  and np.isfinite(pmI) else None)
                r.update(_ideal_crosscheck(params, fo, ideal, Ks.index(K)))
                rows.append(_round_row(r))
                Ld = fo.loop_wp(dt)
                sr = _fo_row(fo, Ld, ctrl, "w_p_sampled", F, x, dt=dt, A_cl=Ld.closed_loop_A())
                srows.append(sr)
    pas = []
    for ctrl in ("C1", "C2"):
        res, point = port_passivity(params, ctrl)
        if res is not None:
            pas.append(res)
    notes = (
        ("Full order: analytic (sympy-generated) Jacobians of the plant (derived hydraulics, "
        "d1 off) and of the control law, estimator frozen at the true environment "
        "(linear.full_order_loop); linearize_loop_max_rel_diff re-checks them against central "
        "differences of the compiled plant and law the simulator runs."),
        ("Loop 'w_p' is broken at the pump speed; for C2 'E_loop_*' break the outer loop at the "
        "force error, the counterpart of the ideal L = G/Z_t (C1's law also uses dE/dt, so "
        "that cut is not a proper loop gain for it)."),
        (f"Sampled full order: w_p held over dt = {dt:g} s (ZOH), controller states advanced "
        "by forward Euler, as in the simulator."),
    )
    return FullOrderStudy(rows, srows, tuple(pas), tuple(loops), tuple(skipped), notes, dt,
                          point)


def port_passivity(params: Params, ctrl: str):
    """Port passivity of the continuous full-order loop of ``ctrl`` at the study's passivity
    point (the mid operating point of :func:`_full_order_points`, the file's ``K_e``, ``B_e``).

    Returns
    -------
    (PassivityResult or None, dict)
        ``None`` when the point has no equilibrium; the point ``{K_e, B_e, F_op, x_cyl}``.
    """
    ops, _ = _full_order_points(params)
    F_mid, x_mid = ops[1]
    K, B = params.environment.K_e, params.environment.B_e
    point = {"K_e": K, "B_e": B, "F_op": F_mid, "x_cyl": x_mid}
    try:
        fo = study_loop(params, ctrl, K, B, F_mid, x_mid)
    except ValueError:
        return None, point
    return passivity_statespace(fo.port_admittance(), label=f"full order {ctrl}"), point
