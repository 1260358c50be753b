"""The validation's study design: grids, drive levels, run lengths and verdict tolerances.

Every number here changes an answer of :func:`hsea_analysis.validation.analyse` (a grid, a
drive level, a window, a tolerance); the functions take them as defaults or use them directly.
Numerical guards (``1e-12`` s comparisons, finite-difference steps) stay where they are used.
"""

from __future__ import annotations

__all__ = [
    "AMPLITUDE_LARGE_OF_F0", "C1_SAMPLED_PERIOD_FACTORS", "C2_ESS_MAX_SETTLE_S",
    "C2_ESS_N_SLOW_K_E", "C2_STEP_MAX_SETTLE_S", "DENSE_N_FREQUENCY", "DENSE_N_K_E",
    "DRIVE_OF_F0", "DRIVE_OF_F_MAX", "ESS_K_E_CANDIDATES", "ESS_K_E_MAX_OF_K_E", "ESS_K_E_MIN",
    "ESS_LAST_WINDOW_S", "ESS_N_K_E", "ESS_OFFSET_K_E_DIVISOR", "ESS_OFFSET_MIN_K_E",
    "ESS_REL_FLOOR_OF_F_MAX", "ESS_REL_TOL", "ESS_SIGN_POINTS", "ESS_STROKE_FRACTION",
    "ESS_T_FINAL_S", "F0_OF_F_MAX", "FIT_MIN_WINDOW_S", "FREQ_MAX_TRANSIENT_S", "FREQ_TOL_DB",
    "FREQ_TOL_DEG", "GRID_STROKE_FRACTION", "N_AMPLITUDE_FREQUENCIES", "OMEGA_MAX", "OMEGA_MIN",
    "OMEGA_N", "OPERATING_POINT_STROKE_FRACTION", "OPERATING_STROKE_FRACTION", "PID_D_P_FACTOR_MAX", "PID_D_P_FACTOR_MIN",
    "PID_D_P_N", "PROP1_TOL", "RESONANCE_RISE_DB", "SETTLE_TIME_CONSTANTS",
    "STEP_T0_S", "STEP_TOL", "STEP_T_FINAL_S", "STEP_T_RISE_S", "STUDY_ESS_STROKE_FRACTION",
    "STUDY_ESS_T_FINAL_S", "X_E_OFFSET_OF_X_LIM1",
]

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
#: the measured |F_s/F_r| counts as resonant when it rises this far [dB] above its value at
#: the lowest drive frequency
RESONANCE_RISE_DB = 1.0

# ---------------------------------------------------------------- operating point, drive levels
#: operating point of the step and frequency comparisons, x reference.F_max
F0_OF_F_MAX = 0.5
#: the operating point's steady piston position stays within this fraction of x_lim1
OPERATING_STROKE_FRACTION = 0.5
#: an operating point (:func:`~hsea_analysis.validation.operating_point`) is refused when its
#: piston position reaches this fraction of x_lim1
OPERATING_POINT_STROKE_FRACTION = 0.9
#: default step size / sine amplitude of the stand-alone functions, x reference.F_max
DRIVE_OF_F_MAX = 0.01
#: step size and sine amplitude of the analysis, x F0 (= F_max/100 at F0 = F_max/2)
DRIVE_OF_F0 = 0.02
#: large-signal drive of the amplitude check, x F0, at this many of the drive frequencies
AMPLITUDE_LARGE_OF_F0 = 0.8
N_AMPLITUDE_FREQUENCIES = 6

# ---------------------------------------------------------------- e_ss sweeps
#: number of K_e of a sweep
ESS_N_K_E = 24
#: run length [s] of a stand-alone sweep and of the analysis' C1 sweeps
ESS_T_FINAL_S = 15.0
STUDY_ESS_T_FINAL_S = 12.0
#: the sweep keeps the predicted steady |x_c| below this fraction of x_lim1 (stand-alone
#: default, and the analysis' sweeps)
ESS_STROKE_FRACTION = 0.6
STUDY_ESS_STROKE_FRACTION = 0.7
#: default fraction of x_lim1 of the K_e grid builder
GRID_STROKE_FRACTION = 0.5
#: K_e grid: candidates log-spaced on [ESS_K_E_MIN, ESS_K_E_MAX_OF_K_E x environment.K_e]
ESS_K_E_MIN = 1e2
ESS_K_E_MAX_OF_K_E = 100.0
ESS_K_E_CANDIDATES = 400
#: the x_e-offset case: x_e = X_E_OFFSET_OF_X_LIM1 x_lim1, max(ESS_OFFSET_MIN_K_E,
#: n // ESS_OFFSET_K_E_DIVISOR) K_e
X_E_OFFSET_OF_X_LIM1 = 0.2
ESS_OFFSET_MIN_K_E = 8
ESS_OFFSET_K_E_DIVISOR = 3
#: single runs that log the signed E, at this many K_e of the sweep
ESS_SIGN_POINTS = 3
#: the steady error is the mean over the last ESS_LAST_WINDOW_S of a run [s]
ESS_LAST_WINDOW_S = 1.0
#: |e_ss| below this fraction of F_max gets no relative difference
ESS_REL_FLOOR_OF_F_MAX = 1e-3
#: points of the dense formula curves (plots)
DENSE_N_K_E = 300
#: C1 is also swept sampled at the longest of these fractions of run.dt that is stable
C1_SAMPLED_PERIOD_FACTORS = (0.5, 0.2, 0.1, 0.05)
#: C2 sweep: run length from the slowest decay over this many K_e, capped [s]
C2_ESS_N_SLOW_K_E = 5
C2_ESS_MAX_SETTLE_S = 120.0

# ---------------------------------------------------------------- runs to steady state
#: a run settles after this many slowest time constants (1/sigma)
SETTLE_TIME_CONSTANTS = 12.0

# ---------------------------------------------------------------- step responses
#: septic step: start [s], rise time [s], run length [s]
STEP_T0_S = 0.1
STEP_T_RISE_S = 0.05
STEP_T_FINAL_S = 6.0
#: the C2 step runs SETTLE_TIME_CONSTANTS / sigma, capped [s]
C2_STEP_MAX_SETTLE_S = 60.0

# ---------------------------------------------------------------- frequency response
#: default drive frequencies: OMEGA_N log-spaced in [OMEGA_MIN, OMEGA_MAX] rad/s
OMEGA_MIN = 0.1
OMEGA_MAX = 100.0
OMEGA_N = 20
#: shortest fit window [s] (an integer number of periods covering it)
FIT_MIN_WINDOW_S = 2.0
#: longest discarded transient [s]
FREQ_MAX_TRANSIENT_S = 40.0
#: points of the dense linear responses (Bode plots)
DENSE_N_FREQUENCY = 400

# ---------------------------------------------------------------- PID displacement scan
#: D_p factors scanned for the sampled C2 loop: PID_D_P_N log-spaced in [MIN, MAX] x plant.D_p
PID_D_P_FACTOR_MIN = 1e-3
PID_D_P_FACTOR_MAX = 1.0
PID_D_P_N = 25
