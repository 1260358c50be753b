"""Validation of the linear analysis against the nonlinear simulator (issue 6, section 5).

Three comparisons, each between the nonlinear closed loop of :mod:`hsea_analysis.simulate` and a
linear model of it:

* **Steady-state error** over a K_e sweep: the simulator's ``E = F_r - F_s`` at the end of the
  paper's ramp against Theorem 1's ``e_ss`` (34) in its corrected form
  ``e_ss = K_t/(K_t + K_es) (F_r - K_es x_r + K_es x_e)``, in a case where it is **not** zero
  (a frozen, wrong stiffness estimate, so ``x_r = x_e + F_r/K_es_hat`` with
  ``K_es_hat != K_es``), in the exact case, and with ``x_e != 0`` where the printed (34) and the
  corrected one differ.  Residuals are explained by switching off the disturbance d1 (39), the
  bulk-modulus mismatch (section 4.1.2) and sampling one at a time.
* **Small-signal step responses** about an operating point: the simulator against the ideal loop
  of Theorem 1 (Proposition 1's ``x_cyl = x_c``) and against a full-order linearisation.
* **Empirical frequency response**: the simulator driven by small sinusoids in ``F_r``; the
  magnitude and phase of ``F_s`` fitted by least squares over an integer number of periods after
  the transient, against the linear ``F_s/F_r``.  The frequency characterisation the paper
  leaves as future work (section 5).

The sinusoid and step runs are the simulator's own compiled loop
(:func:`hsea_analysis.sim.run_custom`) with a per-run reference (a sine or a septic step,
:mod:`hsea_analysis.model.reference`); this package keeps no time loop of its own.

The full-order linear model is :func:`hsea_analysis.linear.full_order_loop` (analytic,
sympy-generated Jacobians with respect to the state **and** to the reference ``(F_r, F_r',
F_r'', F_r''')``, which the DRC uses through ``x_c'''``) for C1 and C2, continuous or sampled as
the simulator runs it (:meth:`hsea_analysis.linear.LinearLoop.sampled`: ZOH on ``w_p``,
forward-Euler controller states).  The continuous frequency responses carry a labelled re-check
against central differences of the compiled plant and law (:mod:`hsea_analysis.linear.fd_check`);
the tests compare it with validation's former finite-difference model (``tests/oracles``).  The study design (grids, drive levels, run lengths, tolerances) is :mod:`.study`.

Finding recorded by the amplitude check: under continuous control the C1 loop is *exactly*
linear from ``F_r`` to ``F_s``: ``alpha``, ``beta`` and ``phi`` all scale with ``beta_e`` and
share the volume dependence, so with ``r = beta_p/beta_c`` the plant gets
``F_1' = r (xdot_5eq - k z3)`` at any piston position, and ``z3' = (r - 1) xdot_5eq - r k z3``
with ``x_5eq`` linear in the states and the reference; its measured response does not depend
on the drive amplitude.
"""

from __future__ import annotations

from ._common import linear_loop, operating_point, run_logged
from .analysis import ValidationAnalysis, analyse, best_pid_displacement
from .ess import EssSweep, ess_formula, ess_formula_printed, ess_sweep
from .fit import fit_sine
from .frequency_response import FrequencyResponse, empirical_frequency_response
from .step import StepComparison, step_comparison
from .study import ESS_REL_TOL, FREQ_TOL_DB, FREQ_TOL_DEG, PROP1_TOL, STEP_TOL

__all__ = [
    "ESS_REL_TOL",
    "FREQ_TOL_DB",
    "FREQ_TOL_DEG",
    "PROP1_TOL",
    "STEP_TOL",
    "EssSweep",
    "FrequencyResponse",
    "StepComparison",
    "ValidationAnalysis",
    "analyse",
    "best_pid_displacement",
    "empirical_frequency_response",
    "ess_formula",
    "ess_formula_printed",
    "ess_sweep",
    "fit_sine",
    "linear_loop",
    "operating_point",
    "run_logged",
    "step_comparison",
]
