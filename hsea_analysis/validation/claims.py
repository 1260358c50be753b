"""The validation's ledger verdicts: the check of each claim from a ValidationAnalysis.

Each ``_check_*(a)`` takes a :class:`hsea_analysis.validation.analysis.ValidationAnalysis`
(not imported here: ``analysis`` imports this module) and returns one :class:`Check`.
"""

from __future__ import annotations

import math

import numpy as np

from ..checks import Check, fmt
from .study import ESS_REL_TOL, FREQ_TOL_DB, FREQ_TOL_DEG, PROP1_TOL, RESONANCE_RISE_DB, STEP_TOL

__all__ = ["_CLAIMS", "_check_ess", "_check_ess_c1_sampled", "_check_ess_c2_sampled",
           "_check_ess_printed", "_check_freq", "_check_prop1",
           "_check_step"]


#: id -> (equations, claim) of the validation checks (used when they cannot run)
_CLAIMS = {
    "val-ess-eq34": ((28, 29, 34),
                     ("Theorem 1: the steady-state force error is e_ss = K_t/(K_t+K_es)(F_r - K_es "
                      "x_r +/- K_es x_e), zero when x_r follows (28).")),
    "val-ess-eq34-c1-sampled": ((28, 29, 34),
                                ("Theorem 1's e_ss (34), corrected, for C1 sampled at the paper's "
                                 "run.dt with a frozen wrong estimate.")),
    "val-ess-eq34-c2-sampled": ((28, 29, 34),
                                ("Theorem 1's e_ss (34), corrected, for C2 (PID inner loop) "
                                 "sampled at run.dt with a frozen wrong estimate.")),
    "val-ess-eq34-printed-xe": ((31, 34),
                                ("The printed (34): e_ss = K_t/(K_t+K_es)(F_r - K_es x_r - K_es "
                                 "x_e).")),
    "val-prop1-inner-loop": ((9, 13, 17),
                             "Proposition 1: the DRC inner loop is 'almost perfect', x_cyl ~ x_c."),
    "val-step-ideal-loop": ((26, 27, 31, 33),
                            ("Theorem 1's linear loop (x_cyl = x_c) describes the closed loop's "
                             "dynamics.")),
    "val-frequency-response": ((31, 32, 33),
                               ("Section 5 leaves the frequency characteristics to future work; "
                                "the linear F_s/F_r of Theorem 1's loop is the prediction to "
                                "test.")),
}


def _check_ess(a) -> Check:
    sw = a.ess["C1 continuous"]
    w = sw.worst("wrong_estimate")
    w0 = sw.worst("wrong_estimate_no_d1") if "wrong_estimate_no_d1" in sw.cases else w
    ex = sw.worst("exact")
    Fm = a.params.reference.F_max if a.ess_F_r is None else a.ess_F_r
    fail = (w["n_ok"] < w["n"]) or ex["n_ok"] < ex["n"]
    ok = (not fail and w["max_abs_rel_diff"] <= ESS_REL_TOL
          and w0["max_abs_rel_diff"] <= ESS_REL_TOL and ex["max_abs_diff_N"] <= ESS_REL_TOL * Fm)
    Kh = sw.cases["wrong_estimate"]["K_e_hat"][0]
    emax = float(np.max(np.abs(sw.cases["wrong_estimate"]["formula"])))
    return Check(
        id="val-ess-eq34", equations=(28, 29, 34),
        claim="Theorem 1: the steady-state force error is e_ss = K_t/(K_t+K_es)(F_r - K_es x_r "
              "+/- K_es x_e), zero when x_r follows (28).",
        verdict="confirmed" if ok else "not-reproduced",
        derived=r"e_{ss} = \frac{K_t}{K_t+K_{es}}\left(F_r - K_{es} x_r + K_{es} x_e\right)",
        evidence=(f"Nonlinear simulator ({sw.controller}, {sw.mode}, {sw.t_final:g} s runs) over "
                  f"{w['n']} K_e in [{sw.K_e[0]:.3g}, {sw.K_e[-1]:.3g}] N/m with K_e_hat frozen "
                  f"at {Kh:g} N/m (|e_ss| up to {emax:.3g} N): max relative difference "
                  f"{fmt(w['max_abs_rel_diff'])} with d1 on, {fmt(w0['max_abs_rel_diff'])} "
                  f"with d1 off; exact estimate: max |E_ss| {fmt(ex['max_abs_diff_N'])} N "
                  f"(formula 0). Tolerance {ESS_REL_TOL:g} relative (x F_max absolute in the "
                  "exact case). The sampled loops are val-ess-eq34-c1-sampled and "
                  "val-ess-eq34-c2-sampled."),
        consequence=("The corrected (34) predicts the simulator's steady state; the residual is "
                     "the disturbance d1 (it vanishes when d1 is off; the bulk-modulus mismatch "
                     "does not change it, since the DRC's alpha and phi scale together, and "
                     "sampling at a period where C1 is stable does not either)."
                     if ok else "The simulator's steady state departs from (34)."),
        section="validation",
        extra={"worst": {"paper": w, "no_d1": w0, "exact": ex}})


