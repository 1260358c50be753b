"""Linear models of the closed loops about an operating point (analytic Jacobians of plant + law).

:mod:`~hsea_analysis.linear.loop` holds :class:`LinearLoop` and :func:`full_order_loop`;
:mod:`~hsea_analysis.linear._generated` the sympy-generated Jacobians.
"""

from .loop import (
                   LinearLoop,
                   full_order_loop,
                   operating_point,
                   pid_integral_state,
                   sampled_loop_eigenvalues,
)

__all__ = ["LinearLoop", "full_order_loop", "operating_point", "pid_integral_state",
           "sampled_loop_eigenvalues"]
