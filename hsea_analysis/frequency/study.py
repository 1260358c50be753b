"""The design of the frequency study: its grids, ranges, limits and verdict tolerances.

Every number here decides an answer of :mod:`hsea_analysis.frequency` (which points are
examined, or where a verdict flips); the numerical methods' own settings (grid density of the
margin search, bisection steps, the finite-difference step) stay with their algorithms.
Tuples ``(lo, hi, n)`` are log-spaced grids, ``np.geomspace(lo, hi, n)``.
"""

from __future__ import annotations

import numpy as np

from ..params import Params

__all__ = [
    "BETA_RATIO_RANGE",
    "BODE_K_E_GRID",
    "BODE_W_GRID",
    "B_E_FACTORS",
    "D_P_FACTOR_RANGE",
    "ESS_TOL",
    "ESS_X_E_FRACTION",
    "FILE_VALUE_RTOL",
    "FILTER_COMPARISON_EVERY",
    "FROM_FILE_RTOL",
    "FULL_ORDER_K_E_GRID",
    "FULL_ORDER_POINTS",
    "GM_LIMIT_DB",
    "K_E_GRID",
    "M_LOAD_FACTOR_RANGE",
    "PASSIVITY_REL_TOL",
    "PM_LIMIT_DEG",
    "ROBUSTNESS_FORCE_FRACTION",
    "ROBUSTNESS_POINTS",
    "default_B_e_values",
    "default_K_e_grid",
]

#: default environment-stiffness sweep [N/m] of the ideal and sampled loops, ``(lo, hi, n)``:
#: the range over which Theorem 1's stability and the margins are judged
K_E_GRID = (1e2, 1e9, 241)
#: default environment dampings of the sweep, as factors of the file's ``environment.B_e``
B_E_FACTORS = (0.1, 1.0, 10.0)
#: relative distance within which a sweep row counts as the file's own K_e (``from_file``)
FROM_FILE_RTOL = 1e-8
#: relative distance within which a file value is already on a grid (not merged in again), and
#: within which the D_p sweep point is the file's D_p (the verdict of freq-robust-pump-displacement)
FILE_VALUE_RTOL = 1e-9
#: phase margin [deg] below which a loop counts as having too little margin (gap verdicts)
PM_LIMIT_DEG = 30.0
#: gain margin [dB] below which a loop counts as having too little margin
GM_LIMIT_DB = 6.0
#: the Tustin / ZOH / Euler filter comparison of the sampled loop uses every n-th sweep point
FILTER_COMPARISON_EVERY = 6
#: stiffnesses [N/m] of the Bode curves, ``(lo, hi, n)``
BODE_K_E_GRID = (1e2, 1e9, 8)
#: frequencies [rad/s] of the Bode curves, ``(lo, hi, n)``
BODE_W_GRID = (1e-1, 1e4, 600)
#: stiffnesses [N/m] at which C1 and C2 are linearised, ``(lo, hi, n)``
FULL_ORDER_K_E_GRID = (1e3, 1e7, 5)
#: operating points of the full-order study as ``(F_op / F_max, x_cyl / x_lim1)``
FULL_ORDER_POINTS = ((0.0, 0.0), (0.5, 0.0), (1.0, 0.5), (1.0, -0.5))
#: number of values in each robustness sweep (bulk-modulus ratio, m_load, D_p)
ROBUSTNESS_POINTS = 7
#: contact force of the robustness operating point, as a fraction of ``reference.F_max``
#: (at ``x_cyl = 0``, the file's K_e and B_e)
ROBUSTNESS_FORCE_FRACTION = 0.5
#: plant/controller bulk-modulus ratios swept, ``(lo, hi)``
BETA_RATIO_RANGE = (0.25, 4.0)
#: load masses swept, as factors of ``plant.m_load``, ``(lo, hi)``
M_LOAD_FACTOR_RANGE = (0.1, 10.0)
#: pump displacements swept, as factors of ``plant.D_p``, ``(lo, hi)`` (the file's value added)
D_P_FACTOR_RANGE = (0.1, 100.0)
#: a band of the port admittance counts as not passive where ``Re Y < -tol max|Y|``
PASSIVITY_REL_TOL = 1e-9
#: largest static force error (relative to F_r) that counts as none (freq-eq33-dc-error)
ESS_TOL = 1e-9
#: environment location of the static-error check when the file's ``x_e`` is 0, as a
#: fraction of ``plant.x_lim2``
ESS_X_E_FRACTION = 0.01


def default_K_e_grid(n: int = K_E_GRID[2], lo: float = K_E_GRID[0],
                     hi: float = K_E_GRID[1]) -> np.ndarray:
    """Log-spaced environment stiffnesses [N/m] for the sweep (default 1e2-1e9, 241 points)."""
    if n < 2 or not (0 < lo < hi):
        raise ValueError(f"need n >= 2 and 0 < lo < hi; got n={n}, lo={lo}, hi={hi}")
    return np.geomspace(lo, hi, n)


def default_B_e_values(params: Params) -> tuple[float, ...]:
    """Environment dampings [N s/m] for the sweep: 0.1, 1 and 10 times ``environment.B_e``.

    When the file's ``B_e`` is 0, the sweep uses the undamped environment only.
    """
    b = params.environment.B_e
    return (0.0,) if b == 0 else tuple(f * b for f in B_E_FACTORS)