def _mode_text(lab: str, w: dict) -> str:
    return (f"{lab}: {w['n_ok']}/{w['n']} runs complete"
            + (f", max relative difference {fmt(w['max_abs_rel_diff'])}" if w["n_ok"] else ""))


def _ess_holds(w: dict) -> bool:
    return w["n_ok"] == w["n"] and w["max_abs_rel_diff"] <= ESS_REL_TOL


def _check_ess_c1_sampled(a) -> Check:
    """(34) against the C1 loop sampled at ``run.dt`` (one model: the paper's rate)."""
    sw = a.ess["C1 continuous"]
    dt = a.params.run.dt
    lab = f"wrong_estimate_sampled_dt={dt:g}"
    others = [k for k in sw.cases if k.startswith("wrong_estimate_sampled") and k != lab]
    if lab not in sw.cases:
        verdict, ev = "untestable", f"the sweep has no run sampled at {dt:g} s"
    else:
        w = sw.worst(lab)
        verdict = "confirmed" if _ess_holds(w) else "not-reproduced"
        ev = (f"C1 sampled at dt = {dt:g} s (ZOH), K_e_hat frozen, {w['n']} K_e: "
              + _mode_text(lab.replace("wrong_estimate_", ""), w)
              + f". Tolerance {ESS_REL_TOL:g} relative.")
    faster = "; ".join(_mode_text(k.replace("wrong_estimate_", ""), sw.worst(k))
                       for k in others)
    return Check(
        id="val-ess-eq34-c1-sampled", equations=(28, 29, 34),
        claim=_CLAIMS["val-ess-eq34-c1-sampled"][1],
        verdict=verdict,
        derived=r"e_{ss} = \frac{K_t}{K_t+K_{es}}\left(F_r - K_{es} x_r + K_{es} x_e\right)",
        evidence=ev,
        consequence=("The corrected (34) predicts the steady state of C1 at the paper's rate."
                     if verdict == "confirmed" else
                     "At the paper's rate the C1 runs do not reach the steady state (34) "
                     "describes" + (f" (at a shorter period, where the linearised loop is "
                                    f"stable: {faster})" if faster else "") + "."),
        section="validation")


def _check_ess_c2_sampled(a) -> Check:
    """(34) against the C2 loop sampled at ``run.dt`` (one model: C2 at its D_p)."""
    labs = [k for k in a.ess if k.startswith("C2")]
    if not labs:
        verdict, ev = "untestable", ("no C2 e_ss sweep: the linearised sampled C2 loop has no "
                                     "decaying mode at the validation's D_p")
    else:
        w = a.ess[labs[0]].worst("wrong_estimate")
        verdict = "confirmed" if _ess_holds(w) else "not-reproduced"
        ev = (f"{labs[0]}, K_e_hat frozen, {w['n']} K_e: " + _mode_text("wrong estimate", w)
              + f". Tolerance {ESS_REL_TOL:g} relative.")
    return Check(
        id="val-ess-eq34-c2-sampled", equations=(28, 29, 34),
        claim=_CLAIMS["val-ess-eq34-c2-sampled"][1],
        verdict=verdict, evidence=ev,
        consequence=("The corrected (34) predicts C2's steady state as well."
                     if verdict == "confirmed" else
                     "C2's steady state departs from (34): its PID inner loop is not the ideal "
                     "x_cyl = x_c that (34) assumes." if verdict == "not-reproduced" else
                     "No C2 verdict."),
        section="validation")


