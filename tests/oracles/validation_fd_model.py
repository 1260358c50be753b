"""Oracle: validation's former finite-difference full-order linearisation of the loop.

Moved from ``hsea_analysis/validation/_fd_model.py`` (issue 11, round 2): the package now
uses :func:`hsea_analysis.linear.full_order_loop` (analytic Jacobians) and
:meth:`hsea_analysis.linear.LinearLoop.sampled`.  Central differences of the compiled plant
and law, with respect to the state and to ``r = (F_r, F_r', F_r'', F_r''')``: an
independent check of the generated Jacobians (tests/test_validate.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hsea_analysis.linear.sampled import sample_with_reference
from hsea_analysis.model.layout import CTRL_STATE_NAMES, INTEG, NC, VP, XP, idx
from hsea_analysis.params import Params
from hsea_analysis.sim import kernel as _k
from hsea_analysis.sim.scenarios import _ctrl_id as _check_ctrl
from hsea_analysis.validation import operating_point

__all__ = ["FullOrderModel", "full_order_model"]


@dataclass(frozen=True)
class FullOrderModel:
    """Linearised closed loop ``X' = A X + B r``, ``F_s = C X`` about an equilibrium.

    ``r = (F_r, F_r', F_r'', F_r''')`` (the DRC uses all four through ``x_c'''``).  Also the
    pieces for the sampled loop: plant ``(A_p, B_p)`` (5 states, input ``w_p``), law gradient
    ``K_x`` (state), ``K_r`` (reference), controller-state rates ``C_x``, ``C_r``.
    """

    controller: str
    states: tuple
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    A_p: np.ndarray
    B_p: np.ndarray
    K_x: np.ndarray
    K_r: np.ndarray
    C_x: np.ndarray
    C_r: np.ndarray
    op: dict

    def response(self, w) -> np.ndarray:
        """Continuous ``F_s/F_r`` at ``w`` [rad/s] with ``r = F_r (1, s, s^2, s^3)``."""
        w = np.atleast_1d(np.asarray(w, float))
        n = self.A.shape[0]
        out = np.empty(w.size, complex)
        for i, wi in enumerate(w):
            s = 1j * wi
            v = np.array([1.0, s, s * s, s ** 3])
            out[i] = (self.C @ np.linalg.solve(s * np.eye(n) - self.A, self.B @ v))[0]
        return out

    def discrete(self, dt: float):
        """``(M, N)`` of ``X_{k+1} = M X_k + N r_k`` with the law sampled at ``dt`` (ZOH, Euler).

        As the simulator: ``w_k = K_x X_k + K_r r_k`` held, plant discretised exactly, controller
        states ``c_{k+1} = c_k + dt (C_x X_k + C_r r_k)``.
        """
        n = self.A.shape[0]
        J_X = np.zeros((n, n))
        J_X[:5, :5] = self.A_p
        J_X[5:] = self.C_x
        J_w = np.zeros(n)
        J_w[:5] = self.B_p[:, 0]
        J_r = np.zeros((n, 4))
        J_r[5:] = self.C_r
        return sample_with_reference(J_X, J_w, J_r, self.K_x, self.K_r, dt)

    def discrete_response(self, w, dt: float) -> np.ndarray:
        """Sampled ``F_s/F_r`` at ``w`` [rad/s] (samples of a sampled sinusoid)."""
        M, N = self.discrete(dt)
        w = np.atleast_1d(np.asarray(w, float))
        n = M.shape[0]
        out = np.empty(w.size, complex)
        for i, wi in enumerate(w):
            s = 1j * wi
            v = np.array([1.0, s, s * s, s ** 3])
            z = np.exp(s * dt)
            out[i] = (self.C @ np.linalg.solve(z * np.eye(n) - M, N @ v))[0]
        return out


def full_order_model(params: Params, controller: str, F0: float, *, K_e=None, B_e=None,
                     rel_step: float = 1e-6, **overrides) -> FullOrderModel:
    """Central-difference linearisation of the simulated closed loop about ``F0`` [N].

    Parameters
    ----------
    params : Params
    controller : {"C1", "C2", "C4"}
    F0 : float
        Contact force at the operating point [N] (:func:`operating_point`).
    K_e, B_e : float, optional
        Environment [N/m, N s/m]; default ``params.environment``.
    rel_step : float
        Difference step relative to each coordinate's scale.
    **overrides
        Passed to :func:`operating_point` (``D_p``, ``beta_p``, ``beta_c`` ...).

    Notes
    -----
    Differentiates ``_sim_kernel.plant_rhs`` (d1 off) and the compiled law (``w_p`` and the
    controller-state rates) with respect to the active states (plant; ``x_p``, ``v_p``; the
    integral for C2/C4) and to ``r``.  The equilibrium is checked by the residual of the rate.
    """
    ctrl = _check_ctrl(controller)
    P, X0 = operating_point(params, controller, F0, K_e=K_e, B_e=B_e, **overrides)
    active = [0, 1, 2, 3, 4, 5 + XP, 5 + VP] + ([5 + INTEG] if controller in ("C2", "C4") else [])
    if controller == "C4":
        active = [0, 1, 2, 3, 4, 5 + INTEG]
    n = len(active)
    r0 = np.array([F0, 0.0, 0.0, 0.0])
    fe = np.empty(2)
    cdot = np.zeros(NC)
    xd = np.empty(5)

    def law(X, r):
        _k.measure(0.0, X[:5], P, fe)
        w = _k.control(ctrl, 0.0, X[:5], X[5:], r, fe, P, cdot)
        return w, cdot.copy()

    def plant(x, w):
        _k.plant_rhs(0.0, x, w, P, xd)
        return xd.copy()

    w0, c0 = law(X0, r0)
    f0 = plant(X0[:5], w0)
    scale = np.array([1e-3, 1e-3, 1e-2, 1e-2, max(abs(F0), 1.0), 1e-3, 1e-2, 1e-3, 1.0, 1.0])
    resid = np.abs(np.r_[f0, c0[[XP, VP]]]) / np.r_[scale[:5], scale[5:7]]
    if np.max(resid) > 1e-6:
        raise ValueError(f"{controller}: F0 = {F0} N is not an equilibrium (rate {f0}, {c0})")
    A_p = np.zeros((5, 5))
    for j in range(5):
        h = rel_step * scale[j]
        d = np.zeros(5)
        d[j] = h
        A_p[:, j] = (plant(X0[:5] + d, w0) - plant(X0[:5] - d, w0)) / (2 * h)
    hw = rel_step * max(1.0, abs(w0))
    B_p = ((plant(X0[:5], w0 + hw) - plant(X0[:5], w0 - hw)) / (2 * hw))[:, None]
    cidx = [a - 5 for a in active if a >= 5]
    K_x = np.zeros((1, n))
    C_x = np.zeros((n - 5, n))
    for jj, j in enumerate(active):
        h = rel_step * scale[j]
        d = np.zeros(5 + NC)
        d[j] = h
        wp, cp = law(X0 + d, r0)
        wm, cm = law(X0 - d, r0)
        K_x[0, jj] = (wp - wm) / (2 * h)
        C_x[:, jj] = (cp[cidx] - cm[cidx]) / (2 * h)
    K_r = np.zeros((1, 4))
    C_r = np.zeros((n - 5, 4))
    rs = np.array([max(abs(F0), 1.0), 1.0, 1.0, 1.0])
    for j in range(4):
        h = rel_step * rs[j]
        d = np.zeros(4)
        d[j] = h
        wp, cp = law(X0, r0 + d)
        wm, cm = law(X0, r0 - d)
        K_r[0, j] = (wp - wm) / (2 * h)
        C_r[:, j] = (cp[cidx] - cm[cidx]) / (2 * h)
    A = np.zeros((n, n))
    A[:5, :5] = A_p
    A[:5] += B_p @ K_x
    A[5:] = C_x
    B = np.zeros((n, 4))
    B[:5] = B_p @ K_r
    B[5:] = C_r
    Ks = P[idx("K_s")]
    C = np.zeros((1, n))
    C[0, 0], C[0, 1] = -Ks, Ks
    names = tuple(("x_load", "x_cyl", "xdot_load", "xdot_cyl", "F_1") + CTRL_STATE_NAMES)
    op = {"F0_N": float(F0), "x_cyl_m": float(X0[1]), "x_load_m": float(X0[0]),
          "w_p_rad_s": float(w0), "K_e": float(P[idx("K_e")]), "B_e": float(P[idx("B_e")]),
          "P": P, "X0": X0}
    return FullOrderModel(controller, tuple(names[a] for a in active), A, B, C, A_p, B_p, K_x,
                          K_r, C_x, C_r, op)
