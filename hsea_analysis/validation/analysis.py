"""The validation analysis: which comparisons run, in which control modes, and their summary."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..checks import Check
from ..params import Params
from ._common import _clean, _wrap_deg, linear_loop
from .claims import (
    _CLAIMS,
    _check_ess,
    _check_ess_c1_sampled,
    _check_ess_c2_sampled,
    _check_ess_printed,
    _check_freq,
    _check_prop1,
    _check_step,
)
from .ess import _grid_in_stroke, ess_sweep
from .frequency_response import empirical_frequency_response
from .step import step_comparison
from .study import (
    AMPLITUDE_LARGE_OF_F0,
    C1_SAMPLED_PERIOD_FACTORS,
    C2_ESS_MAX_SETTLE_S,
    C2_ESS_N_SLOW_K_E,
    C2_STEP_MAX_SETTLE_S,
    DRIVE_OF_F0,
    ESS_LAST_WINDOW_S,
    ESS_N_K_E,
    ESS_REL_TOL,
    F0_OF_F_MAX,
    FREQ_TOL_DB,
    FREQ_TOL_DEG,
    N_AMPLITUDE_FREQUENCIES,
    OPERATING_STROKE_FRACTION,
    PID_D_P_FACTOR_MAX,
    PID_D_P_FACTOR_MIN,
    PID_D_P_N,
    PROP1_TOL,
    SETTLE_TIME_CONSTANTS,
    STEP_TOL,
    STUDY_ESS_STROKE_FRACTION,
    STUDY_ESS_T_FINAL_S,
    X_E_OFFSET_OF_X_LIM1,
)

__all__ = ["ValidationAnalysis", "analyse", "best_pid_displacement"]


def best_pid_displacement(params: Params, controller: str = "C2", F0: float | None = None,
                          factors=None) -> tuple[float, float]:
    """Pump displacement [m^3/rad] at which the sampled PID loop decays fastest, and that rate.

    Scans ``factors * plant.D_p`` (default 25 log-spaced in 1e-3..1) with the sampled
    full-order linearisation (:meth:`~hsea_analysis.linear.LinearLoop.sampled`) and returns the displacement
    with the largest slowest-decay rate ``sigma`` [1/s] (negative: unstable everywhere).
    """
    F0 = F0_OF_F_MAX * params.reference.F_max if F0 is None else float(F0)
    fac = (np.geomspace(PID_D_P_FACTOR_MIN, PID_D_P_FACTOR_MAX, PID_D_P_N) if factors is None
           else np.asarray(factors, float))
    best = (math.nan, -math.inf)
    for f in fac:
        D = params.plant.D_p * f
        M, _ = linear_loop(params, controller, F0, D_p=D).sampled(params.run.dt)
        lam = np.log(np.linalg.eigvals(M).astype(complex)) / params.run.dt
        s = float(np.min(-lam.real))
        if s > best[1]:
            best = (float(D), s)
    return best


@dataclass(frozen=True)
class ValidationAnalysis:
    """Linear-against-nonlinear validation (issue 6, section 5).

    Attributes
    ----------
    ess : dict
        ``label -> EssSweep``; ``"C1 continuous"`` first (with the residual and sampling
        cases), then C2 sampled when it runs.
    steps : dict
        ``label -> StepComparison``.
    freq : dict
        ``label -> FrequencyResponse``; the first is the primary (C1, continuous).
    notes : list of str
        Why a mode was used (e.g. C1 diverges at 1 kHz, C2 unstable at the file's D_p).
    c1_sampled_rho : float
        Spectral radius of the 1 kHz sampled C1 linearisation (> 1: diverges).
    c2_paper_sigma : float
        Slowest decay rate of the 1 kHz C2 linearisation at the file's D_p [1/s].
    amplitude_dependence : dict
        C1 (continuous) driven at 80 % of F0 against the small-signal drive: magnitude and phase
        differences and the fit residual (harmonic distortion) per frequency.
    ess_F_r : float
        Final reference force of the e_ss sweeps [N]: ``reference.F_max``, or lower when the
        file's ``F_max`` would drive the piston out of the stroke (see ``notes``).
    F0 : float
        Operating point of the step and frequency comparisons [N]: ``F_max/2``, or lower so that
        the steady piston position stays within half the stroke (see ``notes``).
    """

    params: Params
    ess: dict
    steps: dict
    freq: dict
    notes: list
    c1_sampled_rho: float
    c2_paper_sigma: float
    amplitude_dependence: dict = field(default_factory=dict)
    ess_F_r: float | None = None
    F0: float | None = None

    @property
    def tolerances(self) -> dict:
        """The tolerances of the verdicts."""
        return {"e_ss_rel": ESS_REL_TOL, "step_over_step_size": STEP_TOL,
                "frequency_db": FREQ_TOL_DB, "frequency_deg": FREQ_TOL_DEG,
                "prop1_ratio": PROP1_TOL}

    def summary(self) -> dict:
        """``{"e_ss": [...], "step": {...}, "empirical_frequency_response": [...], ...}``."""
        ess_rows = []
        for run, sw in self.ess.items():
            for lab in sw.cases:
                ess_rows += [{"run": run, "controller": sw.controller, "mode": sw.mode, **r}
                             for r in sw.rows(lab)]
        fr_rows = []
        for lab, fr in self.freq.items():
            for r in fr.rows():
                fr_rows.append({"run": lab, "controller": fr.controller, "mode": fr.mode, **r})
        main = (self.ess["C1 continuous"].rows("wrong_estimate") if "C1 continuous" in self.ess
                else [])
        return _clean({
            "e_ss": [{k: r[k] for k in ("K_e", "K_e_hat", "e_ss_formula_N", "e_ss_sim_N",
                                        "rel_diff", "abs_diff_N")} for r in main],
            "e_ss_all_cases": ess_rows,
            "e_ss_cases": {run: {lab: {"description": c["description"], **sw.worst(lab)}
                                 for lab, c in sw.cases.items()}
                           for run, sw in self.ess.items()},
            "e_ss_signs": {run: sw.signs for run, sw in self.ess.items()},
            "e_ss_setup": {run: {"controller": sw.controller, "mode": sw.mode,
                                 "t_final_s": sw.t_final, "overrides": sw.overrides,
                                 "e_ss_sim_N": "mean |E| over the last second (simulate_batch)",
                                 "rel_diff": "(e_ss_sim - |e_ss_formula|)/|e_ss_formula|, where "
                                             f"|e_ss_formula| >= {sw.rel_floor:g} N"}
                           for run, sw in self.ess.items()},
            "step": {lab: s.summary() for lab, s in self.steps.items()},
            "empirical_frequency_response": fr_rows,
            "empirical_frequency_response_summary": {
                lab: {"controller": fr.controller, "mode": fr.mode, "F0_N": fr.F0,
                      "K_e": fr.K_e, "B_e": fr.B_e,
                      "amplitude_N": fr.amplitude, "t_transient_s": fr.t_transient,
                      "overrides": fr.overrides, "full_order_source": fr.full_order_source,
                      "finite_difference_vs_analytic_rel": fr.fd_vs_analytic_rel, **fr.worst()}
                for lab, fr in self.freq.items()},
            "tolerances": self.tolerances,
            "amplitude_dependence": self.amplitude_dependence,
            "c1_sampled_spectral_radius": self.c1_sampled_rho,
            "c2_paper_D_p_decay_rate_1_s": self.c2_paper_sigma,
            "e_ss_reference_force_N": self.ess_F_r,
            "operating_point_F0_N": self.F0,
            "notes": list(self.notes),
        })

    def checks(self) -> list[Check]:
        """Ledger verdicts (section ``validation``)."""
        if not all("C1 continuous" in d for d in (self.ess, self.steps, self.freq)):
            why = self.notes[-1] if self.notes else "the comparisons did not run"
            return [Check(id=i, equations=eqs, claim=claim, verdict="untestable",
                          evidence=f"Not run: {why}", consequence="No conclusion.",
                          section="validation") for i, (eqs, claim) in _CLAIMS.items()]
        return [_check_ess(self), _check_ess_c1_sampled(self), _check_ess_c2_sampled(self),
                _check_ess_printed(self), _check_prop1(self),
                _check_step(self), _check_freq(self)]


def _sampled_rho(params: Params, controller: str, F0: float, dt: float, **overrides) -> float:
    M, _ = linear_loop(params, controller, F0, **overrides).sampled(dt)
    return float(np.max(np.abs(np.linalg.eigvals(M))))


def _operating_force(params: Params,
                     frac: float = OPERATING_STROKE_FRACTION) -> tuple[float, str | None]:
    """``F_max/2``, clamped so the steady piston position (file's K_e) is within ``frac x_lim1``.

    Returns the force [N] and a note when it was clamped (``None`` otherwise).
    """
    F0 = F0_OF_F_MAX * params.reference.F_max
    env, pl = params.environment, params.plant
    compliance = 1.0 / env.K_e + 1.0 / pl.K_s          # x_cyl = x_e + F0 * compliance
    room = frac * pl.x_lim1 - abs(env.x_e)
    if room <= 0.0:
        raise ValueError(f"the environment position x_e = {env.x_e:g} m leaves no room inside "
                         f"{frac:g} of the stroke x_lim1 = {pl.x_lim1:g} m")
    F_cap = room / compliance
    if abs(F0) <= F_cap:
        return F0, None
    F0c = math.copysign(F_cap, F0)
    return F0c, (f"F_max/2 = {F0:g} N would put the steady piston at x_cyl = "
                 f"{env.x_e + F0 * compliance:.4g} m (stroke x_lim1 = {pl.x_lim1:g} m); the step "
                 f"and frequency comparisons use F0 = {F0c:.4g} N instead, where x_cyl = "
                 f"{frac:g} x_lim1.")


def _ess_params(params: Params, frac: float) -> tuple[Params, str | None]:
    """``params`` with ``reference.F_max`` halved until the e_ss sweeps' K_e grids fit the stroke.

    Both grids of :func:`ess_sweep` (frozen estimate at ``x_e``, and known K_e at the offset
    ``0.2 x_lim1``) must keep the predicted steady ``|x_c| < frac x_lim1``.  Returns the
    parameters and a note when ``F_max`` was lowered.
    """
    p = params
    xo = X_E_OFFSET_OF_X_LIM1 * params.plant.x_lim1
    for _ in range(40):
        try:
            _grid_in_stroke(p, p.adaptation.K_e_hat0, p.environment.x_e, 2, frac=frac)
            _grid_in_stroke(p.replace("environment", x_e=xo), None, xo, 2, frac=frac)
        except ValueError:
            p = p.replace("reference", F_max=0.5 * p.reference.F_max)
            continue
        if p is params:
            return p, None
        return p, (f"With F_max = {params.reference.F_max:g} N no K_e keeps the steady piston "
                   f"inside {frac:g} of the stroke (x_lim1 = {params.plant.x_lim1:g} m) with "
                   f"K_e_hat = {params.adaptation.K_e_hat0:g} N/m; the e_ss sweeps use "
                   f"F_r = {p.reference.F_max:.4g} N (F_max halved until they fit). (34) is "
                   "linear in F_r, so the comparison tests the same formula.")
    raise ValueError("no reference force keeps the e_ss sweeps inside the stroke")


def analyse(params: Params, *, n_K_e: int = ESS_N_K_E,
            t_final_ess: float = STUDY_ESS_T_FINAL_S, omega=None,
            with_c2: bool = True, K_e_extra=None) -> ValidationAnalysis:
    """Run the three comparisons (e_ss sweep, step, empirical frequency response).

    C1 with the paper's gains diverges under the 1 kHz zero-order hold (its fastest error mode
    ``k2/m_cyl`` times ``dt`` is far beyond the sampling), so C1 is compared under continuous
    control; the e_ss sweep is repeated sampled at 1 kHz (to show the divergence) and at the
    longest of ``dt/2, dt/5, dt/10, dt/20`` at which the sampled linearisation is stable (to show
    what sampling does to e_ss).  C2 is compared at 1 kHz; if its linearisation at the file's
    ``D_p`` is unstable (no steady sinusoid to measure), at the displacement where it decays
    fastest (:func:`best_pid_displacement`).  ``K_e_extra`` (default ``environment.K_e_rigid``)
    adds C1 frequency responses at other stiffnesses.
    """
    notes = []
    dt = params.run.dt
    try:
        F0, note = _operating_force(params)
        if note:
            notes.append(note)
        p_ess, note = _ess_params(params, STUDY_ESS_STROKE_FRACTION)
        if note:
            notes.append(note)
    except ValueError as exc:
        # no operating point inside the stroke: every comparison is untestable (checks() says why)
        notes.append(f"The comparisons were not run: {exc}.")
        return ValidationAnalysis(params, {}, {}, {}, notes, math.nan, math.nan)
    dF = DRIVE_OF_F0 * F0           # = F_max/100 at the default F0 = F_max/2
    rho1 = _sampled_rho(params, "C1", F0, dt)
    notes.append(f"C1 sampled at {dt:g} s (ZOH): spectral radius of the linearised loop "
                 f"{rho1:.4g} ({'diverges' if rho1 >= 1 else 'stable'}); C1 is compared under "
                 "continuous control.")
    extra = {f"wrong_estimate_sampled_dt={dt:g}": {"continuous": False}}
    c1_fast = None
    for f in C1_SAMPLED_PERIOD_FACTORS:
        if _sampled_rho(params, "C1", F0, dt * f) < 1.0:
            sub = max(1, round(params.run.substeps * f))
            c1_fast = (dt * f, sub)
            extra[f"wrong_estimate_sampled_dt={dt * f:g}"] = {"continuous": False, "dt": dt * f,
                                                               "substeps": sub}
            notes.append(f"C1 sampled at {dt * f:g} s is stable (linearised spectral radius "
                         f"{_sampled_rho(params, 'C1', F0, dt * f):.6g}); the e_ss sweep is "
                         "repeated there.")
            break
    ess = {"C1 continuous": ess_sweep(p_ess, "C1", continuous=True, n=n_K_e,
                                      t_final=t_final_ess,
                                      stroke_fraction=STUDY_ESS_STROKE_FRACTION,
                                      extra_modes=extra)}
    op = {"F0": F0}
    steps = {"C1 continuous": step_comparison(params, "C1", continuous=True, dF=dF, **op)}
    freq = {"C1 continuous": empirical_frequency_response(params, "C1", continuous=True,
                                                          omega=omega, amplitude=dF, **op)}
    if c1_fast is not None:
        lab = f"C1 sampled dt={c1_fast[0]:g}"
        steps[lab] = step_comparison(params, "C1", continuous=False, dt=c1_fast[0],
                                     substeps=c1_fast[1], dF=dF, **op)
        freq[lab] = empirical_frequency_response(params, "C1", continuous=False, omega=omega,
                                                 dt=c1_fast[0], substeps=c1_fast[1],
                                                 amplitude=dF, **op)
    # amplitude dependence: the same drive at 80 % of F0 (large signal) at a few frequencies
    base = freq["C1 continuous"]
    pick = np.unique(np.linspace(0, base.omega.size - 1, N_AMPLITUDE_FREQUENCIES).round()
                     .astype(int))
    big = empirical_frequency_response(params, "C1", continuous=True, omega=base.omega[pick],
                                       amplitude=AMPLITUDE_LARGE_OF_F0 * F0, **op)
    amp = {"amplitude_small_N": base.amplitude, "amplitude_large_N": big.amplitude,
           "omega_rad_s": big.omega.tolist(),
           "d_mag_db_large_vs_small": (20 * np.log10(np.abs(big.H_sim / base.H_sim[pick]))
                                       ).tolist(),
           "d_phase_deg_large_vs_small": _wrap_deg(np.degrees(np.angle(big.H_sim
                                                                       / base.H_sim[pick]))
                                                   ).tolist(),
           "fit_rms_rel_large": big.fit_rms.tolist()}
    Kx = (params.environment.K_e_rigid,) if K_e_extra is None else tuple(K_e_extra)
    for K in Kx:
        freq[f"C1 continuous K_e={K:.3g}"] = empirical_frequency_response(
            params, "C1", continuous=True, omega=omega, K_e=float(K), amplitude=dF, **op)
    try:
        M2, _ = linear_loop(params, "C2", F0).sampled(dt)
        sig2 = float(np.min(-(np.log(np.linalg.eigvals(M2).astype(complex)) / dt).real))
    except ValueError as exc:  # no C2 equilibrium (pid_position.ki = 0 with leakage)
        notes.append(f"C2 not compared: {exc}.")
        sig2 = math.nan
    if with_c2 and not math.isnan(sig2):
        ov = None
        if sig2 > 0:
            ov, s = {}, sig2
            notes.append(f"C2 at 1 kHz with the file's D_p: slowest decay {sig2:.3g} 1/s.")
        else:
            D, s = best_pid_displacement(params, "C2", F0)
            if s > 0:
                ov = {"D_p": D}
            notes.append(f"C2 at 1 kHz with the file's D_p = {params.plant.D_p:.3g} m^3/rad is "
                         f"linearly unstable (growth {-sig2:.3g} 1/s): no steady response. "
                         + (f"Compared at D_p = {D:.3g} m^3/rad, where the sampled loop decays "
                            f"fastest ({s:.3g} 1/s)." if s > 0 else
                            "No displacement in 1e-3..1 times D_p stabilises it; C2 skipped."))
        if ov is not None:
            lab = "C2 sampled" + (f" D_p={ov['D_p']:.3g}" if ov else "")
            t_settle = min(C2_STEP_MAX_SETTLE_S, SETTLE_TIME_CONSTANTS / s)
            steps[lab] = step_comparison(params, "C2", continuous=False, t_final=t_settle,
                                         dF=dF, **op, **ov)
            freq[lab] = empirical_frequency_response(params, "C2", continuous=False,
                                                     omega=omega, amplitude=dF, **op, **ov)
            ref = p_ess.reference
            # the slowest decay over the sweep's K_e range sets the run length
            Kg = _grid_in_stroke(p_ess, params.adaptation.K_e_hat0, params.environment.x_e,
                                 C2_ESS_N_SLOW_K_E, frac=STUDY_ESS_STROKE_FRACTION)
            s_min = s
            for K in Kg:
                M, _ = linear_loop(params, "C2", F0, K_e=float(K), **ov).sampled(dt)
                s_min = min(s_min, float(np.min(-(np.log(np.linalg.eigvals(M).astype(complex))
                                                  / dt).real)))
            if s_min > 0:
                ess[lab] = ess_sweep(p_ess, "C2", continuous=False, n=n_K_e,
                                     t_final=ref.t_start + ref.t_rise + min(C2_ESS_MAX_SETTLE_S,
                                                                   SETTLE_TIME_CONSTANTS / s_min)
                                     + ESS_LAST_WINDOW_S, residual_cases=True,
                                     stroke_fraction=STUDY_ESS_STROKE_FRACTION, **ov)
    return ValidationAnalysis(params, ess, steps, freq, notes, rho1, sig2, amp,
                              p_ess.reference.F_max, F0)
