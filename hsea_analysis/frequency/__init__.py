"""Frequency responses, margins, poles and passivity of the HSEA force loop over K_e sweeps.

The loops analysed are

* the **ideal inner loop** of Theorem 1 (Proposition 1's ``x_cyl = x_c``): the
  impedance filter ``1/Z_t`` (26) closes a loop around the load-and-spring
  ``G(s) = Z_e K_s / (Z_e + K_s)`` (31) through the force error ``E = F_r - F_s`` (25);
* the same loop **sampled at** ``params.run.dt`` with a zero-order hold (ZOH) on
  the commanded position and the impedance filter implemented digitally;
* the **full-order** loop (the 5-state actuator with its inner controller), when
  :mod:`hsea_analysis.linearize` provides it.

Every sweep is vectorised: the loop is a batch of rational functions (polynomial
coefficients as arrays, one row per parameter point) or of state-space models
(stacked matrices), evaluated on a frequency grid for all points at once;
crossovers are found from sign changes on the grid and refined by bisection on
the exact function; poles are batched companion-matrix eigenvalues.  The
margin definitions are python-control's (:func:`control.stability_margins`),
so that the two can be compared point by point.

Layout: :mod:`hsea_analysis.linear.systems` (batched rational and state-space systems),
:mod:`.stability_margins` (python-control's margins, batched), :mod:`.polys` (polynomials, bandwidth, poles, Routh),
:mod:`.study` (the grids, ranges and limits of the study), :mod:`.ideal` (the ideal loop),
:mod:`.sweeps` (ideal and sampled sweeps, Bode data), :mod:`.passivity`, :mod:`.full_order`,
:mod:`.robustness`, :mod:`.claims` (the verdicts) and :mod:`.analysis` (:func:`analyse`).
"""

from __future__ import annotations

from ..linear.systems import RationalBatch, StateSpaceBatch
from .analysis import FrequencyAnalysis, analyse
from .full_order import (
    FullOrderStudy,
    study_loop,
)
from .ideal import IdealLoop, ideal_loop
from .passivity import (
    PassivityResult,
    driving_point_impedance,
    passivity_ideal,
    passivity_statespace,
)
from .polys import bandwidth, closed_loop_poles, routh_first_column, routh_stable
from .robustness import RobustnessStudy
from .stability_margins import Margins, margins
from .study import GM_LIMIT_DB, PM_LIMIT_DEG, default_B_e_values, default_K_e_grid
from .sweeps import (
    BodeData,
    IdealSweep,
    SampledLoop,
    SampledSweep,
    ideal_sweep,
    sampled_loop,
    sampled_sweep,
)

__all__ = [
    "GM_LIMIT_DB",
    "PM_LIMIT_DEG",
    "BodeData",
    "FrequencyAnalysis",
    "FullOrderStudy",
    "IdealLoop",
    "IdealSweep",
    "Margins",
    "PassivityResult",
    "RationalBatch",
    "RobustnessStudy",
    "SampledLoop",
    "SampledSweep",
    "StateSpaceBatch",
    "analyse",
    "bandwidth",
    "closed_loop_poles",
    "default_B_e_values",
    "default_K_e_grid",
    "driving_point_impedance",
    "ideal_loop",
    "ideal_sweep",
    "margins",
    "passivity_ideal",
    "passivity_statespace",
    "routh_first_column",
    "routh_stable",
    "sampled_loop",
    "sampled_sweep",
    "study_loop",
]

