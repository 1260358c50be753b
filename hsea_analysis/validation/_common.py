"""Helpers shared by the validation modules: operating point, logged runs, linear loop, JSON values."""

from __future__ import annotations

import math

import numpy as np

from ..linear import LinearLoop, full_order_loop, pid_integral_state
from ..model.equilibrium import pump_speed, rest_positions
from ..model.hydraulics import series_stiffness
from ..model.layout import INTEG, K_S, KHAT, KI2, SIGN2, X_E, X_LIM1, XP
from ..model.reference import reference_samples, set_reference
from ..params import Params
from ..sim import run_custom, scenario_setup
from .study import OPERATING_POINT_STROKE_FRACTION

__all__ = ["SOURCE_CONTINUOUS", "SOURCE_SAMPLED", "_clean", "_wrap_deg", "linear_loop",
           "operating_point", "run_logged", "sampled_response"]

#: ``full_order_source`` of the continuous and the sampled full-order comparisons
SOURCE_CONTINUOUS = "linear.full_order_loop (analytic Jacobians, continuous control)"
SOURCE_SAMPLED = "linear.full_order_loop (analytic Jacobians), sampled (ZOH on w_p, Euler controller)"
#: overrides of the simulated loop that the linearisation takes as they are
_LOOP_OVERRIDES = ("K_e", "B_e", "beta_p", "beta_c", "D_p")


def linear_loop(params: Params, controller: str, F0: float, **overrides) -> LinearLoop:
    """Full-order linearisation of the simulated loop at contact force ``F0`` [N].

    :func:`hsea_analysis.linear.full_order_loop` (analytic Jacobians of the plant and the law,
    estimate frozen at the true environment, d1 off) with the validation overrides mapped:
    ``K_e``, ``B_e``, ``beta_p``, ``beta_c``, ``D_p`` as they are, ``drc_variant`` and
    ``drc_robust`` to ``variant`` and ``robust``; ``d1_on`` is dropped (the disturbance is not
    part of the linearisation).

    Raises
    ------
    ValueError
        For a controller other than C1 and C2, an override the linearisation does not take, or
        an operating point that is not an equilibrium of the law.
    """
    if controller not in ("C1", "C2"):
        raise ValueError(f"the full-order linearisation covers C1 and C2; got {controller!r}")
    ov = dict(overrides)
    ov.pop("d1_on", None)
    kw = {"variant": ov.pop("drc_variant", "consistent"),
          "robust": ov.pop("drc_robust", "corrected")}
    other = sorted(set(ov) - set(_LOOP_OVERRIDES))
    if other:
        raise ValueError(f"override(s) {other} have no full-order linearisation (it takes "
                         f"{list(_LOOP_OVERRIDES)}, drc_variant, drc_robust, d1_on)")
    try:
        return full_order_loop(params, controller, F_op=F0, **kw, **ov)
    except RuntimeError as exc:     # the operating point is not an equilibrium of the law
        raise ValueError(f"{controller} at F0 = {F0} N: {exc}") from exc


def sampled_response(loop: LinearLoop, w, dt: float) -> np.ndarray:
    """Sampled ``F_s/F_r`` of ``loop`` at ``w`` [rad/s] with the law sampled at ``dt`` [s].

    The samples of the response to a sampled sinusoid ``r_k = F_r (1, s, s^2, s^3) e^{s k dt}``,
    ``s = j w``, through :meth:`~hsea_analysis.linear.LinearLoop.sampled`.
    """
    M, N = loop.sampled(dt)
    C = loop.C[:1]
    w = np.atleast_1d(np.asarray(w, float))
    n = M.shape[0]
    out = np.empty(w.size, complex)
    for i, wi in enumerate(w):
        s = 1j * wi
        v = np.array([1.0, s, s * s, s ** 3])
        z = np.exp(s * dt)
        out[i] = (C @ np.linalg.solve(z * np.eye(n) - M, N @ v))[0]
    return out


