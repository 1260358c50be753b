"""Test oracle: the full-order loop built one point at a time, on floats (the package's code before it built loops in batches).

:func:`scalar_loop` is the per-point linearisation that
:func:`hsea_analysis.linear.full_order_loop` used before :func:`hsea_analysis.linear.loop_batch`:
it packs the point, places its equilibrium with the scalar helpers, calls the generated Jacobian
function on floats and assembles the proper closed loop with 2-D matrix products.  The tests
compare the batched loops with it.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from hsea_analysis.linear import _generated as _g
from hsea_analysis.model.equilibrium import pump_speed, rest_positions
from hsea_analysis.model.layout import P_NAMES, idx, pack

__all__ = ["scalar_loop"]


def scalar_loop(params, controller, F_op, K_e, B_e, x_e, variant="consistent",
                robust="corrected") -> dict:
    """Arrays of the loop at one point: ``X, w_op, J_X, J_w, J_r, L_X, L_r, A, B_derivs, G0, C, D``.

    Raises ``ValueError`` (no equilibrium in the stroke, no PID integral state) or
    ``RuntimeError`` (not an equilibrium of the law, improper loop) as the package does.
    """
    P = pack(params, K_e=K_e, B_e=B_e,
             drc_variant=variant if controller == "C1" else "consistent", drc_robust=robust)
    P[idx("x_e")] = float(x_e)
    F = float(F_op)
    x1, x2 = rest_positions(float(x_e), F, P[idx("K_e")], P[idx("K_s")])
    if not abs(x2) < P[idx("x_lim1")]:
        raise ValueError("outside the stroke")
    w_op = pump_speed(x2, F, P)
    X = [x1, x2, 0.0, 0.0, F, 0.0, 0.0]
    pid = params.pid_position
    if controller == "C2":
        if pid.ki == 0.0:
            if w_op != 0.0:
                raise ValueError("no integral state")
            X.append(0.0)
        else:
            X.append(w_op / (pid.sign * pid.ki))
    ks2 = abs(P[idx("k3s2")]) if robust == "corrected" else P[idx("k3s2")]
    gains = {f.name: getattr(pid, f.name) for f in dataclasses.fields(pid)}
    par = [ks2 if n == "ks2" else gains[n] if n in gains else P[idx(n)] for n in _g.PARAM_ARGS]
    assert all(n in P_NAMES or n == "ks2" or n in gains for n in _g.PARAM_ARGS)
    fn = getattr(_g, f"jacobians_{controller}_{variant}" if controller == "C1" else "jacobians_C2")
    JX, Jw, Jr, LX, Lr, w_c = fn(*X, w_op, F, 0.0, 0.0, 0.0, *par)
    JX, Jw, Jr, LX, Lr = (np.array(v, float) for v in (JX, Jw, Jr, LX, Lr))
    if not math.isclose(float(w_c), w_op, rel_tol=1e-6, abs_tol=1e-9 * max(1.0, abs(w_op))):
        raise RuntimeError("not an equilibrium")
    A = JX + np.outer(Jw, LX)
    Bd = Jr + np.outer(Jw, Lr)
    n = A.shape[0]
    K_s = params.plant.K_s
    C = np.zeros((2, n))
    C[0, 0], C[0, 1] = -K_s, K_s
    C[1] = -C[0]
    B0, B1, B2, B3 = (Bd[:, [k]] for k in range(4))
    G2 = B2 + A @ B3
    G1 = B1 + A @ G2
    G0 = B0 + A @ G1
    scale = np.abs(C).max() * max(np.abs(G1).max(), 1e-300)
    for M in (C @ B3, C @ G2):
        if np.abs(M).max() > 1e-9 * max(scale, 1.0):
            raise RuntimeError("improper")
    return {"X": np.array(X), "w_op": w_op, "J_X": JX, "J_w": Jw, "J_r": Jr, "L_X": LX,
            "L_r": Lr, "A": A, "B_derivs": Bd, "G0": G0, "C": C,
            "D": C @ G1 + np.array([[0.0], [1.0]])}
