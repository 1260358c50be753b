"""Linear models of the closed loops about an operating point (analytic Jacobians of plant + law).

:mod:`~hsea_analysis.linear.loop` holds :class:`LinearLoop` and :func:`full_order_loop`;
:mod:`~hsea_analysis.linear._generated` the sympy-generated Jacobians;
:mod:`~hsea_analysis.linear.sampled` the one sampled-data discretisation (ZOH plant, Euler
controller); :mod:`~hsea_analysis.linear.systems` the batched rational and state-space systems.
"""

from .loop import (
                   LinearLoop,
                   full_order_loop,
                   operating_point,
                   pid_integral_state,
                   sampled_loop_eigenvalues,
)
from .sampled import sample_loop, sample_with_reference, zoh
from .systems import RationalBatch, StateSpaceBatch

__all__ = ["LinearLoop", "RationalBatch", "StateSpaceBatch", "full_order_loop", "operating_point",
           "pid_integral_state", "sample_loop", "sample_with_reference", "sampled_loop_eigenvalues",
           "zoh"]
