"""The full-order study: the 5-state actuator with C1 or C2 linearised, continuous and sampled.

The loops are :func:`hsea_analysis.linear.full_order_loop` (analytic, sympy-generated
Jacobians); the sampled ones :meth:`~hsea_analysis.linear.LinearLoop.loop_wp` at ``dt``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..checks import Check
from ..linear import LinearLoop
from ..linear.loop import LoopBatch, _pack_loop, loop_batch, pid_gains
from ..linear.fd_check import loop_max_rel_diff
from ..linear.systems import RationalBatch, StateSpaceBatch
from ..model.equilibrium import x_e_for
from ..model.layout import NP, idx
from ..params import Params
from .claims import _check_c1_sampled, _check_c2_stability, _check_fo_passivity, _check_prop1
from .ideal import ideal_loop
from .passivity import passivity_statespace
from .polys import closed_loop_poles
from .stability_margins import margins
from .study import FULL_ORDER_K_E_GRID, FULL_ORDER_POINTS
from ..checks import num
from .sweeps import _loop_rows, _round_row

__all__ = ["FullOrderStudy", "port_passivity", "study_batch", "study_loop", "study_points"]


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
    batch = study_batch([params], controller, np.zeros(1, dtype=np.int64), np.array([K_e]),
                        np.array([B_e]), np.array([F_op], float), np.array([x_cyl], float))
    return batch.loop(0)


def study_batch(params, controller: str, owner, K_e, B_e, F_op, x_cyl, robust=None
                ) -> LoopBatch:
    """The loops of :func:`study_loop` at ``b`` points at once (one :func:`loop_batch`).

    Parameters
    ----------
    params : sequence of Params
        The parameter sets; loop ``i`` is of ``params[owner[i]]``.
    controller : {"C1", "C2"}
    owner : ndarray of int, shape (b,)
    K_e, B_e, F_op, x_cyl : ndarray, shape (b,)
        As :func:`study_loop`, per loop.
    robust : sequence of str, optional
        Reading of ``drc.k3s2`` per parameter set (default all ``"corrected"``).  A
        ``"printed"`` loop is :func:`~hsea_analysis.linear.full_order_loop` with
        ``robust="printed"`` and ``x_e`` placed, without the study's stroke checks.

    Returns
    -------
    LoopBatch
        ``faults[i]`` is the ``ValueError`` :func:`study_loop` raises at loop ``i``.
    """
    if controller not in ("C1", "C2"):
        raise ValueError(f"controller must be 'C1' or 'C2'; got {controller!r}")
    robust = ["corrected"] * len(params) if robust is None else list(robust)
    Ps, faults = [], {}
    for j, p in enumerate(params):
        first = np.flatnonzero(owner == j)
        try:
            Ps.append(_pack_loop(p, controller, "consistent", robust[j],
                                 float(K_e[first[0]]) if first.size else None, None, {}))
        except ValueError as exc:
            Ps.append(np.full(NP, np.nan))
            faults.update((int(i), exc) for i in first)
    P = np.array(Ps)[owner]
    P[:, idx("K_e")], P[:, idx("B_e")] = K_e, B_e
    corrected = np.array([robust[j] == "corrected" for j in owner], dtype=bool)
    Ks = P[:, idx("K_s")]
    x_e = x_e_for(x_cyl, F_op, K_e, Ks)
    gains = [pid_gains(p) for p in params]
    pid = {n: np.array([g[n] for g in gains], float)[owner] for n in gains[0]}
    rob = np.where(corrected, "corrected", "printed")
    with np.errstate(all="ignore"):
        if len(owner) == 1:  # one loop: on floats (the same numbers, faster than arrays of one)
            batch = loop_batch(P[0], {n: v[0] for n, v in pid.items()}, controller,
                               F_op=F_op[0], x_e=x_e[0], robust=str(rob[0]))
        else:
            batch = loop_batch(P, pid, controller, F_op=F_op, x_e=x_e, robust=rob)
        bad_K = corrected & ~(K_e > 0)
        bad_x = corrected & ~(np.abs(x_cyl) < P[:, idx("x_lim1")])
        bad_e = corrected & ~(np.abs(x_e) < P[:, idx("x_lim2")])
    for i in np.flatnonzero(bad_K | bad_x | bad_e):
        if i in faults:
            continue
        if bad_K[i]:
            faults[int(i)] = ValueError(f"K_e must be > 0 N/m; got {K_e.tolist()[i]!r}")
        elif bad_x[i]:
            faults[int(i)] = ValueError(f"x_cyl must lie inside the stroke |x_cyl| < "
                                        f"{params[owner[i]].plant.x_lim1:g} m; got "
                                        f"{x_cyl.tolist()[i]}")
        else:
            faults[int(i)] = ValueError(f"operating point needs x_e = {x_e.tolist()[i]:g} m "
                                        "outside |x_e| < x_lim2")
    for i, exc in batch.faults.items():
        if i in faults:
            continue
        if not isinstance(exc, RuntimeError):
            faults[i] = exc
        elif corrected[i]:
            faults[i] = ValueError(f"{controller}: no equilibrium at F_op = {F_op.tolist()[i]} "
                                   f"N, x_cyl = {x_cyl.tolist()[i]} m ({exc})")
        else:
            faults[i] = ValueError(str(exc))
    return dataclasses.replace(batch, faults=dict(sorted(faults.items())))


def study_points(params_list):
    """``(owner, K_e, F_op, x_cyl)`` of the study's loops (:func:`_full_order_points`) of
    each parameter set, in order (``K_e`` grid outer, operating points inner)."""
    owner, K, F, x = [], [], [], []
    for j, p in enumerate(params_list):
        ops, Ks = _full_order_points(p)
        for k in Ks:
            for f, xc in ops:
                owner.append(j)
                K.append(k)
                F.append(f)
                x.append(xc)
    return (np.array(owner, dtype=np.int64), np.array(K), np.array(F, float),
            np.array(x, float))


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
