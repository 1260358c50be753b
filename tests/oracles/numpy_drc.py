"""Test oracle: lmi's own numpy DRC and its finite-difference position-loop Jacobian, moved out of the package.

This is the code ``hsea_analysis.lmi.prop1`` used before the generated linearisation replaced it
(issue 11, plan step 8), moved as-is: the DRC law (9)-(13) written by hand in numpy
(:func:`drc_errors`, :func:`drc_pump_speed`) over :mod:`oracles.plant_python`, and
:func:`closed_loop_jacobian` by central differences.  The package uses
:func:`hsea_analysis.linear.position.drc_position_jacobian` (sympy-generated Jacobians); the
tests compare it against this independent form.
"""

from __future__ import annotations

import numpy as np

from oracles.plant_python import PlantModel, hydraulic_coefficients, plant_model, rhs
from hsea_analysis.params import Params

__all__ = ["DRC_LAWS", "closed_loop_jacobian", "drc_errors", "drc_pump_speed"]

# (c_m, c_a, c_z1, c_z2): x5eq = c_m (B_cyl x4 + K_s (x2 - x1)) + c_a xdot_4eq - k2 z2
#                                - c_z1 m_cyl z1;   w_p numerator gets - c_z2 z2 / m_cyl.
# Every law keeps the printed robust term ``- k3s2 z3``; "corrected" is the controllers'
# ``drc_variant="consistent"``.
_LAWS = {
    "corrected": ("1", "m", 0.0, 0.0),
    "backstepping": ("1", "m", 1.0, 1.0),
    "printed": ("m", "1", 0.0, 0.0),
}
DRC_LAWS = tuple(_LAWS)


def _law(law: str, m_cyl: float):
    if law not in _LAWS:
        raise ValueError(f"law must be one of {DRC_LAWS}; got {law!r}")
    cm, ca, cz1, cz2 = _LAWS[law]
    val = {"1": 1.0, "m": m_cyl}
    return val[cm], val[ca], cz1, cz2


def drc_errors(t: float, x, xc, params: Params, law: str = "corrected") -> np.ndarray:
    """Backstepping errors ``(z1, z2, z3)`` of eqs. (9)-(11) at state x.

    ``xc`` holds ``(x_c, xdot_c, xddot_c, xdddot_c)`` at time t (m, m/s, m/s^2, m/s^3).
    """
    return _drc(t, x, xc, params, law, None)[0]


def drc_pump_speed(t: float, x, xc, params: Params, law: str = "corrected",
                   model: PlantModel | None = None) -> float:
    """Pump speed w_p [rad/s] of the DRC law (13) with x5eq of (11) in the chosen form.

    ``model``: hydraulic model the controller believes; default the plant model with the
    controller's bulk modulus (section 4.1.2).
    """
    return _drc(t, x, xc, params, law, model)[1]


def _drc(t, x, xc, params: Params, law: str, model: PlantModel | None):
    pl, g = params.plant, params.drc
    m, B, Ks = pl.m_cyl, pl.B_cyl, pl.K_s
    c_m, c_a, cz1, cz2 = _law(law, m)
    x1, x2, x3, x4, x5 = (float(v) for v in x)
    c0, c1, c2, c3 = (float(v) for v in xc)
    z1 = x2 - c0
    zd1 = x4 - c1
    x4eq = c1 - g.k1 * z1
    z2 = x4 - x4eq
    xdot4 = (-B * x4 - Ks * (x2 - x1) + x5) / m
    xdot4eq = c2 - g.k1 * zd1
    xddot4eq = c3 - g.k1 * (xdot4 - c2)
    zd2 = xdot4 - xdot4eq
    x5eq = c_m * (B * x4 + Ks * (x2 - x1)) + c_a * xdot4eq - g.k2 * z2 - cz1 * m * z1
    xdot5eq = (c_m * (B * xdot4 + Ks * (x4 - x3)) + c_a * xddot4eq - g.k2 * zd2
               - cz1 * m * zd1)
    z3 = x5 - x5eq
    if model is None:
        model = plant_model(params, beta_e=params.controller.beta_e)
    alpha, beta, phi = hydraulic_coefficients(x2, model)
    wa = -beta * x4 - phi * x5 + xdot5eq
    wp = (wa - g.k3 * z3 - g.k3s2 * z3 - cz2 * z2 / m) / alpha
    return np.array([z1, z2, z3]), wp


def closed_loop_jacobian(params: Params, law: str = "corrected", *, matched: bool = True,
                         x_c: float = 0.0, rel_step: float = 1e-6) -> np.ndarray:
    """Jacobian of the 5-state plant (8) under DRC at its equilibrium for constant x_c.

    Central finite differences of ``plant.rhs(t, x, drc_pump_speed(x), m)`` with d1 off;
    ``matched``: the controller's bulk modulus equals the plant's, else it is
    ``controller.beta_e``.
    """
    pm = plant_model(params, d1_on=False)
    cm = pm if matched else plant_model(params, beta_e=params.controller.beta_e, d1_on=False)
    env, pl = params.environment, params.plant
    # equilibrium: x_cyl = x_c, load at rest, F1 = K_s (x_c - x_load)
    x_load = (pl.K_s * x_c + env.K_e * env.x_e) / (pl.K_s + env.K_e)
    xs = np.array([x_load, x_c, 0.0, 0.0, pl.K_s * (x_c - x_load)])
    xc = (x_c, 0.0, 0.0, 0.0)

    def f(x):
        return rhs(0.0, x, drc_pump_speed(0.0, x, xc, params, law, cm), pm)

    scale = np.array([1e-3, 1e-3, 1e-2, 1e-2, 1e2])
    J = np.empty((5, 5))
    for j in range(5):
        h = rel_step * scale[j]
        e = np.zeros(5)
        e[j] = h
        J[:, j] = (f(xs + e) - f(xs - e)) / (2 * h)
    return J