def _check_ess_printed(a) -> Check:
    c = a.ess["C1 continuous"].cases["x_e_offset"]
    ok_run = bool(np.all(c["status"] == 0))
    d_corr = float(np.max(np.abs(c["sim_abs"] - np.abs(c["formula"])))) if ok_run else math.nan
    d_pr = float(np.max(np.abs(c["sim_abs"] - np.abs(c["printed"])))) if ok_run else math.nan
    tol = ESS_REL_TOL * (a.params.reference.F_max if a.ess_F_r is None else a.ess_F_r)
    # how far apart the two forms are on this grid: if not beyond the tolerance, the simulator
    # cannot tell the signs apart
    sep = float(np.max(np.abs(np.abs(c["printed"]) - np.abs(c["formula"]))))
    if not ok_run or sep <= tol:
        verdict = "untestable"
    elif d_corr <= tol < d_pr:
        verdict = "erratum"
    elif d_pr <= tol:
        verdict = "confirmed"
    else:
        verdict = "not-reproduced"
    return Check(
        id="val-ess-eq34-printed-xe", equations=(31, 34),
        claim="The printed (34): e_ss = K_t/(K_t+K_es)(F_r - K_es x_r - K_es x_e).",
        verdict=verdict,
        printed=r"e_{ss} = \frac{K_t}{K_t+K_{es}}\left(F_r - K_{es} x_r - K_{es} x_e\right)",
        derived=r"e_{ss} = \frac{K_t}{K_t+K_{es}}\left(F_r - K_{es} x_r + K_{es} x_e\right)",
        evidence=(f"With the environment at x_e = {c['x_e']:g} m and K_e known, over "
                  f"{len(c['formula'])} K_e: the simulator's |E_ss| differs from the corrected "
                  f"form by at most {fmt(d_corr)} N and from the printed one by up to "
                  f"{fmt(d_pr)} N (tolerance {tol:g} N)."),
        consequence={
            "erratum": "The simulator follows the corrected sign: the printed sign of the x_e "
                       "term (from the sign of X_e in (31)) is wrong; with x_e = 0, as in the "
                       "paper's simulations, the two forms coincide.",
            "confirmed": "The simulator follows the printed sign of the x_e term.",
            "not-reproduced": "The simulator's steady state follows neither form of (34).",
            "untestable": (f"Not decided: the two forms differ by at most {fmt(sep)} N on this "
                           f"grid (tolerance {tol:g} N)" if ok_run else
                           "Not decided: some of the x_e-offset runs did not complete") + ".",
        }[verdict],
        section="validation")


