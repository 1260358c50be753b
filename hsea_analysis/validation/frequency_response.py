"""Empirical frequency response: the simulator driven by small sinusoids against linear F_s/F_r."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..linear.fd_check import loop_max_rel_diff
from ..model.layout import idx
from ..model.reference import REF_SINE
from ..params import Params
from ._common import (
    SOURCE_CONTINUOUS,
    SOURCE_SAMPLED,
    _wrap_deg,
    linear_loop,
    operating_point,
    run_logged,
    sampled_response,
)
from .fit import fit_sines
from .study import (
    DENSE_N_FREQUENCY,
    DRIVE_OF_F_MAX,
    F0_OF_F_MAX,
    FIT_MIN_WINDOW_S,
    FREQ_MAX_TRANSIENT_S,
    OMEGA_MAX,
    OMEGA_MIN,
    OMEGA_N,
    SETTLE_TIME_CONSTANTS,
)

__all__ = ["FrequencyResponse", "empirical_frequency_response"]


@dataclass(frozen=True)
class FrequencyResponse:
    """Empirical ``F_s/F_r`` of the simulator against the linear responses.

    Attributes
    ----------
    omega : ndarray
        Drive frequencies [rad/s].
    H_sim : ndarray of complex
        Fitted ``F_s`` phasor over the ``F_r`` amplitude.
    H_ideal, H_full : ndarray of complex
        Ideal loop and full-order linearisation (sampled when the run is).
    inner : ndarray of complex
        Fitted ``X_cyl/X_c`` (Proposition 1: 1 for a perfect inner loop).
    fit_rms : ndarray
        RMS fit residual over the amplitude of ``F_s`` (nonlinearity, leftover transient).
    t_transient, windows : float, ndarray
        Discarded transient [s] and fit windows [s] (integer numbers of periods).
    omega_dense, H_ideal_dense, H_full_dense : ndarray
        The linear responses on a fine grid over the same band (for Bode plots).
    full_order_source : str
        Which linearisation ``H_full`` is (:func:`._common.linear_loop`, continuous or
        sampled); ``fd_vs_analytic_rel`` the labelled re-check of a continuous one: the largest
        relative difference on ``omega`` between its loop gain at the pump input and central
        differences of the compiled plant and law (:func:`hsea_analysis.linear.fd_check.
        loop_max_rel_diff`; NaN for a sampled run).
    """

    controller: str
    mode: str
    F0: float
    amplitude: float
    omega: np.ndarray
    H_sim: np.ndarray
    H_ideal: np.ndarray
    H_full: np.ndarray
    inner: np.ndarray
    fit_rms: np.ndarray
    t_transient: float
    windows: np.ndarray
    status: np.ndarray
    overrides: dict = field(default_factory=dict)
    omega_dense: np.ndarray | None = None
    H_ideal_dense: np.ndarray | None = None
    H_full_dense: np.ndarray | None = None
    full_order_source: str = ""
    fd_vs_analytic_rel: float = math.nan
    K_e: float = math.nan
    B_e: float = math.nan

    def rows(self) -> list:
        db = lambda h: 20.0 * np.log10(np.abs(h))
        deg = lambda h: np.degrees(np.angle(h))
        out = []
        for i, w in enumerate(self.omega):
            hs, hi, hf = self.H_sim[i], self.H_ideal[i], self.H_full[i]
            out.append({
                "omega_rad_s": float(w), "mag_db_sim": float(db(hs)),
                "mag_db_linear": float(db(hi)), "phase_deg_sim": float(deg(hs)),
                "phase_deg_linear": float(deg(hi)), "d_mag_db": float(db(hs) - db(hi)),
                "d_phase_deg": float(_wrap_deg(deg(hs) - deg(hi))),
                "mag_db_full_order": float(db(hf)), "phase_deg_full_order": float(deg(hf)),
                "d_mag_db_full_order": float(db(hs) - db(hf)),
                "d_phase_deg_full_order": float(_wrap_deg(deg(hs) - deg(hf))),
                "inner_loop_mag_db": float(db(self.inner[i])),
                "inner_loop_phase_deg": float(deg(self.inner[i])),
                "fit_rms_rel": float(self.fit_rms[i]), "window_s": float(self.windows[i]),
                "status": int(self.status[i])})
        return out

    def worst(self) -> dict:
        r = [x for x in self.rows() if x["status"] == 0]
        g = lambda k: max((abs(x[k]) for x in r), default=math.nan)
        return {"max_abs_d_mag_db": g("d_mag_db"), "max_abs_d_phase_deg": g("d_phase_deg"),
                "max_abs_d_mag_db_full_order": g("d_mag_db_full_order"),
                "max_abs_d_phase_deg_full_order": g("d_phase_deg_full_order"),
                "max_fit_rms_rel": g("fit_rms_rel"), "n_ok": len(r), "n": len(self.omega)}


def empirical_frequency_response(params: Params, controller: str = "C1", *,
                                 continuous: bool = True, omega=None, F0: float | None = None,
                                 amplitude: float | None = None,
                                 min_window: float = FIT_MIN_WINDOW_S,
                                 settle_factor: float = SETTLE_TIME_CONSTANTS,
                                 max_transient: float = FREQ_MAX_TRANSIENT_S,
                                 dt: float | None = None, substeps: int | None = None,
                                 **overrides) -> FrequencyResponse:
    """Drive the simulator with ``F_r = F0 + a sin(omega t)`` and fit ``F_s`` at ``omega``.

    Parameters
    ----------
    omega : array_like, optional
        Drive frequencies [rad/s]; default 20 log-spaced in 0.1-100 rad/s.
    F0, amplitude : float, optional
        Operating point and amplitude [N]; default ``F_max/2`` and ``F_max/100``.
    min_window : float
        Shortest fit window [s]; the window is the smallest integer number of periods
        (at least one) that covers it.
    settle_factor : float
        Transient discarded: ``settle_factor / sigma`` with ``sigma`` the smallest decay rate of
        the full-order linearisation (capped at ``max_transient`` s).
    dt, substeps : optional
        Control period [s] and RK4 steps per period of a sampled run; default ``params.run``.
    **overrides
        Passed to :func:`operating_point` (``D_p``, ``beta_c``, ``d1_on`` ...).

    Notes
    -----
    One run per frequency, all in parallel through the compiled loop; the fit is
    :func:`fit_sine` over the window.  The sampled-data linear response is the discrete
    full-order loop at the same ``dt``; the ideal loop is continuous in every case.
    """
    from ..frequency import ideal_loop

    F_max = params.reference.F_max
    F0 = F0_OF_F_MAX * F_max if F0 is None else float(F0)
    a = DRIVE_OF_F_MAX * F_max if amplitude is None else float(amplitude)
    w = (np.geomspace(OMEGA_MIN, OMEGA_MAX, OMEGA_N) if omega is None
         else np.asarray(omega, float).ravel())
    if np.any(~(w > 0)):
        raise ValueError("omega must be > 0 rad/s")
    dt = params.run.dt if dt is None else float(dt)
    if not continuous and np.any(w >= math.pi / dt):
        raise ValueError(f"omega must stay below the Nyquist frequency {math.pi / dt:.4g} rad/s")
    P, X0 = operating_point(params, controller, F0, **overrides)
    lin = linear_loop(params, controller, F0, **overrides)
    fd_vs_analytic = math.nan
    if continuous:
        lam = np.linalg.eigvals(lin.A)
        sigma = float(np.min(-lam.real))
        H_full = lin.frequency_response(w)[:, 0]
        ov = {k: v for k, v in overrides.items() if k in ("beta_p", "beta_c", "D_p")}
        fd_vs_analytic = loop_max_rel_diff(lin, params, w=w,
                                           robust=overrides.get("drc_robust", "corrected"), **ov)
        source = SOURCE_CONTINUOUS
    else:
        M, _ = lin.sampled(dt)
        lam = np.log(np.linalg.eigvals(M).astype(complex)) / dt
        sigma = float(np.min(-lam.real))
        H_full = sampled_response(lin, w, dt)
        source = SOURCE_SAMPLED
    if not sigma > 0:
        raise ValueError(f"{controller}: the linearised loop is not stable (slowest decay rate "
                         f"{sigma:.3g} 1/s); no steady sinusoidal response to measure")
    t_tr = min(settle_factor / sigma, max_transient)
    period = 2 * math.pi / w
    nper = np.maximum(1, np.ceil(min_window / period))
    win = nper * period
    t_final = t_tr + win + 2 * dt
    ts, logs, S = run_logged(params, controller, P, X0, kind=REF_SINE,
                             rp=np.stack([np.full(w.size, F0), np.full(w.size, a), w], 1),
                             t_final=t_final, continuous=continuous, dt=dt, substeps=substeps)
    H = np.full(w.size, np.nan + 0j)
    inner = np.full(w.size, np.nan + 0j)
    rms = np.full(w.size, np.nan)
    for i in range(w.size):
        if S[i] != 0:
            continue
        t, L = ts[i], logs[i]
        sel = (t >= t_tr - 1e-12) & (t < t_tr + win[i] - 1e-9)
        (p, _, res), (pc, _, _), (pxc, _, _) = fit_sines(t[sel], L[sel], w[i])
        H[i] = p / a
        rms[i] = res / abs(p)
        inner[i] = pc / pxc
    il = ideal_loop(params, P[idx("K_e")], P[idx("B_e")])
    H_ideal = il.Fs_Fr.response(w[None, :])[0]
    wd = np.geomspace(w.min(), w.max(), DENSE_N_FREQUENCY)
    Hd_ideal = il.Fs_Fr.response(wd[None, :])[0]
    Hd_full = (lin.frequency_response(wd)[:, 0] if continuous
               else sampled_response(lin, wd, dt))
    mode = "continuous" if continuous else f"sampled dt={dt:g} s"
    return FrequencyResponse(controller, mode, F0, a, w, H, H_ideal, H_full, inner, rms, t_tr,
                             win, S, {k: float(v) for k, v in overrides.items()}, wd, Hd_ideal,
                             Hd_full, source, fd_vs_analytic, float(P[idx("K_e")]),
                             float(P[idx("B_e")]))
