"""The LMI analysis of one parameter set: :func:`analyse` -> :class:`LMIAnalysis`."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..checks import Check, num
from ..params import Params
from .certificates import DecayRate, max_decay_rate, rate_certified_by, spectral_abscissa
from .claims import lmi_checks
from .prop1 import (
    Z_UNITS,
    UltimateBounds,
    _paper_rates,
    closed_loop_jacobian,
    compare_bound_with_trajectory,
    ultimate_bounds,
    z_dynamics_matrix,
)
from .prop2 import (
    AdaptationRates,
    Excitation,
    adaptation_rates,
    excitation,
    ideal_adaptation_trajectory,
)
from .theorem1 import (
    RobustInterval,
    ideal_loop_A,
    ideal_loop_energy,
    ideal_loop_matrices,
    robust_K_e_interval,
)

__all__ = ["LMIAnalysis", "analyse"]


#: the runs of the simulation stage this analysis reads, by key ``(mode, scenario, controller)``
#: of ``SimulationAnalysis.runs``: the continuous C1 loop (Propositions 1 and 2 are
#: continuous-time statements); for the ultimate bound a ``known`` run if the analysis holds
#: one, else the paper's ``rigid`` run
_POSITION_RUNS = (("continuous", "known", "C1"), ("continuous", "rigid", "C1"))
_ADAPTATION_RUNS = (("continuous", "adaptive", "C1"),)


def _pick_run(simulation, keys: tuple[tuple[str, str, str], ...]):
    """The first run of ``simulation.runs`` named in ``keys`` that did not fail, or None."""
    for key in keys:
        run = simulation.runs.get(key)
        if run is not None and not run.failed:
            return run
    return None


def _from_simulation(run, params: Params) -> dict:
    """Pull t, z1, phi and theta~ out of one simulated run.

    Parameters
    ----------
    run : hsea_analysis.simulate.SimulationResult
        ``z1 = x_cyl - x_c`` with ``x_c = x_e + F_r / K_es_hat + x_p`` (eqs. (27)-(29)),
        ``phi = (x_load - x_e, xdot_load)`` and ``theta~ = (K_e_hat - K_e, B_e_hat - B_e)``.
    params : Params
    """
    out = {}
    t = np.asarray(run.t, dtype=float)
    out["t"] = t
    env, pl = params.environment, params.plant
    x = np.asarray(run.x, dtype=float)
    xl, x_cyl, vl = x[:, 0], x[:, 1], x[:, 2]
    Kh, Bh = run.K_e_hat, run.B_e_hat
    Kh_a = np.asarray(Kh, dtype=float)
    Kes = Kh_a * pl.K_s / (Kh_a + pl.K_s)
    x_c = env.x_e + np.asarray(run.F_r) / Kes + np.asarray(run.x_p)
    z1 = np.asarray(x_cyl) - np.asarray(x_c)
    out["z1"] = np.asarray(z1, dtype=float)
    out["options"] = run.options if isinstance(run.options, dict) else {}
    out["phi"] = np.column_stack([np.asarray(xl) - env.x_e, np.asarray(vl)])
    K_true = np.asarray(run.K_e, dtype=float)
    out["theta_tilde"] = np.column_stack([np.asarray(Kh) - K_true, np.asarray(Bh) - env.B_e])
    out["K_e_hat"], out["B_e_hat"] = np.asarray(Kh), np.asarray(Bh)
    name = " ".join(str(v) for v in (run.controller, run.scenario) if v)
    out["source"] = f"simulation {name}".strip()
    return out


@dataclass(frozen=True)
class LMIAnalysis:
    """Lyapunov certificates for Proposition 1, Theorem 1 and Proposition 2.

    Build with :func:`analyse`; ``summary()`` is the ``lmi`` section of summary.json,
    ``checks()`` the ledger verdicts.  Arrays are kept for the figures.
    """

    paper_rate: float
    paper_rate_k2_over_m: float
    exact_rate: float
    decay: DecayRate
    identity_rate: float
    identity_rate_closed_form: float
    identity_rate_backstepping: float
    identity_rate_mm_kN: float
    decay_backstepping: DecayRate
    A_z: np.ndarray = field(repr=False)
    A_z_backstepping: np.ndarray = field(repr=False)
    full_order: dict = field(repr=False, default_factory=dict)
    bounds: UltimateBounds | None = None
    bound_vs_simulation: dict | None = None
    k1_sweep: dict = field(repr=False, default_factory=dict)
    robust_common: RobustInterval | None = None
    robust_affine: RobustInterval | None = None
    robust_full_common: RobustInterval | None = None
    robust_full_affine: RobustInterval | None = None
    energy_residual: float = float("nan")
    K_e_grid: np.ndarray = field(repr=False, default=None)
    abscissa_grid: np.ndarray = field(repr=False, default=None)
    K_e_marks: dict = field(default_factory=dict)
    excitation: Excitation | None = field(repr=False, default=None)
    rates: AdaptationRates | None = field(repr=False, default=None)
    adaptation_source: str = ""
    adaptation_traj: dict = field(repr=False, default_factory=dict)
    gains: dict = field(default_factory=dict)
    paper_forms: dict = field(default_factory=dict)
    K_range: tuple = ()

    # ------------------------------------------------------------------ summary
    def summary(self) -> dict:
        d = self.decay
        rc, ra = self.robust_common, self.robust_affine
        b = self.bounds
        ex = self.excitation
        out = {
            "prop1": {
                "certified_decay_rate": d.rate,
                "certified_decay_rate_upper": d.upper,
                "exact_decay_rate": self.exact_rate,
                "paper_decay_rate": self.paper_rate,
                "paper_decay_rate_reading_k2_over_m_cyl": self.paper_rate_k2_over_m,
                "identity_P_decay_rate": self.identity_rate,
                "identity_P_decay_rate_closed_form": self.identity_rate_closed_form,
                "identity_P_decay_rate_backstepping_law": self.identity_rate_backstepping,
                "identity_P_decay_rate_in_mm_mm_per_s_kN": self.identity_rate_mm_kN,
                "certified_decay_rate_backstepping_law": self.decay_backstepping.rate,
                "reverified": bool(d.certificate.reverified),
                "solver": d.certificate.solver,
                "solver_status": d.certificate.solver_status,
                "scaling": d.certificate.scaling.to_json(),
                "A_z": self.A_z.tolist(),
                "z_units": list(Z_UNITS),
                "exact_decay_rate_abs_k3s2": self.gains.get("exact_rate_abs_k3s2"),
                "full_order_spectral_abscissa": {k: v["abscissa"] for k, v in
                                                 self.full_order.items()},
                "full_order_eigenvalues": {k: v["eigenvalues"] for k, v in
                                           self.full_order.items()},
            },
        }
        if b is not None:
            out["prop1"]["ultimate_bound"] = {
                "sup_abs_d1_N_per_s": b.h, "k_s2_arc_per_s": b.k_s2_arc,
                "z1_bound_printed_k3s2_m": b.cascade_printed,
                "z1_bound_abs_k3s2_m": b.cascade_abs, "z1_bound_arc_m": b.cascade_arc,
                "z1_bound_lmi_ellipsoid_printed_m": num(b.lmi_printed),
                "z1_bound_lmi_ellipsoid_arc_m": num(b.lmi_arc),
                "z1_bound_paper_route_mixed_units": b.paper_route_arc,
                "printed_k3s2_satisfies_condition_ii": b.condition_ii_printed,
                "method": "cascade: exact peak-to-peak gain h/(k1 k2 (k3 + k_s2)) of the "
                          "triangular z-system (its impulse response is non-negative)",
                "vs_simulation": self.bound_vs_simulation,
            }
        if rc is not None and ra is not None:
            out["robust_K_e"] = {
                "interval": list(ra.interval) if ra.interval else None,
                "feasible": bool(ra.feasible),
                "reverified": bool(ra.certificate is not None and ra.certificate.reverified),
                "method": "piecewise parameter-dependent P(K_e) = P0 + K_e P1 (one per decade), "
                          "multi-convexity + vertex conditions, B_e at both ends",
                "tried": list(ra.tried_max),
                "B_e_range": list(ra.B_e_range),
                "K_range": list(self.K_range),
                "common_P_interval": list(rc.interval) if rc.interval else None,
                "common_P_feasible_on_tried": bool(rc.feasible),
                "common_P_first_infeasible": (list(rc.first_infeasible[0]) + [
                    rc.first_infeasible[1]]) if rc.first_infeasible else None,
                "common_P_reverified": bool(rc.certificate is not None
                                            and rc.certificate.reverified),
                "pointwise_stable_on_tried": bool(ra.pointwise_stable),
                "variable_stiffness_step_inside_common_interval": self.K_e_marks.get(
                    "step_inside_common"),
                "energy_lyapunov_residual": self.energy_residual,
                "full_order": _full_summary(self.robust_full_affine, self.robust_full_common),
                "scaling": ra.certificate.scaling.to_json() if ra.certificate else None,
            }
        if ex is not None:
            r = self.rates
            K = self.adaptation_traj.get("K_e_hat")
            B = self.adaptation_traj.get("B_e_hat")
            out["adaptation"] = {
                "source": self.adaptation_source,
                "excitation_levels": ex.levels(),
                "rates": r.summary() if r is not None else None,
                "gain_weighted_lam_min_last_per_s": float(r.predicted_min[-1]) if r else None,
                "gain_weighted_lam_max_last_per_s": float(r.predicted_max[-1]) if r else None,
                "K_e_hat_final": float(K[-1]) if K is not None else None,
                "B_e_hat_final": float(B[-1]) if B is not None else None,
            }
        return out

    # ------------------------------------------------------------------ checks
    def checks(self) -> list[Check]:
        """The ledger verdicts, see :func:`hsea_analysis.lmi.claims.lmi_checks`."""
        return lmi_checks(self)


def _full_summary(fa, fc):
    if fa is None or fc is None:
        return None
    return {"loop": "C1 corrected DRC + impedance filter + 5-state plant, controller bulk "
                    "modulus != plant's, linearised at rest (7 states)",
            "interval": list(fa.interval) if fa.interval else None,
            "feasible": bool(fa.feasible),
            "reverified": bool(fa.certificate is not None and fa.certificate.reverified),
            "common_P_interval": list(fc.interval) if fc.interval else None,
            "pointwise_stable_on_tried": bool(fa.pointwise_stable)}


def analyse(params: Params, simulation=None, *, k1_values: Sequence[float] | None = None,
            K_range: tuple[float, float] | None = None, window: float = 1.0,
            theorem1: bool = True) -> LMIAnalysis:
    """Run every certificate of this module for ``params``.

    Parameters
    ----------
    params : Params
    simulation : hsea_analysis.simulate.SimulationAnalysis, optional
        The simulation stage's result (the report passes it as this keyword).  Its run
        ``runs[("continuous", "known" or "rigid", "C1")]`` is compared with the ultimate
        bound (a known-environment run is preferred because with adaptation the x_c
        derivatives the DRC uses ignore K_e_hat'), and ``runs[("continuous", "adaptive",
        "C1")]`` gives the excitation; a failed or missing run is left out.  Without an
        adaptive run the excitation uses :func:`ideal_adaptation_trajectory`.
    k1_values : sequence of float, optional
        k1 values (1/s) for the decay-rate sweep figure.
    K_range : (float, float), optional
        K_e range to certify, N/m.  Default: ``[1e2, 1e9]`` widened to cover the
        file's K_e, K_e_final and K_e_rigid by a factor 10 either side.  A given
        range is widened only as far as ``[K_e/10, 10 K_e]`` (the expansion centre).
    window : float
        Excitation window, s.
    theorem1 : bool
        False leaves out the four robust K_e certificates of Theorem 1 (``robust_*`` are
        None, so the summary has no ``robust_K_e`` section and the checks no
        ``thm1-robust-stability``), for a caller that needs Propositions 1 and 2 only.
    """
    g, pl, env = params.drc, params.plant, params.environment
    K_range = _K_range_for(params, K_range)
    forms = _paper_rates(params)
    A = z_dynamics_matrix(params)
    Ab = z_dynamics_matrix(params, "backstepping")
    dec = max_decay_rate(A)
    dec_b = max_decay_rate(Ab)
    id_rate = rate_certified_by(0.5 * np.eye(3), A)
    id_cf = float(-np.max(np.linalg.eigvalsh(0.5 * (A + A.T))))
    id_b = rate_certified_by(0.5 * np.eye(3), Ab)
    # the paper's V3 adds m^2, (m/s)^2 and N^2: in mm, mm/s and kN the same P = I/2 gives
    T = np.diag([1e3, 1e3, 1e-3])
    id_mm_kN = rate_certified_by(0.5 * np.eye(3), T @ A @ np.linalg.inv(T))
    full = {}
    for law in ("corrected", "backstepping", "printed"):
        for matched in (True, False):
            J = closed_loop_jacobian(params, law, matched=matched)
            ev = np.linalg.eigvals(J)
            full[f"{law}_{'matched' if matched else 'beta_mismatch'}"] = {
                "abscissa": float(np.max(ev.real)),
                "eigenvalues": [[float(e.real), float(e.imag)] for e in ev]}
    bounds = ultimate_bounds(params)
    if simulation is None:
        sim_pos = sim_ad = None
    else:
        sim_pos = _pick_run(simulation, _POSITION_RUNS)
        sim_ad = _pick_run(simulation, _ADAPTATION_RUNS)
    sim = _from_simulation(sim_pos, params) if sim_pos is not None else {}
    sim_a = _from_simulation(sim_ad, params) if sim_ad is not None else {}
    bvs = None
    if sim.get("z1") is not None:
        P = sim["options"].get("P", {}) if sim.get("options") else {}
        printed = P.get("drc_robust", 1.0) == 1.0
        bound = bounds.cascade_printed if printed else bounds.cascade_abs
        bvs = compare_bound_with_trajectory(sim["t"], sim["z1"], bound)
        bvs.update({"robust_term": "printed k3s2" if printed else "|k3s2|",
                    "continuous": sim["options"].get("continuous"),
                    "beta_matched": (P.get("beta_c") == P.get("beta_p")) if P else None})
    k1s = (np.geomspace(10.0, 3000.0, 10) if k1_values is None
           else np.asarray(k1_values, dtype=float))
    lam_lmi, lam_id, lam_ex = [], [], []
    for k1 in k1s:
        Ak = z_dynamics_matrix(params, k1=k1)
        lam_lmi.append(max_decay_rate(Ak, rtol=1e-3).rate)
        lam_id.append(rate_certified_by(0.5 * np.eye(3), Ak))
        lam_ex.append(-spectral_abscissa(Ak))
    sweep = {"k1": k1s, "lmi": np.array(lam_lmi), "identity": np.array(lam_id),
             "exact": np.array(lam_ex),
             "paper": np.array([_paper_rates(params, k1=k)["lambda"] for k in k1s])}
    rc = ra = rfc = rfa = None
    if theorem1:
        rc = robust_K_e_interval(params, "common", K_range=K_range)
        ra = robust_K_e_interval(params, "affine", K_range=K_range)
        rfc = robust_K_e_interval(params, "common", K_range=K_range, loop="full")
        rfa = robust_K_e_interval(params, "affine", K_range=K_range, loop="full")
    Pe = ideal_loop_energy(params, env.K_e)
    Ai = ideal_loop_A(params, env.K_e, env.B_e)
    Lres = Ai.T @ Pe + Pe @ Ai + np.diag([0, params.impedance.B_t, 0, env.B_e])
    e_res = float(np.max(np.abs(Lres)) / np.max(np.abs(Ai.T @ Pe)))
    A0, AK, AB, _ = ideal_loop_matrices(params)
    Kg = np.geomspace(K_range[0], K_range[1], 200)
    absc = np.array([spectral_abscissa(A0 + k * AK + env.B_e * AB) for k in Kg])
    marks = {"K_e": env.K_e, "K_e_final": env.K_e_final, "K_e_rigid": env.K_e_rigid}
    if rc is not None:
        marks["step_inside_common"] = bool(rc.interval is not None
                                           and rc.interval[0] <= min(env.K_e, env.K_e_final)
                                           and max(env.K_e, env.K_e_final) <= rc.interval[1])
    if "phi" in sim_a:
        traj = sim_a
    else:
        traj = ideal_adaptation_trajectory(params)
    ex = excitation(traj["t"], traj["phi"], window)
    rates = adaptation_rates(traj["t"], traj["phi"], traj["theta_tilde"],
                             [params.adaptation.gain_K, params.adaptation.gain_B], window)
    gains = {"k1": g.k1, "k2": g.k2, "k3": g.k3, "k3s2": g.k3s2, "eps3": g.eps3,
             "m_cyl": pl.m_cyl,
             "adaptation_gain": [params.adaptation.gain_K, params.adaptation.gain_B],
             "exact_rate_abs_k3s2": -spectral_abscissa(z_dynamics_matrix(params,
                                                                         k3s2=abs(g.k3s2)))}
    return LMIAnalysis(
        paper_rate=forms["lambda"], paper_rate_k2_over_m=min(g.k1, g.k2 / pl.m_cyl, g.k3),
        exact_rate=-spectral_abscissa(A), decay=dec, identity_rate=id_rate,
        identity_rate_closed_form=id_cf, identity_rate_backstepping=id_b,
        identity_rate_mm_kN=id_mm_kN,
        decay_backstepping=dec_b, A_z=A, A_z_backstepping=Ab, full_order=full, bounds=bounds,
        bound_vs_simulation=bvs, k1_sweep=sweep, robust_common=rc, robust_affine=ra,
        robust_full_common=rfc, robust_full_affine=rfa,
        energy_residual=e_res, K_e_grid=Kg, abscissa_grid=absc, K_e_marks=marks,
        excitation=ex, rates=rates, adaptation_source=traj.get("source", "simulation"),
        adaptation_traj=traj, gains=gains, paper_forms=forms, K_range=tuple(K_range))


def _K_range_for(params: Params, K_range) -> tuple[float, float]:
    """K_e range for the robust certificates, N/m (see :func:`analyse`)."""
    env = params.environment
    if K_range is None:
        Ks = [env.K_e, env.K_e_final, env.K_e_rigid]
        return (min(1e2, min(Ks) / 10.0), max(1e9, max(Ks) * 10.0))
    lo, hi = (float(K_range[0]), float(K_range[1]))
    if not (0 < lo < hi):
        raise ValueError(f"K_range must be (lo, hi) with 0 < lo < hi N/m; got {K_range!r}")
    return (min(lo, env.K_e / 10.0), max(hi, env.K_e * 10.0))
