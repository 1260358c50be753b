"""Small-signal step responses: the simulator against the ideal and full-order linear loops."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model.layout import idx
from ..model.reference import REF_STEP, reference_samples, set_reference
from ..params import Params
from ..sim import kernel as _k
from ._common import (
    SOURCE_CONTINUOUS,
    SOURCE_SAMPLED,
    _clean,
    linear_loop,
    operating_point,
    run_logged,
)
from .study import DRIVE_OF_F_MAX, F0_OF_F_MAX, STEP_T0_S, STEP_T_FINAL_S, STEP_T_RISE_S

__all__ = ["StepComparison", "step_comparison"]


@dataclass(frozen=True)
class StepComparison:
    """Small force step about ``F0``: the simulator against the linear models.

    ``dF_s`` maps ``"simulator"``, ``"ideal"`` (Theorem 1's loop) and ``"full_order"`` to the
    response ``F_s - F0`` [N] at the samples ``t``; ``dx_err`` is ``x_cyl - x_c`` of the
    simulator [m] (Proposition 1).
    """

    controller: str
    mode: str
    F0: float
    dF: float
    t_rise: float
    t: np.ndarray
    dF_r: np.ndarray
    dF_s: dict
    dx_err: np.ndarray
    dx_c: np.ndarray
    overrides: dict = field(default_factory=dict)
    full_order_source: str = ""

    def metrics(self) -> dict:
        sim = self.dF_s["simulator"]
        out = {}
        for k, y in self.dF_s.items():
            if k != "simulator":
                out[f"max_diff_{k}_over_step"] = float(np.max(np.abs(sim - y)) / abs(self.dF))
        out["max_abs_x_cyl_minus_x_c_m"] = float(np.max(np.abs(self.dx_err)))
        out["max_abs_x_c_excursion_m"] = float(np.max(np.abs(self.dx_c)))
        out["prop1_ratio"] = out["max_abs_x_cyl_minus_x_c_m"] / out["max_abs_x_c_excursion_m"]
        out["final_dF_s_sim_N"] = float(sim[-1])
        return out

    def summary(self) -> dict:
        return _clean({"controller": self.controller, "mode": self.mode, "F0_N": self.F0,
                       "step_N": self.dF, "t_rise_s": self.t_rise, "overrides": self.overrides,
                       "full_order_source": self.full_order_source, **self.metrics()})


def _lsim_discrete(M, N, C, U):
    X = np.zeros(M.shape[0])
    y = np.empty(U.shape[0])
    for k in range(U.shape[0]):
        y[k] = (C @ X)[0]
        X = M @ X + N @ U[k]
    return y


def step_comparison(params: Params, controller: str = "C1", *, continuous: bool = True,
                    F0: float | None = None, dF: float | None = None, t_rise: float = STEP_T_RISE_S,
                    t0: float = STEP_T0_S, t_final: float = STEP_T_FINAL_S, dt: float | None = None,
                    substeps: int | None = None, **overrides) -> StepComparison:
    """Small septic force step ``dF`` over ``t_rise`` s at ``t0`` about ``F0``.

    Defaults: ``F0 = F_max/2``, ``dF = F_max/100``.  Linear models: the ideal loop
    (:func:`hsea_analysis.frequency.ideal_loop`, ``F_s/F_r``) and the full-order linearisation
    (:func:`._common.linear_loop`, driven by ``F_r`` and its three derivatives), continuous or
    sampled as the simulator (:meth:`~hsea_analysis.linear.LinearLoop.sampled`).
    """
    import control as ct

    from ..frequency import ideal_loop

    F_max = params.reference.F_max
    F0 = F0_OF_F_MAX * F_max if F0 is None else float(F0)
    dF = DRIVE_OF_F_MAX * F_max if dF is None else float(dF)
    P, X0 = operating_point(params, controller, F0, **overrides)
    dt = params.run.dt if dt is None else float(dt)
    ts, logs, S = run_logged(params, controller, P, X0, kind=REF_STEP,
                             rp=[F0, dF, t0, t_rise], t_final=t_final, continuous=continuous,
                             dt=dt, substeps=substeps)
    if S[0] != 0:
        raise ValueError(f"{controller} step run failed: {_k.STATUS_MESSAGES[S[0]]}")
    t = ts[0]
    L = logs[0]
    U = reference_samples(t, set_reference(P, REF_STEP, (0.0, dF, t0, t_rise)))
    K_e, B_e = P[idx("K_e")], P[idx("B_e")]
    il = ideal_loop(params, K_e, B_e)
    tf = il.Fs_Fr.to_control(0)
    y_ideal = ct.forced_response(tf, t, U[:, 0]).outputs
    lin = linear_loop(params, controller, F0, **overrides)
    if continuous:
        sys = ct.ss(lin.A, lin.B, lin.C[:1], lin.D[:1])
        y_fo = ct.forced_response(sys, t, U[:, 0]).outputs
        source = SOURCE_CONTINUOUS
    else:
        M, N = lin.sampled(dt)
        y_fo = _lsim_discrete(M, N, lin.C[:1], U)
        source = SOURCE_SAMPLED
    mode = "continuous" if continuous else f"sampled dt={dt:g} s"
    return StepComparison(controller, mode, F0, dF, t_rise, t, U[:, 0],
                          {"simulator": L[:, 0] - F0, "ideal": np.asarray(y_ideal).ravel(),
                           "full_order": np.asarray(y_fo).ravel()},
                          L[:, 1] - L[:, 2], L[:, 2] - L[0, 2],
                          {k: float(v) for k, v in overrides.items()}, source)
