"""The validation's study design: grids, drive levels, run lengths and verdict tolerances."""

from __future__ import annotations

__all__ = ["ESS_REL_TOL", "FREQ_TOL_DB", "FREQ_TOL_DEG", "PROP1_TOL", "STEP_TOL"]

# ---------------------------------------------------------------- verdict tolerances
#: relative tolerance of the e_ss comparison (x F_r absolute in the exact case)
ESS_REL_TOL = 1e-3
#: max |F_s,sim - F_s,lin| over the step size
STEP_TOL = 1e-2
#: magnitude [dB] and phase [deg] tolerances of the empirical frequency response
FREQ_TOL_DB = 0.1
FREQ_TOL_DEG = 1.0
#: max |x_cyl - x_c| / max |x_c excursion| of Proposition 1
PROP1_TOL = 1e-2