def _check_prop1(a) -> Check:
    s = a.steps["C1 continuous"].metrics()
    fr = a.freq["C1 continuous"]
    ok_f = fr.status == 0
    inner_db = float(np.max(np.abs(20 * np.log10(np.abs(fr.inner[ok_f]))))) if ok_f.any() \
        else math.nan
    inner_deg = float(np.max(np.abs(np.degrees(np.angle(fr.inner[ok_f]))))) if ok_f.any() \
        else math.nan
    ok = s["prop1_ratio"] <= PROP1_TOL and inner_db <= FREQ_TOL_DB and inner_deg <= FREQ_TOL_DEG
    others = []
    sg = [x for x in a.ess["C1 continuous"].signs if math.isfinite(x["max_abs_x_c_m"])]
    if sg:
        rmax = max(x["max_abs_x_cyl_minus_x_c_m"] / x["max_abs_x_c_m"] for x in sg)
        F_r = a.params.reference.F_max if a.ess_F_r is None else a.ess_F_r
        others.append(f"the {F_r:g} N ramp (C1 continuous, "
                      f"{len(sg)} K_e): max |x_cyl - x_c| / max |x_c| = {fmt(rmax)}")
    for lab, st in a.steps.items():
        if lab != "C1 continuous":
            others.append(f"{lab}: step ratio {fmt(st.metrics()['prop1_ratio'])}")
    for lab, f in a.freq.items():
        if lab != "C1 continuous" and (f.status == 0).any():
            g = f.status == 0
            others.append(f"{lab}: |X_cyl/X_c| within "
                          f"{fmt(float(np.max(np.abs(20 * np.log10(np.abs(f.inner[g]))))))} dB, "
                          f"{fmt(float(np.max(np.abs(np.degrees(np.angle(f.inner[g]))))))} deg")
    return Check(
        id="val-prop1-inner-loop", equations=(9, 13, 17),
        claim="Proposition 1: the DRC inner loop is 'almost perfect', x_cyl ~ x_c.",
        verdict="confirmed" if ok else "not-reproduced",
        evidence=(f"C1 (continuous control), small step about F0 = {a.steps['C1 continuous'].F0:g}"
                  f" N: max |x_cyl - x_c| / max |x_c excursion| = {fmt(s['prop1_ratio'])}; "
                  f"sine drive {fr.omega[0]:g}-{fr.omega[-1]:g} rad/s: |X_cyl/X_c| within "
                  f"{fmt(inner_db)} dB and {fmt(inner_deg)} deg. Tolerances {PROP1_TOL:g}, "
                  f"{FREQ_TOL_DB:g} dB, {FREQ_TOL_DEG:g} deg. At 1 kHz ZOH the C1 "
                  f"linearisation has spectral radius {a.c1_sampled_rho:.4g}. "
                  + "; ".join(others)),
        consequence=(("Under continuous control the DRC makes x_cyl = x_c to the stated accuracy "
                      "over the band of the impedance loop; "
                      + (f"with the {a.params.run.dt:g} s zero-order hold of section 4.1 it "
                         f"diverges (spectral radius {a.c1_sampled_rho:.4g}), so the proposition "
                         "holds for the continuous law only."
                         if a.c1_sampled_rho >= 1.0 else
                         f"the {a.params.run.dt:g} s zero-order hold of section 4.1 keeps it "
                         f"stable (spectral radius {a.c1_sampled_rho:.4g})."))
                     if ok else "The inner loop does not make x_cyl ~ x_c."),
        section="validation")


def _check_step(a) -> Check:
    m = a.steps["C1 continuous"].metrics()
    ok = m["max_diff_ideal_over_step"] <= STEP_TOL
    more = "; ".join(f"{lab}: ideal {fmt(s.metrics()['max_diff_ideal_over_step'])}, "
                     f"full-order {fmt(s.metrics()['max_diff_full_order_over_step'])}"
                     for lab, s in a.steps.items() if lab != "C1 continuous")
    return Check(
        id="val-step-ideal-loop", equations=(26, 27, 31, 33),
        claim="Theorem 1's linear loop (x_cyl = x_c) describes the closed loop's dynamics.",
        verdict="confirmed" if ok else "not-reproduced",
        evidence=(f"Step of {a.steps['C1 continuous'].dF:g} N about "
                  f"{a.steps['C1 continuous'].F0:g} N, C1 continuous: max |F_s,sim - F_s,lin| / "
                  f"step = {fmt(m['max_diff_ideal_over_step'])} (ideal loop), "
                  f"{fmt(m['max_diff_full_order_over_step'])} (full-order linearisation); "
                  f"tolerance {STEP_TOL:g}. " + more),
        consequence=("The ideal loop's transfer functions (31)-(33) are a faithful small-signal "
                     "model of C1 under continuous control." if ok else
                     "The ideal loop misses the small-signal dynamics."),
        section="validation")


def _amp_text(a) -> str:
    d = a.amplitude_dependence
    if not d:
        return ""
    m = max(abs(x) for x in d["d_mag_db_large_vs_small"])
    ph = max(abs(x) for x in d["d_phase_deg_large_vs_small"])
    return (f"Driven at {d['amplitude_large_N']:g} N instead of {d['amplitude_small_N']:g} N the "
            f"response changes by {_at_most(m, 'dB')} and {_at_most(ph, 'deg')} (fit residual up "
            f"to {fmt(max(d['fit_rms_rel_large']))} of the amplitude). ")


