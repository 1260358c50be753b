"""The plant's rest point holding a constant force ``F_op`` against the environment (no disturbance)."""

from __future__ import annotations

import numpy as np

from .hydraulics import derived, series_stiffness
from .layout import BETA_P

__all__ = ["x_e_for", "rest_positions", "rest_at_x_cyl", "pump_speed"]


def x_e_for(x_cyl: float, F_op: float, K_e: float, K_s: float) -> float:
    """Environment position ``x_e = x_cyl - F_op / K_es`` [m] that puts the piston at ``x_cyl`` [m].

    Elementwise on arrays of points."""
    x = x_cyl if isinstance(x_cyl, np.ndarray) else float(x_cyl)
    return x - F_op / series_stiffness(K_e, K_s)


def rest_positions(x_e: float, F_op: float, K_e: float, K_s: float) -> tuple[float, float]:
    """``(x_load, x_cyl)`` [m] at rest with ``F_1 = F_s = F_e = F_op`` [N]."""
    x1 = x_e + F_op / K_e
    return x1, x1 + F_op / K_s


def rest_at_x_cyl(x_cyl: float, x_e: float, K_e: float, K_s: float) -> tuple[float, float]:
    """``(x_load [m], F_1 [N])`` at rest with the piston held at ``x_cyl`` [m].

    The load settles where spring and environment balance,
    ``x_load = (K_s x_cyl + K_e x_e) / (K_s + K_e)``, and ``F_1 = F_s = K_s (x_cyl - x_load)``.
    """
    x_load = (K_s * x_cyl + K_e * x_e) / (K_s + K_e)
    return x_load, K_s * (x_cyl - x_load)


def pump_speed(x_cyl: float, F_op: float, P) -> float:
    """Pump speed ``w_op = -phi_p F_op / alpha_p`` [rad/s] that makes up the leakage at ``x_cyl``.

    Derived hydraulics (2) with the plant's bulk modulus ``P[beta_p]`` (packed vector ``P``):
    the coefficients of the compiled plant rate, :func:`hsea_analysis.model.hydraulics.derived`.
    With an array ``x_cyl`` of shape (b,) and ``P`` of shape (b, NP), elementwise (the same
    formulas in Python on the columns; numba's compiled code rounds as they do, no fast-math).
    """
    if isinstance(x_cyl, np.ndarray):
        Pt = P.T  # slot -> the points' values
        alpha, _, phi = derived.py_func(x_cyl, Pt[BETA_P], Pt)
        return -phi * F_op / alpha
    alpha, _, phi = derived(float(x_cyl), P[BETA_P], P)
    return -phi * F_op / alpha
