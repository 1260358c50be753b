"""Labelled results of closed-loop runs: one run, a batch of runs, and the error a failed run raises."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..model.layout import CTRL_STATE_NAMES
from ..model.plant import STATE_NAMES, STATE_UNITS

__all__ = ["AUG_STATE_NAMES", "SimulationError", "SimulationResult", "BatchResult"]


AUG_STATE_NAMES = STATE_NAMES + CTRL_STATE_NAMES


class SimulationError(RuntimeError):
    """A run hit an end-stop, went non-finite or diverged; the message gives time and state."""

    def __init__(self, message: str, result: "SimulationResult | None" = None):
        super().__init__(message)
        self.result = result


@dataclass(frozen=True)
class SimulationResult:
    """One closed-loop run, sampled at the control instants.

    Attributes
    ----------
    controller, scenario : str
        ``"C1"``-``"C4"``; ``"rigid"``, ``"adaptive"``, ``"variable"`` or ``"known"``.
    t : ndarray, shape (n,)
        Sample times [s].
    x : ndarray, shape (n, 5)
        Plant state, columns :data:`hsea_analysis.model.plant.STATE_NAMES`.
    c : ndarray, shape (n, 5)
        Controller state, columns ``CTRL_STATE_NAMES`` (``x_p, v_p, integral, K_e_hat, B_e_hat``).
    w_p : ndarray, shape (n,)
        Pump speed command [rad/s] (held over the following period).
    F_r, F_s, F_e, E : ndarray
        Reference, spring and contact force and ``E = F_r - F_s`` [N].
    E_contact : ndarray
        Contact-force error ``F_r - F_e`` [N] (jumps with ``K_e`` at a stiffness step, where
        ``E`` is continuous).
    K_e : ndarray
        True environment stiffness [N/m] (steps in the variable case).
    failed : bool
        ``True`` if the run stopped early, or if the plant step ``dt / substeps`` is outside the
        RK4 stability region for the fastest plant mode (:func:`rk4_stability`; the trace is then
        not a solution of (8)); ``message`` says why, when and in which state.
    metrics : dict
        ``rms_force_error_N``, ``max_force_error_N``, ``steady_state_error_N`` (mean ``|E|`` over
        the last second), ``settling_time_s``, ``x_p_min_m``, ``x_p_max_m``, ``max_abs_w_p_rad_s``,
        ``K_e_hat_final``, ``B_e_hat_final``, all of ``E = F_r - F_s``; the same for the
        contact-force error ``F_r - F_e``: ``rms_contact_force_error_N``,
        ``max_contact_force_error_N``, ``steady_state_contact_force_error_N``,
        ``settling_time_contact_s`` (same samples, same band).
    """

    controller: str
    scenario: str
    t: np.ndarray
    x: np.ndarray
    c: np.ndarray
    w_p: np.ndarray
    F_r: np.ndarray
    F_s: np.ndarray
    F_e: np.ndarray
    E: np.ndarray
    E_contact: np.ndarray
    K_e: np.ndarray
    failed: bool
    message: str
    metrics: dict
    state_names: tuple = STATE_NAMES
    state_units: tuple = STATE_UNITS
    ctrl_state_names: tuple = CTRL_STATE_NAMES
    options: dict = field(default_factory=dict)
    t_failed_s: float = math.nan
    """Time the run stopped [s] (``nan`` if it did not fail; 0 for an RK4-unstable step)."""

    @property
    def x_p(self) -> np.ndarray:
        """Impedance position perturbation ``x_p`` [m]."""
        return self.c[:, CTRL_STATE_NAMES.index("x_p")]

    @property
    def K_e_hat(self) -> np.ndarray:
        """Stiffness estimate [N/m]."""
        return self.c[:, CTRL_STATE_NAMES.index("K_e_hat")]

    @property
    def B_e_hat(self) -> np.ndarray:
        """Damping estimate [N s/m]."""
        return self.c[:, CTRL_STATE_NAMES.index("B_e_hat")]

    def state(self, name: str) -> np.ndarray:
        """Plant or controller state column by name."""
        if name in STATE_NAMES:
            return self.x[:, STATE_NAMES.index(name)]
        if name in CTRL_STATE_NAMES:
            return self.c[:, CTRL_STATE_NAMES.index(name)]
        raise ValueError(f"unknown state {name!r}; expected one of {AUG_STATE_NAMES}")


@dataclass(frozen=True)
class BatchResult:
    """Metrics of many runs of one controller and scenario over parameter sets.

    ``metrics[name]`` is an array over runs (names of :data:`_sim_kernel.METRIC_NAMES`);
    ``status`` 0 is success, other codes index :data:`_sim_kernel.STATUS_MESSAGES`.
    """

    controller: str
    scenario: str
    values: dict
    metrics: dict
    status: np.ndarray
    fail_time: np.ndarray

    @property
    def failed(self) -> np.ndarray:
        return self.status != 0