#: below this, a change of the fitted response [dB or deg] is rounding, not a dependence; the
#: text says so instead of printing digits that move with the order of the operations
ROUNDOFF_FLOOR = 1e-9


def _at_most(v: float, unit: str) -> str:
    """``"at most 0.013 dB"``, or ``"less than 1e-09 dB (rounding)"`` below :data:`ROUNDOFF_FLOOR`."""
    if v < ROUNDOFF_FLOOR:
        return f"less than {ROUNDOFF_FLOOR:g} {unit} (rounding)"
    return f"at most {fmt(v)} {unit}"


def _check_freq(a) -> Check:
    fr = a.freq["C1 continuous"]
    w = fr.worst()
    ok = (w["n_ok"] == w["n"] and w["max_abs_d_mag_db"] <= FREQ_TOL_DB
          and w["max_abs_d_phase_deg"] <= FREQ_TOL_DEG)
    rows = fr.rows()
    pk = max(rows, key=lambda r: r["mag_db_sim"]) if rows else None
    lo = min(rows, key=lambda r: r["omega_rad_s"]) if rows else None
    # resonance: the measured |F_s/F_r| rises above its lowest-frequency value by more than
    # RESONANCE_RISE_DB
    rise = (pk["mag_db_sim"] - lo["mag_db_sim"]) if rows else math.nan
    resonant = bool(rows) and math.isfinite(rise) and rise > RESONANCE_RISE_DB
    more = []
    for lab, f in a.freq.items():
        if lab == "C1 continuous":
            continue
        ww = f.worst()
        more.append(f"{lab}: vs ideal {fmt(ww['max_abs_d_mag_db'])} dB / "
                    f"{fmt(ww['max_abs_d_phase_deg'])} deg, vs full-order ({f.mode}) "
                    f"{fmt(ww['max_abs_d_mag_db_full_order'])} dB / "
                    f"{fmt(ww['max_abs_d_phase_deg_full_order'])} deg")
    return Check(
        id="val-frequency-response", equations=(31, 32, 33),
        claim="Section 5 leaves the frequency characteristics to future work; the linear "
              "F_s/F_r of Theorem 1's loop is the prediction to test.",
        verdict="confirmed" if ok else "not-reproduced",
        evidence=(f"Empirical F_s/F_r of the nonlinear simulator (C1 continuous, {w['n']} sines "
                  f"of {fr.amplitude:g} N about {fr.F0:g} N, {fr.omega[0]:g}-{fr.omega[-1]:g} "
                  f"rad/s): max |difference| to the ideal loop {fmt(w['max_abs_d_mag_db'])} dB, "
                  f"{fmt(w['max_abs_d_phase_deg'])} deg; to the full-order linearisation "
                  f"{fmt(w['max_abs_d_mag_db_full_order'])} dB, "
                  f"{fmt(w['max_abs_d_phase_deg_full_order'])} deg. Resonance peak "
                  f"{fmt(pk['mag_db_sim'] if pk else None)} dB near "
                  f"{fmt(pk['omega_rad_s'] if pk else None)} rad/s. Tolerances "
                  f"{FREQ_TOL_DB:g} dB, {FREQ_TOL_DEG:g} deg. " + _amp_text(a) + "; ".join(more)),
        consequence=(("The linear Bode plot of the ideal loop is the measured frequency response "
                      "of C1 (continuous control) to within the tolerances; "
                      + (f"it has a resonance peak of F_s over F_r ({fmt(rise)} dB above the "
                         f"lowest frequency, near {fmt(pk['omega_rad_s'])} rad/s) that the "
                         "paper's time responses do not show." if resonant else
                         f"|F_s/F_r| has no resonance peak (at most {fmt(rise)} dB above its "
                         "lowest-frequency value)."))
                     if ok else "The linear Bode plot does not match the simulator."),
        section="validation")
