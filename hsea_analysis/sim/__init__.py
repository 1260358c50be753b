"""Closed-loop time simulation of the HSEA under C1-C4 -> labelled results; no plotting.

The plant (8) is integrated by classical RK4 with ``run.substeps`` steps per control period
``run.dt``; the control law is sampled at ``t_k = k dt`` and held (zero-order hold), or evaluated
continuously (``continuous=True``).  The compiled core is :mod:`hsea_analysis.sim.kernel`
(one run, parallel batch) and :mod:`hsea_analysis.sim.kernel_soa` (batch vectorised over runs).

A run that reaches a stroke end-stop (6)/(7), produces a non-finite state or lets ``|F_1|`` exceed
``F_div`` stops there and raises :class:`SimulationError` (or, with ``on_failure="flag"``, returns a
result with ``failed=True`` and the same message): nothing is clipped silently.
"""

from .analysis import SimulationAnalysis, analyse
from .results import AUG_STATE_NAMES, BatchResult, SimulationError, SimulationResult
from .run import run_custom, simulate, simulate_batch
from .scenarios import SCENARIOS, scenario_setup
from .stability import rk4_stability, settling_time
from .study import MODES, WORKS_SS_FRACTION

__all__ = ["SCENARIOS", "AUG_STATE_NAMES", "SimulationError", "SimulationResult", "BatchResult",
           "run_custom", "scenario_setup", "simulate", "simulate_batch", "settling_time", "MODES",
           "SimulationAnalysis", "analyse", "rk4_stability", "WORKS_SS_FRACTION"]
