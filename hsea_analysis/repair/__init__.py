"""Repairs: for each failing claim, the nearest change of the designer's choices that makes it hold.

``hsea-report repair --params FILE --out DIR`` (:func:`.run.main`) and the report's
``repairs`` stage (:func:`analyse`, a quicker search).  See :mod:`.space` (keys, distance,
the TOML written), :mod:`.search` (the optimisers), :mod:`.problems` (C1, PID, robust term),
:mod:`.estimates` (adaptation gains and the ramp's excitation for Fig. 8's estimates) and
:mod:`.verify` (verification and margins to failure).
"""

from __future__ import annotations

from .run import FULL, QUICK, Repair, RepairAnalysis, analyse, repair_all, write_repairs

__all__ = ["FULL", "QUICK", "Repair", "RepairAnalysis", "analyse", "repair_all",
           "write_repairs"]
