"""Lyapunov certificates (cvxpy LMIs) for Proposition 1, Theorem 1 and Proposition 2.

Every certificate is solved on a scaled copy of the system and re-verified with numpy
(:mod:`~hsea_analysis.lmi.certificates`).  The rates the paper states are read from
:mod:`hsea_analysis.symbolic.paper_eqs` (``eq16_line1``, ``eq17_lambda``) at analysis time; the numeric
kernels never import sympy.

Modules
-------
* :mod:`~hsea_analysis.lmi.certificates`: generic LMIs, :func:`lyapunov_lmi` (common
  quadratic P over vertex matrices, with a decay rate), :func:`max_decay_rate` (bisection),
  :func:`affine_lyapunov_lmi` (parameter-dependent ``P(k) = P0 + k P1`` with
  multi-convexity), :func:`rate_certified_by`.
* :mod:`~hsea_analysis.lmi.prop1`, Proposition 1 (eqs. (9)-(17)): :func:`z_dynamics_matrix`,
  :func:`closed_loop_jacobian`, :func:`disturbance_sup`,
  :func:`ultimate_bounds`, :func:`compare_bound_with_trajectory`.
* :mod:`~hsea_analysis.lmi.theorem1`, Theorem 1 (eqs. (26)-(34)): :func:`ideal_loop_matrices`,
  :func:`ideal_loop_energy`, :func:`full_order_matrix` (C1 + impedance + plant, 7 states),
  :func:`robust_K_e_interval`.
* :mod:`~hsea_analysis.lmi.prop2`, Proposition 2 (eqs. (21)-(24)): :func:`excitation`,
  :func:`adaptation_rates`, :func:`ideal_adaptation_trajectory`.
* :mod:`~hsea_analysis.lmi.analysis`: :func:`analyse` -> :class:`LMIAnalysis` with
  ``.summary()`` and ``.checks()`` (the verdicts of :mod:`~hsea_analysis.lmi.claims`).
"""

from __future__ import annotations

from .analysis import LMIAnalysis, analyse
from .certificates import (
    STATUSES,
    Certificate,
    DecayRate,
    Scaling,
    affine_lyapunov_lmi,
    diagonal_scaling,
    lyapunov_lmi,
    max_decay_rate,
    rate_certified_by,
    spectral_abscissa,
)
from .claims import lmi_checks
from .prop1 import (
    DRC_LAWS,
    Z_NAMES,
    UltimateBounds,
    closed_loop_jacobian,
    compare_bound_with_trajectory,
    disturbance_sup,
    ultimate_bounds,
    z_dynamics_matrix,
)
from .prop2 import (
    PE_RATIO_THRESHOLD,
    AdaptationRates,
    Excitation,
    adaptation_rates,
    excitation,
    ideal_adaptation_trajectory,
)
from .theorem1 import (
    FULL_STATE_NAMES,
    IDEAL_STATE_NAMES,
    RobustInterval,
    full_order_matrix,
    ideal_loop_A,
    ideal_loop_energy,
    ideal_loop_matrices,
    robust_K_e_interval,
)

__all__ = [
    "DRC_LAWS",
    "FULL_STATE_NAMES",
    "IDEAL_STATE_NAMES",
    "PE_RATIO_THRESHOLD",
    "STATUSES",
    "Z_NAMES",
    "AdaptationRates",
    "Certificate",
    "DecayRate",
    "Excitation",
    "LMIAnalysis",
    "RobustInterval",
    "Scaling",
    "UltimateBounds",
    "adaptation_rates",
    "affine_lyapunov_lmi",
    "analyse",
    "closed_loop_jacobian",
    "compare_bound_with_trajectory",
    "diagonal_scaling",
    "disturbance_sup",
    "excitation",
    "full_order_matrix",
    "ideal_adaptation_trajectory",
    "ideal_loop_A",
    "ideal_loop_energy",
    "ideal_loop_matrices",
    "lmi_checks",
    "lyapunov_lmi",
    "max_decay_rate",
    "rate_certified_by",
    "robust_K_e_interval",
    "spectral_abscissa",
    "ultimate_bounds",
    "z_dynamics_matrix",
]
