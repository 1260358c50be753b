"""Design of the simulation study: what a working run is, the modes, and every sweep grid of :func:`~hsea_analysis.sim.analysis.analyse`."""

from __future__ import annotations

import numpy as np

__all__ = [
           "BETA_P_FACTORS",
           "DT_FACTORS",
           "DT_MAX_ERROR_FRACTION",
           "DT_SWEEP_T_FINAL_MAX",
           "D_P_GRID",
           "K2_FACTORS",
           "LINEAR_F_OP_FRACTION",
           "MODES",
           "REFERENCE_TRACE_POINTS",
           "WORKS_SS_FRACTION",
]

#: A run "works" (sweeps, :mod:`hsea_analysis.sim.claims`): it completes and the mean ``|E|``
#: over the last second is below this fraction of ``reference.F_max``.
WORKS_SS_FRACTION = 0.05

#: Every scenario runs sampled-data (zero-order hold at ``run.dt``) and with continuous control.
MODES = ("sampled", "continuous")

#: Pump displacements ``D_p`` [m^3/rad] swept for the PID loops C2-C4 (their loop gain is
#: proportional to ``D_p``).  Decides the ``D_p/*`` sweeps and ``D_p_alt``, the displacement
#: of the ``*-Dp_alt`` runs (where most PID runs work).
D_P_GRID = np.logspace(-9, -4, 41)

#: Factors on the file's ``drc.k2`` swept for C1 (rigid), simulated and linearised; includes 1.
#: Decides the ``k2/C1/rigid`` and ``linear_sampled/C1/rigid`` k2 ranges.
K2_FACTORS = np.array([0.02, 0.04, 0.06, 0.08, 0.1, 0.12, 0.14, 0.16, 0.18, 0.2, 0.3, 0.4, 0.6,
                       1.0])

#: Factors on the controller's ``beta_e`` for the plant's bulk modulus swept for C1 (rigid):
#: a plant stiffer or softer than the controller believes.  Decides the ``beta_p`` ranges.
BETA_P_FACTORS = np.logspace(-1.0, 0.75, 15)

#: Factors on ``run.dt`` of the control-period sweep for C1 (rigid); substeps scale with them
#: so the RK4 step stays that of the file.  Decides the ``dt`` ranges.
DT_FACTORS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0)

#: Length cap [s] of each run of the dt sweep.
DT_SWEEP_T_FINAL_MAX = 3.0

#: A run of the dt sweep works when it completes with ``max |E|`` below this fraction of
#: ``F_max``.
DT_MAX_ERROR_FRACTION = 0.05

#: The linearised sampled loop of the sweeps is taken on the rigid environment ``K_e_rigid`` at
#: ``F_op`` = this fraction of ``F_max``.
LINEAR_F_OP_FRACTION = 0.5

#: Samples of the reference traces ``F_r`` and its derivatives over ``[0, t_final]`` (plots).
REFERENCE_TRACE_POINTS = 2001
