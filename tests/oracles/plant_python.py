"""Test oracle: the 5-state HSEA plant of eq. (8) in plain Python (dataclass, hydraulic coefficients, rhs).

State ``x = (x_load, x_cyl, xdot_load, xdot_cyl, F_1)`` (eq. (8)); input ``u = w_p``
(pump speed, rad/s).  The hydraulic coefficients come from chamber continuity
(see :mod:`hsea_analysis.symbolic` for the derivation):

* ``alpha = beta_e D_p (A1/V1 + A2/V2)``      [N/rad]
* ``beta  = -beta_e (A1^2/V1 + A2^2/V2)``     [N/m]
* ``phi   = -beta_e L_p (1/V1 + 1/V2)``       [1/s]  (exact for A1 = A2)

The paper's printed forms (3)-(5) remain available as ``form="printed"`` so that
their effect can be shown.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hsea_analysis.params import Params
from hsea_analysis.model.plant import F1, STATE_NAMES, STATE_UNITS, V_CYL, V_LOAD, X_CYL, X_LOAD  # noqa: F401

__all__ = [
    "PlantModel",
    "plant_model",
    "hydraulic_coefficients",
    "volumes",
    "disturbance",
    "rhs",
    "forces",
]


@dataclass(frozen=True)
class PlantModel:
    """Numeric coefficients of one plant configuration, all SI.

    ``form`` is ``"derived"`` (first-principles hydraulics) or ``"printed"``
    (eqs. (3)-(5) as printed).  ``d1_on`` switches the disturbance (39).
    """

    m_cyl: float
    m_load: float
    B_cyl: float
    K_s: float
    K_e: float
    B_e: float
    x_e: float
    A1: float
    A2: float
    V_A0: float
    V_B0: float
    L_p: float
    D_p: float
    beta_e: float
    d1_a: float
    d1_b: float
    d1_c: float
    d1_t0: float
    d1_omega: float
    x_lim1: float
    x_lim2: float
    form: str = "derived"
    d1_on: bool = True

    @property
    def printed(self) -> bool:
        return self.form == "printed"


def plant_model(
    params: Params,
    *,
    K_e: float | None = None,
    B_e: float | None = None,
    beta_e: float | None = None,
    form: str = "derived",
    d1_on: bool = True,
) -> PlantModel:
    """Numeric plant for ``params``; ``K_e``, ``B_e``, ``beta_e`` override the file's values.

    By default the environment is the adaptive case (``environment.K_e``) and the
    bulk modulus is the *plant's* (``plant.beta_e``).
    """
    if form not in ("derived", "printed"):
        raise ValueError(f"form must be 'derived' or 'printed'; got {form!r}")
    pl, env, d = params.plant, params.environment, params.disturbance
    return PlantModel(
        m_cyl=pl.m_cyl, m_load=pl.m_load, B_cyl=pl.B_cyl, K_s=pl.K_s,
        K_e=env.K_e if K_e is None else float(K_e),
        B_e=env.B_e if B_e is None else float(B_e),
        x_e=env.x_e, A1=pl.A1, A2=pl.A2, V_A0=pl.V_A0, V_B0=pl.V_B0, L_p=pl.L_p, D_p=pl.D_p,
        beta_e=pl.beta_e if beta_e is None else float(beta_e),
        d1_a=d.a, d1_b=d.b, d1_c=d.c, d1_t0=d.t0, d1_omega=d.omega,
        x_lim1=pl.x_lim1, x_lim2=pl.x_lim2, form=form, d1_on=d1_on,
    )


def volumes(x_cyl: float, m: PlantModel) -> tuple[float, float]:
    """Chamber volumes ``V1 = V_A0 + A1 x_cyl`` and ``V2 = V_B0 - A2 x_cyl`` [m^3]."""
    return m.V_A0 + m.A1 * x_cyl, m.V_B0 - m.A2 * x_cyl


def hydraulic_coefficients(x_cyl: float, m: PlantModel, beta_e: float | None = None):
    """``(alpha, beta, phi)`` of eq. (2) at piston position ``x_cyl`` [m].

    Parameters
    ----------
    x_cyl : float
        Piston position, m.
    m : PlantModel
        Plant configuration; ``m.form`` selects derived or printed coefficients.
    beta_e : float, optional
        Bulk modulus to use (Pa); defaults to ``m.beta_e``.  The controller
        passes its own value here.

    Notes
    -----
    Eqs. (3)-(5).  The derived forms follow from chamber continuity; the
    printed forms are reproduced verbatim for comparison.
    """
    b = m.beta_e if beta_e is None else beta_e
    V1, V2 = volumes(x_cyl, m)
    if m.form == "printed":
        alpha = (V1 / m.A1 + V2 / m.A2) * b * m.D_p
        beta = (m.A1 ** 2 / V1 + m.A2 ** 2 / V2) * b
        phi = (1.0 / V1 + 1.0 / V2) * m.L_p * b
    else:
        alpha = b * m.D_p * (m.A1 / V1 + m.A2 / V2)
        beta = -b * (m.A1 ** 2 / V1 + m.A2 ** 2 / V2)
        phi = -b * m.L_p * (1.0 / V1 + 1.0 / V2)
    return alpha, beta, phi


def disturbance(t: float, m: PlantModel) -> float:
    """``d1(t) = (a + b exp(-c (t - t0))) sin(omega t)`` [N/s], eq. (39)."""
    if not m.d1_on:
        return 0.0
    return (m.d1_a + m.d1_b * math.exp(-m.d1_c * (t - m.d1_t0))) * math.sin(m.d1_omega * t)


def forces(x, m: PlantModel):
    """Spring force ``F_s = K_s (x_cyl - x_load)`` and contact force ``F_e`` [N].

    ``F_e = K_e (x_load - x_e) + B_e xdot_load`` is the force the environment
    spring-damper carries (the paper's (30) drops the damper; (19) keeps it).
    """
    x = np.asarray(x, dtype=float)
    F_s = m.K_s * (x[..., X_CYL] - x[..., X_LOAD])
    F_e = m.K_e * (x[..., X_LOAD] - m.x_e) + m.B_e * x[..., V_LOAD]
    return F_s, F_e


def rhs(t: float, x, u: float, m: PlantModel) -> np.ndarray:
    """Time derivative of the plant state, eq. (8).

    Parameters
    ----------
    t : float
        Time, s (enters only through the disturbance d1).
    x : array_like, shape (5,)
        State ``(x_load [m], x_cyl [m], xdot_load [m/s], xdot_cyl [m/s], F_1 [N])``.
    u : float
        Pump speed ``w_p``, rad/s.
    m : PlantModel
        Plant configuration.

    Returns
    -------
    numpy.ndarray, shape (5,)

    Notes
    -----
    The load equation is eq. (1) with the environment at ``x_e``:
    ``m_load xddot_load = -B_e xdot_load - K_e (x_load - x_e) + K_s (x_cyl - x_load)``.
    """
    x1, x2, x3, x4, x5 = x[0], x[1], x[2], x[3], x[4]
    alpha, beta, phi = hydraulic_coefficients(x2, m)
    dx = np.empty(5)
    dx[0] = x3
    dx[1] = x4
    dx[2] = (-m.B_e * x3 - m.K_e * (x1 - m.x_e) + m.K_s * (x2 - x1)) / m.m_load
    dx[3] = (-m.B_cyl * x4 - m.K_s * (x2 - x1) + x5) / m.m_cyl
    dx[4] = alpha * u + beta * x4 + phi * x5 + disturbance(t, m)
    return dx
