"""Constants of the simulation study: what a working run is, and the modes every scenario runs in."""

from __future__ import annotations

__all__ = ["WORKS_SS_FRACTION", "MODES"]

#: A run "works" (sweeps, :mod:`hsea_analysis.sim.claims`): it completes and the mean ``|E|``
#: over the last second is below this fraction of ``reference.F_max``.
WORKS_SS_FRACTION = 0.05

MODES = ("sampled", "continuous")
