"""The simulation analysis of the report: scenario runs, sweeps and their summary."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..controllers import CONTROLLERS
from ..params import Params
from .claims import FORCE_ERRORS, simulation_checks
from .claims_figs import figure_checks
from .run import simulate, simulate_batch
from .study import (
    BETA_P_FACTORS,
    D_P_GRID,
    DT_FACTORS,
    DT_MAX_ERROR_FRACTION,
    DT_SWEEP_T_FINAL_MAX,
    K2_FACTORS,
    LINEAR_F_OP_FRACTION,
    MODES,
    REFERENCE_TRACE_POINTS,
    WORKS_SS_FRACTION,
)

__all__ = ["SimulationAnalysis", "analyse"]


def _ranges(grid, ok):
    """Maximal intervals ``[lo, hi]`` of ``grid`` where ``ok`` holds (grid values)."""
    out, start, prev = [], None, None
    for g, o in zip(grid, ok):
        if o and start is None:
            start = g
        if not o and start is not None:
            out.append([float(start), float(prev)])
            start = None
        prev = g
    if start is not None:
        out.append([float(start), float(grid[-1])])
    return out


@dataclass(frozen=True)
class SimulationAnalysis:
    """All simulated scenarios (Figs. 4-10), the parameter sweeps and their ledger verdicts.

    Attributes
    ----------
    runs : dict
        ``(mode, scenario, controller) -> SimulationResult`` for ``mode`` in :data:`MODES`,
        ``scenario`` in ``rigid, adaptive, variable`` and ``C1``-``C4``, with the parameter file's
        D_p; modes ``"sampled-Dp_alt"`` and ``"continuous-Dp_alt"`` at the displacement
        ``D_p_alt`` where most PID runs work (from the D_p sweep).
    sweeps : dict
        JSON-ready parameter sweeps (``D_p`` for C2-C4, ``k2``, plant ``beta_e`` and ``dt`` for
        C1) with the stable ranges.
    sign_runs : dict
        Printed-sign (+1) and corrected-sign (-1) PID runs.
    """

    params: Params
    runs: dict
    sweeps: dict
    sign_runs: dict
    D_p_alt: float
    reference_traces: dict = field(default_factory=dict)

    def scenario_rows(self) -> list:
        """One JSON row per run.

        A failed run has ``null`` tracking metrics and estimates (the values up to the failure
        would read as good tracking), ``t_failed_s`` and ``message``; what was measured up to
        the failure is kept under ``partial_metrics_until_failure``.
        """
        rows = []
        partial_keys = ("rms_force_error_N", "max_force_error_N", "x_p_min_m", "x_p_max_m",
                        "max_abs_w_p_rad_s", "K_e_hat_final", "B_e_hat_final",
                        "rms_contact_force_error_N", "max_contact_force_error_N")
        fe = FORCE_ERRORS["F_e"]
        for (mode, scen, ctrl), r in self.runs.items():
            m = r.metrics
            adaptive = scen in ("adaptive", "variable")
            ok = not r.failed
            row = {
                "name": scen, "mode": mode, "controller": ctrl,
                "D_p_m3_per_rad": r.options["P"]["D_p"],
                "rms_force_error_N": m["rms_force_error_N"] if ok else None,
                "max_force_error_N": m["max_force_error_N"] if ok else None,
                "steady_state_error_N": m["steady_state_error_N"] if ok else None,
                "settling_time_s": m["settling_time_s"] if ok else None,
                "x_p_min_m": m["x_p_min_m"], "x_p_max_m": m["x_p_max_m"],
                "max_abs_w_p_rad_s": m["max_abs_w_p_rad_s"],
                "K_e_hat_final": m["K_e_hat_final"] if (adaptive and ok) else None,
                "B_e_hat_final": m["B_e_hat_final"] if (adaptive and ok) else None,
                # the contact-force error F_r - F_e (issue 12), same definitions as E's
                **{fe[k]: (m[fe[k]] if ok else None) for k in ("rms", "max", "ss", "settle")},
                "failed": r.failed, "t_failed_s": None if ok else r.t_failed_s,
                "message": r.message,
            }
            if not ok:
                row["partial_metrics_until_failure"] = {k: m[k] for k in partial_keys}
            rows.append(row)
        return rows

    def summary(self) -> dict:
        """``{"scenarios": [...], "sweeps": {...}, "definitions": {...}}`` (JSON-ready; NaN -> None)."""
        def clean(v):
            if isinstance(v, float) and not math.isfinite(v):
                return None
            if isinstance(v, dict):
                return {k: clean(x) for k, x in v.items()}
            if isinstance(v, (list, tuple)):
                return [clean(x) for x in v]
            if isinstance(v, (np.floating, np.integer)):
                return clean(v.item())
            return v
        return clean({
            "scenarios": self.scenario_rows(),
            "sweeps": self.sweeps,
            "D_p_alt_m3_per_rad": self.D_p_alt,
            "force_error_reading": self.params.reading.force_error,
            "definitions": {
                "steady_state_error_N": "mean |E| = |F_r - F_s| over the last second of the run",
                "rms_force_error_N": "RMS of E over the samples of the whole run",
                "settling_time_s": "time after the end of the ramp (t_start + t_rise) from which "
                                   "|E| stays within 1 % of F_max; null if it never settles",
                "rms_contact_force_error_N": "RMS of the contact-force error F_r - F_e, "
                                             "F_e = K_e(t) (x_load - x_e) + B_e xdot_load, over "
                                             "the samples of the whole run",
                "max_contact_force_error_N": "max |F_r - F_e| over the samples of the whole run",
                "steady_state_contact_force_error_N": "mean |F_r - F_e| over the last second of "
                                                      "the run",
                "settling_time_contact_s": "as settling_time_s, for |F_r - F_e|",
                "force_error_reading": "reading.force_error: the definition (F_s: E = F_r - F_s, "
                                       "F_e: F_r - F_e) the simulation checks are judged on; "
                                       "each check's evidence also gives the other's verdict",
                "sampled": f"control law sampled every run.dt = {self.params.run.dt} s with a "
                           "zero-order hold, plant RK4 with run.substeps steps per period",
                "continuous": "control law evaluated at every RK4 stage",
                "failed": "the run hit an end-stop, went non-finite, diverged (|F_1| > F_div) "
                          "or its RK4 step is outside the stability region of the fastest plant "
                          "mode; its tracking metrics are then null",
                "t_failed_s": "time at which a failed run stopped (0 for an RK4-unstable step)",
                "partial_metrics_until_failure": "metrics of a failed run over the samples "
                                                 "before it stopped; not a tracking result",
            },
        })

    def checks(self) -> list:
        """Ledger verdicts computed from the metrics (section ``simulation``)."""
        return simulation_checks(self) + figure_checks(self)


def _sweep_status(params, controller, scenario, name, grid, **kw):
    b = simulate_batch(params, controller, scenario, values={name: grid}, **kw)
    ok = ((b.status == 0)
          & (b.metrics["mean_abs_E_last_s"] < WORKS_SS_FRACTION * params.reference.F_max))
    return {"grid": [float(g) for g in grid], "status": [int(s) for s in b.status],
            "steady_state_error_N": [float(v) for v in b.metrics["mean_abs_E_last_s"]],
            "steady_state_contact_force_error_N": [
                float(v) for v in b.metrics["mean_abs_E_contact_last_s"]],
            "ok": [bool(o) for o in ok], "ok_ranges": _ranges(grid, ok)}


def analyse(params: Params, *, t_final: float | None = None) -> SimulationAnalysis:
    """Run the paper's scenarios for C1-C4 (sampled and continuous) and the diagnostic sweeps.

    The sweeps answer why a run fails: the displacement ``D_p`` for the PID loops C2-C4 (their
    loop gain is proportional to ``D_p``), and ``k2``, the plant's ``beta_e`` and ``dt`` for the
    DRC C1 at the paper's gains.  A stable-range criterion is: the run completes and the mean
    ``|E|`` over the last second is below 5 % of ``F_max``.
    """
    runs = {}
    for mode in MODES:
        for scen in ("rigid", "adaptive", "variable"):
            for ctrl in CONTROLLERS:
                runs[(mode, scen, ctrl)] = simulate(params, ctrl, scen, on_failure="flag",
                                                    continuous=(mode == "continuous"),
                                                    t_final=t_final)
    sweeps = {}
    D_grid = D_P_GRID
    oks = []
    sses = []
    for ctrl in ("C2", "C3", "C4"):
        for scen in ("rigid", "adaptive"):
            sw = _sweep_status(params, ctrl, scen, "D_p", D_grid, t_final=t_final)
            sweeps[f"D_p/{ctrl}/{scen}"] = sw
            oks.append(sw["ok"])
            sses.append(np.where(sw["ok"], sw["steady_state_error_N"], np.inf))
    oks = np.array(oks)
    ok_all = oks.all(axis=0)
    # D_p_alt: where most PID runs work; ties -> smallest worst steady error among them
    n_ok = oks.sum(axis=0)
    worst = np.array([np.max(np.array(sses)[oks[:, j], j]) if n_ok[j] else np.inf
                      for j in range(len(D_grid))])
    cand = np.nonzero(n_ok == n_ok.max())[0]
    j_alt = int(cand[np.argmin(worst[cand])])
    D_alt = float(D_grid[j_alt])
    sweeps["D_p/all_pid"] = {"grid": [float(g) for g in D_grid], "ok": ok_all.tolist(),
                             "n_ok": n_ok.tolist(), "ok_ranges": _ranges(D_grid, ok_all),
                             "n_ok_at_alt": int(n_ok[j_alt])}
    for mode in MODES:
        for scen in ("rigid", "adaptive", "variable"):
            for ctrl in CONTROLLERS:
                runs[(f"{mode}-Dp_alt", scen, ctrl)] = simulate(
                    params, ctrl, scen, on_failure="flag", D_p=D_alt, t_final=t_final,
                    continuous=(mode == "continuous"))
    # grids relative to the parameter file's values (each includes the file's value, factor 1)
    k2_grid = params.drc.k2 * K2_FACTORS
    sweeps["k2/C1/rigid"] = _sweep_status(params, "C1", "rigid", "k2", k2_grid, t_final=t_final)
    bp_grid = params.controller.beta_e * BETA_P_FACTORS
    sweeps["beta_p/C1/rigid"] = _sweep_status(params, "C1", "rigid", "beta_p", bp_grid,
                                              t_final=t_final)
    dts = [float(f * params.run.dt) for f in DT_FACTORS]
    dt_ok = []
    for dt in dts:
        sub = max(1, int(round(params.run.substeps * dt / params.run.dt)))
        r = simulate(params, "C1", "rigid", dt=dt, substeps=sub, on_failure="flag",
                     t_final=min(DT_SWEEP_T_FINAL_MAX, t_final or params.run.t_final))
        dt_ok.append(not r.failed and r.metrics["max_force_error_N"]
                     < DT_MAX_ERROR_FRACTION * params.reference.F_max)
    sweeps["dt/C1/rigid"] = {"grid": dts, "ok": dt_ok, "ok_ranges": _ranges(dts, dt_ok)}
    # the same question answered by the linearised sampled-data loop (linearize)
    from ..linear import sampled_loop_eigenvalues

    K_r = params.environment.K_e_rigid
    F_lin = LINEAR_F_OP_FRACTION * params.reference.F_max

    def _rho(p, **kw):
        ev = sampled_loop_eigenvalues(p, "C1", K_e=K_r, F_op=F_lin, **kw)
        dom = ev[int(np.argmax(np.abs(ev)))]
        return float(np.abs(dom)), [float(dom.real), float(dom.imag)]

    lin = {"k2": [], "beta_p": [], "dt": []}
    for k2 in k2_grid:
        lin["k2"].append(_rho(params.replace("drc", k2=float(k2)))[0])
    for bp in bp_grid:
        lin["beta_p"].append(_rho(params, beta_p=float(bp))[0])
    for dt in dts:
        lin["dt"].append(_rho(params, dt=float(dt))[0])
    rho0, dom0 = _rho(params)
    sweeps["linear_sampled/C1/rigid"] = {
        "spectral_radius": lin, "grids": {"k2": [float(g) for g in k2_grid],
                                          "beta_p": [float(g) for g in bp_grid], "dt": dts},
        "paper_gains_spectral_radius": rho0, "paper_gains_dominant_eigenvalue": dom0,
        "stable_ranges": {"k2": _ranges(k2_grid, np.array(lin["k2"]) < 1),
                          "beta_p": _ranges(bp_grid, np.array(lin["beta_p"]) < 1),
                          "dt": _ranges(dts, np.array(lin["dt"]) < 1)},
        "operating_point": {"F_op_N": F_lin, "K_e_N_per_m": K_r}}
    import control as ct

    from ..linear import full_order_loop

    L = full_order_loop(params, "C1", K_e=K_r, F_op=F_lin)
    gm, pm, _, w_pc, w_gc, _ = ct.stability_margins(ct.ss(L.loop_A, L.loop_B, L.loop_C,
                                                          L.loop_D))
    sweeps["linear_sampled/C1/rigid"].update(
        continuous_loop_crossover_rad_s=float(w_gc), continuous_loop_phase_margin_deg=float(pm),
        continuous_loop_gain_margin=float(gm), nyquist_rad_s=math.pi / params.run.dt)
    sign_runs = {}
    for sign in (1.0, -1.0):
        p2 = params.replace("pid_position", sign=sign)
        sign_runs[("C4", sign)] = simulate(p2, "C4", "known", on_failure="flag", t_final=t_final)
        p3 = params.replace("pid_force", sign=sign)
        sign_runs[("C3", sign)] = simulate(p3, "C3", "known", on_failure="flag",
                                           t_final=t_final,
                                           D_p=D_alt)
    from ..model.reference import force_reference

    t_ref = np.linspace(0.0, t_final or params.run.t_final, REFERENCE_TRACE_POINTS)
    ref = {"t": t_ref, "F_r": force_reference(t_ref, params.reference, order=3)}
    return SimulationAnalysis(params=params, runs=runs, sweeps=sweeps, sign_runs=sign_runs,
                              D_p_alt=D_alt, reference_traces=ref)
