"""First-principles sympy derivations of the paper's model, controller and impedance loop.

One module per part of the paper: :mod:`~hsea_analysis.symbolic.hydraulics` (1)-(8),
:mod:`~hsea_analysis.symbolic.backstepping` (9)-(17),
:mod:`~hsea_analysis.symbolic.adaptation` (19)-(24),
:mod:`~hsea_analysis.symbolic.impedance` (25)-(34) and
:mod:`~hsea_analysis.symbolic.pid` (37), (38); the shared symbols are in
:mod:`~hsea_analysis.symbolic.symbols`, the paper's printed equations in
:mod:`~hsea_analysis.symbolic.paper_eqs` and the dimension checker in
:mod:`~hsea_analysis.symbolic.units`.

Each public ``derive_*`` function is pure (no arguments that change its
meaning, or hashable sympy arguments) and cached with :func:`functools.lru_cache`;
only the derivations are cached, never a verdict (verdicts are computed in
:mod:`hsea_analysis.ledger` by comparing these results with the transcriptions in
:mod:`hsea_analysis.symbolic.paper_eqs`).

Numeric helpers (:func:`routh_conditions_numeric`, :func:`ideal_loop_char_poly_coeffs`)
evaluate the sympy results with :func:`sympy.lambdify`; callers pass floats and get
floats, so numeric modules can use them without building sympy expressions.
"""

from __future__ import annotations

from .adaptation import Adaptation, derive_adaptation, quadratic_form_matrix
from .backstepping import (
    Backstepping,
    arc_gain_requirement,
    bulk_modulus_mismatch,
    comparison_bound_residual,
    corrected_laws,
    cross_term_cancelling_gains,
    ddt,
    derive_backstepping,
    minimal_laws,
    plant_field,
)
from .hydraulics import (
    Hydraulics,
    derive_hydraulics,
    derive_state_equations,
    gamma_remainder,
    newton_balances,
)
from .impedance import (
    ImpedanceLoop,
    derive_impedance_loop,
    has_positive_coefficients,
    hurwitz_delta3_certificate,
    ideal_loop_char_poly_coeffs,
    ideal_loop_polynomial,
    routh_conditions_numeric,
    routh_hurwitz_conditions,
)
from .pid import pid_loop_constant_coefficient

__all__ = [
    # hydraulics and state equations
    "Hydraulics",
    "derive_hydraulics",
    "gamma_remainder",
    "derive_state_equations",
    "newton_balances",
    "ddt",
    "plant_field",
    # backstepping
    "Backstepping",
    "derive_backstepping",
    "minimal_laws",
    "corrected_laws",
    "cross_term_cancelling_gains",
    "arc_gain_requirement",
    "comparison_bound_residual",
    "bulk_modulus_mismatch",
    # adaptation
    "Adaptation",
    "derive_adaptation",
    "quadratic_form_matrix",
    # PID sign
    "pid_loop_constant_coefficient",
    # impedance loop
    "ImpedanceLoop",
    "derive_impedance_loop",
    "ideal_loop_polynomial",
    "routh_hurwitz_conditions",
    "hurwitz_delta3_certificate",
    "has_positive_coefficients",
    "routh_conditions_numeric",
    "ideal_loop_char_poly_coeffs",
]