def operating_point(params: Params, controller: str, F0: float, *, K_e: float | None = None,
                    B_e: float | None = None, **overrides):
    """Packed parameters and the equilibrium augmented state at contact force ``F0`` [N].

    :func:`hsea_analysis.sim.scenario_setup` (scenario ``known``: the estimate frozen at the
    true ``K_e``, ``B_e``; d1 off unless ``d1_on=True`` is passed) with the rest point of
    :mod:`hsea_analysis.model.equilibrium`: velocities zero, ``F_1 = F_s = F_e = F0``,
    ``x_p = v_p = 0``, the pump making up the leakage (through the PID integrator for C2/C4).

    Returns
    -------
    P : ndarray
    X0 : ndarray, shape (10,)

    Raises
    ------
    ValueError
        When the piston would sit beyond :data:`.study.OPERATING_POINT_STROKE_FRACTION` of
        the stroke, or for C3 (no position inner loop).
    """
    overrides.setdefault("d1_on", False)
    env = params.environment
    K_e = env.K_e if K_e is None else float(K_e)
    B_e = env.B_e if B_e is None else float(B_e)
    P, X0 = scenario_setup(params, "known", K_e=K_e, B_e=B_e, **overrides)
    x1, x2 = rest_positions(P[X_E], F0, K_e, P[K_S])
    frac = OPERATING_POINT_STROKE_FRACTION
    if abs(x2) >= frac * P[X_LIM1]:
        raise ValueError(f"operating point F0 = {F0} N puts x_cyl = {x2:.4g} m beyond "
                         f"{100 * frac:g} % of the stroke x_lim1 = {P[X_LIM1]:.4g} m; lower F0")
    if controller == "C3":
        raise ValueError("C3 (force PID) has no position inner loop to validate here")
    X0[:5] = (x1, x2, 0.0, 0.0, F0)
    if controller in ("C2", "C4"):
        w_op = pump_speed(x2, F0, P)
        X0[5 + INTEG] = pid_integral_state(w_op, P[KI2], P[SIGN2])
    return P, X0


def run_logged(params: Params, controller: str, P, X0, *, kind: int, rp, t_final,
               continuous: bool, dt: float | None = None, substeps: int | None = None):
    """Closed-loop runs of :func:`hsea_analysis.sim.run_custom` under per-run references.

    ``kind``: :data:`~hsea_analysis.model.reference.REF_SINE` (``rp = (F0, amplitude,
    omega)``), ``REF_STEP`` (``rp = (F0, dF, t0, t_rise)``) or ``REF_PAPER``; ``rp`` has one
    row per run, ``t_final`` one length per run [s].

    Returns
    -------
    t : list of ndarray
        Sample times per run [s].
    logs : list of ndarray, shape (n_j + 1, 3)
        ``(F_s [N], x_cyl [m], x_c [m])`` at the samples (NaN after a failure), with the
        commanded position ``x_c = x_e + F_r / K_es_hat + x_p`` of (28).
    status : ndarray of int
    """
    RP = np.atleast_2d(np.asarray(rp, float))
    Ps = np.array([set_reference(P, kind, row) for row in RP])
    ts, Xs, S = run_custom(params, controller, Ps, X0, t_final=t_final, continuous=continuous,
                           dt=dt, substeps=substeps)
    logs = []
    for Pj, t, X in zip(Ps, ts, Xs):
        F_r = reference_samples(t, Pj)[:, 0]
        Kes = series_stiffness(X[:, 5 + KHAT], Pj[K_S])
        logs.append(np.column_stack([Pj[K_S] * (X[:, 1] - X[:, 0]), X[:, 1],
                                     Pj[X_E] + F_r / Kes + X[:, 5 + XP]]))
    return ts, logs, S


def _wrap_deg(d):
    return (np.asarray(d, float) + 180.0) % 360.0 - 180.0


def _clean(v):
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, np.ndarray):
        return _clean(v.tolist())
    if isinstance(v, (np.floating, np.integer, np.bool_)):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v
