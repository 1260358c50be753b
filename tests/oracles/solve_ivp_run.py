"""Test oracle: closed-loop runs by scipy's solve_ivp on the plain-Python plant (a second implementation).

Used by the tests and ``benchmarks/run.py`` to check the compiled simulator
(:mod:`hsea_analysis.sim`) against an independent integrator and plant.
"""

from __future__ import annotations

import math

import numpy as np

from hsea_analysis.model.layout import NC, idx
from hsea_analysis.params import Params
from hsea_analysis.sim import kernel as _k
from hsea_analysis.sim.run import simulate
from hsea_analysis.sim.scenarios import _ctrl_id, scenario_setup

__all__ = ["reference_run", "convergence_study"]


def _python_plant(params: Params, P: np.ndarray):
    """The :mod:`oracles.plant_python` model equal to the packed ``P`` (for independent checks)."""
    import dataclasses

    from oracles.plant_python import plant_model

    m = plant_model(params, K_e=P[idx("K_e")], B_e=P[idx("B_e")], beta_e=P[idx("beta_p")],
                    form="printed" if P[idx("form_p")] else "derived",
                    d1_on=bool(P[idx("d1_on")]))
    m = dataclasses.replace(m, D_p=float(P[idx("D_p")]))
    m_after = dataclasses.replace(m, K_e=float(P[idx("K_e_final")]))
    return m, m_after


def reference_run(params: Params, controller: str = "C1", scenario: str = "rigid", *,
                  t_final: float, dt: float | None = None, continuous: bool = False,
                  rtol: float = 1e-11, atol: float = 1e-13, method: str = "DOP853",
                  **overrides):
    """The same closed loop integrated by :func:`scipy.integrate.solve_ivp` (tight tolerances).

    The plant is :func:`oracles.plant_python.rhs` (an implementation independent of the compiled
    one); the law is the compiled one.  Sampled data: one ``solve_ivp`` call per control period
    with ``w_p`` held and the controller state advanced by the same forward-Euler update;
    continuous: one call on the augmented state.  Slow (Python); for tests and benchmarks.

    Returns
    -------
    t : ndarray, shape (n + 1,)
    X : ndarray, shape (n + 1, 10)
        Augmented state at the samples.
    """
    from scipy.integrate import solve_ivp

    from oracles.plant_python import rhs as py_rhs

    ctrl = _ctrl_id(controller)
    dt = params.run.dt if dt is None else float(dt)
    n = int(round(t_final / dt))
    P, X0 = scenario_setup(params, scenario, **overrides)
    m0, m1 = _python_plant(params, P)
    t_sw = P[idx("t_switch")]
    r = np.empty(4)
    fe = np.empty(2)
    cdot = np.zeros(NC)

    def model(t):
        return m1 if t >= t_sw else m0

    T = np.arange(n + 1) * dt
    if continuous:
        def f(t, X):
            _k.reference(t, P, r)
            _k.measure(t, X[:5], P, fe)
            w = _k.control(ctrl, t, X[:5], X[5:], r, fe, P, cdot)
            return np.r_[py_rhs(t, X[:5], w, model(t)), cdot]
        sol = solve_ivp(f, (0.0, n * dt), X0, method=method, rtol=rtol, atol=atol, t_eval=T)
        return T, sol.y.T
    XL = np.empty((n + 1, 5 + NC))
    X = X0.copy()
    for k in range(n + 1):
        t = k * dt
        XL[k] = X
        if k == n:
            break
        _k.reference(t, P, r)
        _k.measure(t, X[:5], P, fe)
        w = _k.control(ctrl, t, X[:5], X[5:], r, fe, P, cdot)
        c_next = X[5:] + dt * cdot
        mk = model(t)
        sol = solve_ivp(lambda s, x: py_rhs(s, x, w, mk), (t, t + dt), X[:5], method=method,
                        rtol=rtol, atol=atol)
        X = np.r_[sol.y[:, -1], c_next]
    return T, XL


def convergence_study(params: Params, controller: str = "C1", scenario: str = "known", *,
                      substeps=(1, 2, 4, 8, 16), t_final: float = 0.3, **overrides) -> dict:
    """Error of the RK4 simulator against :func:`reference_run` as ``substeps`` grows.

    Returns ``{"substeps": [...], "max_abs_dF_e_N": [...], "max_abs_dx_m": [...],
    "observed_order": [...]}`` (order from successive halvings of the step, expected 4).
    """
    T, Xref = reference_run(params, controller, scenario, t_final=t_final, **overrides)
    K = np.where(T >= scenario_setup(params, scenario, **overrides)[0][idx("t_switch")],
                 *(scenario_setup(params, scenario, **overrides)[0][[idx("K_e_final"),
                                                                     idx("K_e")]]))
    B_e = scenario_setup(params, scenario, **overrides)[0][idx("B_e")]
    Fe_ref = K * Xref[:, 0] + B_e * Xref[:, 2]
    errs, dx = [], []
    for s in substeps:
        res = simulate(params, controller, scenario, t_final=t_final, substeps=int(s), **overrides)
        errs.append(float(np.max(np.abs(res.F_e - Fe_ref))))
        dx.append(float(np.max(np.abs(res.x[:, 1] - Xref[:, 1]))))
    order = [float(np.log2(errs[i] / errs[i + 1])) if errs[i + 1] > 0 else math.nan
             for i in range(len(errs) - 1)]
    return {"substeps": [int(s) for s in substeps], "max_abs_dF_e_N": errs,
            "max_abs_dx_cyl_m": dx, "observed_order": order}
