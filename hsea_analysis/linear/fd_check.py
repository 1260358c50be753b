"""Labelled re-check of the analytic loop: central differences of the compiled plant and law.

Only verification fields read it (``linearize_loop_max_rel_diff`` of the full-order study): no
analysis result depends on it.  The differentiated functions are the ones the simulator runs,
:func:`hsea_analysis.model.plant.plant_rhs` (d1 off) and the compiled control law of
:mod:`hsea_analysis.controllers` with the estimator frozen at the true environment.
"""

from __future__ import annotations

import numpy as np

from ..controllers import drc, pid_impedance
from ..model.layout import BHAT, INTEG, KHAT, NC, VP, XP, idx, pack
from ..model.plant import measure, plant_rhs
from ..params import Params
from .loop import LinearLoop
from .systems import StateSpaceBatch

__all__ = ["loop_max_rel_diff", "loop_wp_fd"]

#: scale of each loop state for the difference step (x_load, x_cyl, velocities, F_1, x_p, v_p, I)
_SCALE = np.array([1e-3, 1e-3, 1e-2, 1e-2, 1e2, 1e-3, 1e-2, 1e-3])


def loop_wp_fd(loop: LinearLoop, params: Params, *, robust: str = "corrected",
               rel_step: float = 1e-6, **overrides) -> StateSpaceBatch:
    """``L`` at the pump input of ``loop`` by central differences (``J_X``, ``J_w``, ``L_X``).

    Parameters
    ----------
    loop : LinearLoop
        The analytic loop (its operating point, environment and controller are used).
    params : Params
        The parameter set ``loop`` was built from; ``robust`` and ``**overrides`` as given to
        :func:`~hsea_analysis.linear.full_order_loop`.
    rel_step : float
        Difference step relative to each state's scale.
    """
    P = pack(params, K_e=loop.K_e, B_e=loop.B_e, d1_on=False, drc_robust=robust,
             drc_variant=loop.variant if loop.controller == "C1" else "consistent", **overrides)
    P[idx("x_e")] = loop.x_e
    law = drc.law if loop.controller == "C1" else pid_impedance.law
    cidx = [XP, VP] + ([INTEG] if loop.controller == "C2" else [])
    k = 5 + len(cidx)
    c0 = np.zeros(NC)
    c0[cidx] = loop.x_op[5:]
    c0[KHAT], c0[BHAT] = loop.K_e, loop.B_e
    r = np.array([loop.F_op, 0.0, 0.0, 0.0])
    fe, cd, xd = np.empty(2), np.zeros(NC), np.empty(5)

    def parts(X, w_in):
        x, c = X[:5].copy(), c0.copy()
        c[cidx] = X[5:]
        measure(0.0, x, P, fe)
        w = law(0.0, x, c, r, fe, P, cd)
        plant_rhs(0.0, x, w_in, P, xd)
        return np.concatenate([xd, cd[cidx]]), w

    X0, w0 = np.asarray(loop.x_op, float), loop.w_op
    J_X, L_X = np.zeros((k, k)), np.zeros(k)
    for j in range(k):
        h = rel_step * _SCALE[j]
        d = np.zeros(k)
        d[j] = h
        fp, wp = parts(X0 + d, w0)
        fm, wm = parts(X0 - d, w0)
        J_X[:, j] = (fp - fm) / (2 * h)
        L_X[j] = (wp - wm) / (2 * h)
    hw = rel_step * max(1.0, abs(w0))
    J_w = (parts(X0, w0 + hw)[0] - parts(X0, w0 - hw)[0]) / (2 * hw)
    return StateSpaceBatch(J_X[None], J_w[None, :, None], -L_X[None, None, :], np.zeros((1, 1, 1)))


def loop_max_rel_diff(loop: LinearLoop, params: Params, w=None, **kw) -> float:
    """Largest ``|L_analytic - L_fd| / |L_fd|`` at the pump input over ``w`` [rad/s].

    Default ``w``: 200 points over 0.1-1e4 rad/s.  ``**kw`` as :func:`loop_wp_fd`.
    """
    w = np.geomspace(0.1, 1e4, 200) if w is None else np.asarray(w, float)
    L1 = loop.loop_frequency_response(w)
    L2 = loop_wp_fd(loop, params, **kw).response(w, rows=np.zeros(w.size, int))
    return float(np.max(np.abs(L1 - L2) / np.abs(L2)))
