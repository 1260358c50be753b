"""The frequency analysis's verdicts on the paper's claims: the _check_* functions and their prose.

Each ``_check_*`` takes the analysis (``a``, a :class:`~hsea_analysis.frequency.FrequencyAnalysis`),
the full-order study (``s``, a :class:`~hsea_analysis.frequency.FullOrderStudy`) or the robustness
study (``rb``, a :class:`~hsea_analysis.frequency.RobustnessStudy`) and returns a
:class:`~hsea_analysis.checks.Check`.
"""

from __future__ import annotations

import math

import numpy as np

from ..checks import Check, fmt, fmt_list, yes_no
from .ideal import _static_force_error
from .passivity import _colgate_hogan_text
from .study import (
    ESS_TOL,
    ESS_X_E_FRACTION,
    FILE_VALUE_RTOL,
    FILTER_COMPARISON_EVERY,
    GM_LIMIT_DB,
    PM_LIMIT_DEG,
)
from .sweeps import _extremes, _margin_extremes

__all__ = [
]


def _latex(name: str) -> str:
    """A derived formula of :mod:`.derived` (imported here: it loads sympy, which the
    numeric criteria of these checks do not need)."""
    from . import derived

    return getattr(derived, name)()


def _check_prop1(a, s) -> Check:
    c1 = [r for r in s.rows if r["controller"] == "C1"]
    c2 = [r for r in s.rows if r["controller"] == "C2"]
    c1s = [r for r in s.sampled_rows if r["controller"] == "C1"]
    c1_ok = all(r["stable"] for r in c1)
    c2_ok = all(r["stable"] for r in c2)
    c1s_ok = all(r["stable"] for r in c1s)
    surv = [r["phase_margin_survival"] for r in c2 if r.get("phase_margin_survival") is not None]
    worst_c1 = max(c1, key=lambda r: r["max_real_pole"]) if c1 else None
    wc1 = min((r["crossover_rad_s"] for r in c1 if r["crossover_rad_s"]), default=None)
    match = max((r["ideal_pole_match_rel"] for r in c1), default=None)
    dev = max((r["Fs_Fr_max_rel_dev_from_ideal"] for r in c1
               if r.get("Fs_Fr_max_rel_dev_from_ideal") is not None), default=None)
    ok = c1_ok and c1s_ok
    return Check(
        id="freq-prop1-inner-loop", equations=(9, 13, 16, 17),
        claim="Proposition 1: the inner position loop is 'almost perfect', x_cyl ~ x_c, so the "
              "outer loop behaves as the ideal one.",
        verdict="confirmed" if ok else "gap",
        evidence=(f"C1 linearised about {len(c1)} points (K_e 1e3-1e7 N/m, several F_op, x_cyl): "
                  f"continuous stable at all = {yes_no(c1_ok)} (largest real pole "
                  f"{fmt(worst_c1 and worst_c1['max_real_pole'], '.4g', '1/s', nonfinite=None)}; it keeps the "
                  f"ideal loop's four poles to {fmt(match, '.4g', nonfinite=None)} relative and its F_s/F_r "
                  f"to {fmt(dev, '.4g', nonfinite=None)} up to twice the crossover); at dt = {s.dt:g} s "
                  f"stable at all = {yes_no(c1s_ok)} (largest |z| "
                  f"{fmt(max((r['max_abs_z_pole'] for r in c1s), default=None), '.4g', nonfinite=None)}); w_p-loop "
                  f"crossover {fmt(wc1, '.4g', 'rad/s', nonfinite=None)} "
                  f"vs Nyquist {math.pi / s.dt:.4g} rad/s. C2: stable at all = {yes_no(c2_ok)}; outer-loop "
                  f"phase margin kept from the ideal loop: "
                  f"{fmt(min(surv) if surv else None, '.4g', nonfinite=None)} to {fmt(max(surv) if surv else None, '.4g', nonfinite=None)} "
                  f"(ratio full/ideal)."),
        consequence=("The DRC inner loop reproduces the ideal outer loop in continuous time, but "
                     "its crossover lies above the 1 kHz Nyquist frequency: sampled at the "
                     "paper's 1 ms the linearised C1 loop is unstable, so Proposition 1 holds "
                     "only for (near-)continuous control." if c1_ok and not c1s_ok else
                     "Proposition 1 is borne out by the full-order loop." if ok else
                     "The full-order C1 loop is unstable: Proposition 1 fails."),
        section="frequency")


def _check_c2_stability(s) -> Check:
    c2 = [r for r in s.rows if r["controller"] == "C2"]
    n_unst = sum(1 for r in c2 if not r["stable"])
    worst = max(c2, key=lambda r: r["max_real_pole"]) if c2 else None
    return Check(
        id="freq-c2-full-order", equations=(37,),
        claim="Section 4.2: C2 (PID inner loop with the impedance model) tracks the force, only "
              "with a larger error and slower convergence than C1.",
        verdict="confirmed" if n_unst == 0 else "not-reproduced",
        evidence=(f"{n_unst} of {len(c2)} C2 linearisations unstable; largest real pole "
                  f"{fmt(worst and worst['max_real_pole'], '.4g', '1/s', nonfinite=None)} at K_e = "
                  f"{fmt(worst and worst['K_e'], '.4g', nonfinite=None)} N/m, F_op = {fmt(worst and worst['F_op'], '.4g', nonfinite=None)} N "
                  f"(pump displacement D_p is assumed, see paper.toml; the PID gain acts "
                  f"through D_p, see the robustness sweep)."),
        consequence=("With the assumed D_p the PID inner loop is too slow for the impedance "
                     "loop around it: the linearised C2 loop has a slowly growing oscillation, "
                     "visible in a long simulation." if n_unst else
                     "C2 is stable at every operating point examined."),
        section="frequency")


def _check_fo_passivity(s, ctrl: str) -> Check:
    """Port passivity of the full-order (continuous) loop of ``ctrl`` (C1 or C2)."""
    p = next((q for q in s.passivity if q.label == f"full order {ctrl}"), None)
    name = {"C1": "the DRC (9)-(13)", "C2": "the position PID (37) with the impedance model"}[ctrl]
    if p is None:
        verdict, ev = "untestable", "the operating point could not be linearised."
        cons = "No full-order passivity verdict: the linearisation failed."
    else:
        verdict = "confirmed" if p.verdict == "passive" else "gap"
        ev = (f"port admittance Y = V_load/F_env of the linearised continuous loop (environment "
              f"removed; K_e = {s.passivity_point.get('K_e', float('nan')):g} N/m sets the "
              f"operating point, F_op = {s.passivity_point.get('F_op', float('nan')):g} N): "
              f"stable: {'yes' if p.stable else 'no'}; min Re Y/max|Y| = {p.min_re:.3g}; "
              f"bands with Re Y < 0: {_bands(p.bands)}; passive by control.ispassive: "
              f"{'yes' if p.ispassive else 'no'}.")
        cons = (f"With {name} the full-order actuator port is " +
                ("positive real: coupled stability with every passive environment holds beyond "
                 "the ideal loop." if p.verdict == "passive" else
                 ("not positive real" + (f" (Re Y < 0 on {len(p.bands)} band(s))" if p.bands
                                         else "") + ("" if p.stable else
                                                     " and the uncoupled port is unstable") +
                  ": the ideal loop's passivity does not carry over; coupled stability must be "
                  "checked environment by environment.")))
    return Check(
        id=f"freq-port-passivity-{ctrl.lower()}", equations=(13, 26, 27, 30) if ctrl == "C1"
        else (26, 27, 37),
        claim=f"The controller interacts safely with an unknown environment (title, Remark 3), "
              f"read for the full-order continuous loop of {ctrl} ({name}).",
        verdict=verdict, evidence=ev, consequence=cons, section="frequency")


def _check_c1_sampled(s) -> Check:
    c1s = [r for r in s.sampled_rows if r["controller"] == "C1"]
    ok = all(r["stable"] for r in c1s)
    zmax = max((r["max_abs_z_pole"] for r in c1s), default=None)
    return Check(
        id="freq-c1-sampled-1khz", equations=(13, 36),
        claim="Section 4.1: the controllers run at the fundamental sample time 0.001 s.",
        verdict="confirmed" if ok else "not-reproduced",
        evidence=(f"C1 sampled at {s.dt:g} s (ZOH on w_p, Euler filter): stable at "
                  f"{sum(r['stable'] for r in c1s)} of {len(c1s)} points; largest |z| = "
                  f"{fmt(zmax, '.4g', nonfinite=None)}."),
        consequence=("The DRC with the gains (36) cannot run at 1 kHz with a zero-order hold; "
                     "the paper's Simulink model must have evaluated it (nearly) continuously."
                     if not ok else "C1 runs stably at 1 kHz."),
        section="frequency")


def _check_pump_displacement(rb, dp: dict) -> Check:
    """The verdict on C2 and the pump displacement ``D_p`` of a :class:`RobustnessStudy`."""
    vals = dp["values"]
    st = dp["stable"]["C2 w_p"]
    st_d = dp["stable"].get("C2 w_p 1 kHz", [None] * len(vals))
    D0 = rb.point.get("D_p", float("nan"))
    known = [(v, s) for v, s in zip(vals, st) if s is not None]
    ok_v = [v for v, s in known if s]
    ok_d = [v for v, s in zip(vals, st_d) if s]
    n_excl = len(vals) - len(known)
    i0 = int(np.argmin([abs(math.log(v / D0)) for v in vals])) if vals and D0 > 0 else -1
    at_file = st[i0] if i0 >= 0 and abs(vals[i0] - D0) <= FILE_VALUE_RTOL * D0 else None
    # contiguous runs of stable sweep points (computable points only)
    runs, cur = [], []
    for v, s_ in known:
        if s_:
            cur.append(v)
        elif cur:
            runs.append(cur)
            cur = []
    if cur:
        runs.append(cur)
    rng = (" and ".join(f"[{r[0]:.3g}, {r[-1]:.3g}]" for r in runs) if runs else "empty")
    if at_file is None:
        verdict = "untestable"
        cons = ("The C2 loop could not be linearised at the file's D_p, so the sweep gives "
                "no verdict on it.")
    else:
        verdict = "confirmed" if at_file else "not-reproduced"
        cons = ("Whether C2 works as the paper shows depends on the unstated D_p; with the "
                "file's value " + ("the linearised C2 loop is stable." if at_file else
                                   "it is not (see freq-c2-full-order).") +
                (f" C2 is stable for D_p in {rng} m^3/rad of the sweep." if ok_v else
                 " C2 is unstable at every D_p swept."))
    return Check(
        id="freq-robust-pump-displacement", equations=(2, 3, 37),
        claim="Section 4.1.1: the PID gains of C2 were tuned for the best tracking "
              "(the pump displacement D_p they act through is not given): with the file's "
              "D_p the tuned C2 loop is stable.",
        verdict=verdict,
        evidence=(f"D_p swept over {min(vals):.3g}-{max(vals):.3g} m^3/rad (file value "
                  f"{D0:.3g}, stable there: {yes_no(at_file)}): C2 stable (continuous) at "
                  f"{len(ok_v)} of {len(known)} computable points, stable runs of the sweep "
                  f"{rng}, D_p = {fmt_list(ok_v, '.3g')}; at 1 kHz at "
                  f"{fmt_list(ok_d, '.3g')}; {n_excl} point(s) excluded "
                  f"(no equilibrium could be computed); C1 divides D_p out (its margins do "
                  f"not change)."),
        consequence=cons,
        section="frequency")

def _check_beta(rb) -> list[Check]:
    """The verdict on the bulk-modulus mismatch of a :class:`RobustnessStudy`."""
    sw = rb.sweeps.get("beta_ratio")
    if sw is None:
        return []
    ideal_pm = [v for v in sw["phase_margin_deg"]["ideal"] if v is not None]
    c1_all = sw["stable"].get("C1 w_p", [])
    c1 = [s for s in c1_all if s is not None]
    c1d = [s for s in sw["stable"].get("C1 w_p 1 kHz", []) if s is not None]
    n_excl = len(c1_all) - len(c1)
    spread = (max(ideal_pm) - min(ideal_pm)) if ideal_pm else None
    ok = bool(c1) and all(c1)
    if not c1:
        verdict = "untestable"
        cons = "No operating point of the sweep could be linearised: no verdict."
    else:
        verdict = "confirmed" if ok else "gap"
        cons = (("In continuous time the mismatch is absorbed by the DRC at every ratio "
                 "swept" if ok else
                 f"The DRC is unstable at {len(c1) - sum(c1)} of {len(c1)} bulk-modulus "
                 "ratios swept: the mismatch is not absorbed") +
                ("; it does not change the ideal loop at all, which Proposition 1 takes as "
                 "the model." if spread is not None and spread <= 1e-9 * max(
                     1.0, max(abs(v) for v in ideal_pm)) else
                 f"; the ideal loop's phase margin moves by {fmt(spread, '.4g', 'deg', nonfinite=None)}."))
    return [Check(
        id="freq-robust-bulk-modulus", equations=(3, 4, 5, 13),
        claim="Section 4.1.2 / Remark 1: the controller's bulk modulus (7e8 Pa) differs from "
              "the plant's, and the DRC is robust to it.",
        verdict=verdict,
        evidence=(f"plant/controller bulk-modulus ratio {min(sw['values']):.3g}-"
                  f"{max(sw['values']):.3g}: continuous C1 stable at "
                  f"{sum(c1)} of {len(c1)} computable points ({n_excl} excluded: no "
                  f"equilibrium could be computed); C1 at 1 kHz stable at "
                  f"{sum(c1d)} of {len(c1d)}; ideal-loop phase margin "
                  f"varies by {fmt(spread, '.4g', 'deg', nonfinite=None)} (the bulk moduli do not appear in it)."),
        consequence=cons,
        section="frequency")]


def _check_stability(a) -> Check:
    rows = a.ideal.rows
    ex = _extremes(rows)
    agree = all(r["stable"] == r["routh_stable"] for r in rows)
    ok = ex["all_stable"] and agree
    mrp = ex["max_real_pole"]
    return Check(
        id="freq-thm1-ideal-stability", equations=(26, 27, 31, 33),
        claim="Theorem 1: with x_c = x_r + x_p and the impedance filter (26), the force error "
              "converges for any environment (implicitly: the ideal loop is stable for every K_e).",
        verdict="confirmed" if ok else "gap",
        derived=_latex("char_poly_latex"),
        evidence=(f"{ex['n_points']} points, K_e in [{min(r['K_e'] for r in rows):.3g}, "
                  f"{max(r['K_e'] for r in rows):.3g}] N/m, B_e in "
                  f"{fmt_list(sorted({r['B_e'] for r in rows}))} N s/m: all stable = "
                  f"{yes_no(ex['all_stable'])}; "
                  f"largest real part of a closed-loop pole {fmt(mrp and mrp['value'], '.4g', '1/s', nonfinite=None)} "
                  f"(K_e = {fmt(mrp and mrp['K_e'], '.4g', nonfinite=None)} N/m); Routh-Hurwitz agrees with the "
                  f"poles at every point: {yes_no(agree)}."),
        consequence=("The ideal loop is stable for every stiffness swept, as Theorem 1 needs; "
                     "it is a quartic with positive coefficients whose Hurwitz determinants stay "
                     "positive." if ok else
                     "Theorem 1's convergence fails where the ideal loop is unstable."),
        section="frequency")


def _low_margins(ex: dict) -> tuple[bool, bool]:
    """Whether the smallest phase and gain margins of ``ex`` (``_extremes`` of a sweep's rows)
    are below ``PM_LIMIT_DEG`` and ``GM_LIMIT_DB``: the verdict of ``_check_margins``."""
    pm, gm = ex["min_phase_margin_deg"], ex["min_gain_margin"]
    return (pm is not None and pm["value"] < PM_LIMIT_DEG,
            gm is not None and 20 * math.log10(gm["value"]) < GM_LIMIT_DB)


def _margins_hold(rows: list[dict]) -> bool:
    """The verdict of ``_check_margins`` on a sweep's rows (their margin columns suffice, e.g.
    :func:`~.sweeps.ideal_margin_rows`): ``True`` when it would confirm."""
    return not any(_low_margins(_margin_extremes(rows)))


def _check_margins(a) -> Check:
    ex = _extremes(a.ideal.rows)
    pm = ex["min_phase_margin_deg"]
    gm = ex["min_gain_margin"]
    dm = ex["min_disk_margin"]
    gm_db = None if gm is None else 20 * math.log10(gm["value"])
    low_pm, low_gm = _low_margins(ex)
    n_low = sum(1 for r in a.ideal.rows if r["phase_margin_deg"] is not None
                and r["phase_margin_deg"] < PM_LIMIT_DEG)
    zmin = ex["min_dominant_damping"]
    return Check(
        id="freq-robust-stiffness-margins", equations=(26, 35),
        claim="Introduction and Remark 3: the method is robust with respect to uncertainty in "
              "the environment stiffness.",
        verdict="gap" if (low_pm or low_gm) else "confirmed",
        derived=_latex("loop_gain_latex"),
        evidence=(f"smallest phase margin {fmt(pm and pm['value'], '.4g', 'deg', nonfinite=None)} at K_e = "
                  f"{fmt(pm and pm['K_e'], '.4g', nonfinite=None)} N/m, B_e = {fmt(pm and pm['B_e'], '.4g', nonfinite=None)} N s/m; "
                  f"{n_low} of {len(a.ideal.rows)} points below {PM_LIMIT_DEG:g} deg; gain "
                  f"margin {'infinite everywhere' if gm is None else fmt(gm_db, '.4g', 'dB', nonfinite=None)}; "
                  f"smallest disk margin {fmt(dm and dm['value'], '.4g', nonfinite=None)}; least damping of the "
                  f"dominant pair {fmt(zmin and zmin['value'], '.4g', nonfinite=None)}."),
        consequence=("Stability holds for every K_e but the margins are small: with (35) the "
                     "loop crosses over where |Z_t| = K_s and Z_t's phase is near 160 deg, so "
                     "the paper's robustness is nominal stability, not a margin; the design gives "
                     "no guarantee against unmodelled lag (sampling, the real inner loop)."
                     if (low_pm or low_gm) else
                     "The ideal loop keeps at least the usual margins over the whole sweep."),
        section="frequency")


def _check_ess(a) -> Check:
    loop = a.ideal.loop
    n = loop.K_e.size
    e0 = np.abs(loop.E_Fr.response(np.zeros(n), rows=np.arange(n)))
    p = a.params
    Ku = np.unique(loop.K_e)
    if p is not None:
        F_r = p.reference.F_max
        x_e = p.environment.x_e if p.environment.x_e != 0 else ESS_X_E_FRACTION * p.plant.x_lim2
        e_xe = np.abs(_static_force_error(p, Ku, F_r, x_e)) / F_r
    else:  # an analysis assembled without its parameters: the transfer function only
        F_r, x_e, e_xe = float("nan"), float("nan"), np.zeros(0)
    ok = bool(np.all(e0 < ESS_TOL)) and bool(np.all(e_xe < ESS_TOL))
    return Check(
        id="freq-eq33-dc-error", equations=(25, 28, 29, 33),
        claim="The derived (sign-corrected) force error E(s) of (33), with the feedforward "
              "x_r = x_e + F_r/K_es (28) and the true K_es (29), has no static error "
              "(the printed (34) is checked by the ledger's eq34-ess).",
        verdict="confirmed" if ok else "not-reproduced",
        derived=_latex("dc_error_latex"),
        evidence=(f"max |E/F_r(0)| of the derived transfer function over {n} points (x_e = 0) = "
                  f"{float(e0.max()):.3g}; static equations of the derived loop solved with "
                  f"x_e = {x_e:g} m, F_r = {F_r:g} N at {Ku.size} stiffnesses: max |e_ss|/F_r = "
                  f"{float(e_xe.max()):.3g}."),
        consequence=("With the true K_es in (28) the derived loop has zero static force error for "
                     "every K_e and any x_e; the x_e term left in the printed (34) comes from the "
                     "sign error in (31), not from the design." if ok else
                     "The derived loop keeps a static force error: the feedforward (28) does not "
                     "cancel it."),
        section="frequency")


def _check_sampled(a) -> Check:
    rows = a.sampled.rows
    ex = _extremes(rows)
    pm = ex["min_phase_margin_deg"]
    dpm = [r["delta_phase_margin_deg"] for r in rows if r["delta_phase_margin_deg"] is not None]
    gm = ex["min_gain_margin"]
    dmin = ex["min_delay_margin_s"]
    eul = a.filter_comparison.get("euler") or {}
    ok_euler = eul.get("all_stable")
    ok = ex["all_stable"] and ok_euler is not False
    return Check(
        id="freq-sampled-1khz", equations=(26, 27),
        claim="Section 4.1: the controller runs at the fundamental sample time 0.001 s; the "
              "continuous-time proof is taken to carry over.",
        verdict="confirmed" if ok else "gap",
        evidence=(f"dt = {a.sampled.loop.dt:g} s, ZOH on x_c, impedance filter 1/Z_t discretised "
                  f"by {a.sampled.loop.filter_method} (the simulator advances its filter by "
                  f"forward Euler: with the Euler filter smallest phase margin "
                  f"{fmt((a.filter_comparison.get('euler') or {}).get('min_phase_margin_deg'), '.4g', 'deg', nonfinite=None)}"
                  f" on every {FILTER_COMPARISON_EVERY}th point): all stable = {yes_no(ok)}; "
                  f"smallest phase margin {fmt(pm and pm['value'], '.4g', 'deg', nonfinite=None)}; phase margin lost "
                  f"to sampling between {fmt(-max(dpm) if dpm else None, '.4g', 'deg', nonfinite=None)} and "
                  f"{fmt(-min(dpm) if dpm else None, '.4g', 'deg', nonfinite=None)}; the sampled loop gains a finite "
                  f"gain margin, smallest {fmt(gm and 20 * math.log10(gm['value']), '.4g', 'dB', nonfinite=None)}; "
                  f"smallest delay margin {fmt(dmin and dmin['value'], '.4g', 's', nonfinite=None)} = "
                  f"{fmt(dmin and dmin['value'] / a.sampled.loop.dt, '.4g', 'samples', nonfinite=None)}; with the "
                  f"Euler filter all stable = {yes_no(ok_euler)}."),
        consequence=(f"At {a.sampled.loop.dt:g} s the ideal loop stays stable over the sweep "
                     f"(Tustin and Euler filter), with "
                     f"{fmt(-max(dpm) if dpm else None, '.4g', 'deg', nonfinite=None)} to "
                     f"{fmt(-min(dpm) if dpm else None, '.4g', 'deg', nonfinite=None)} less phase margin (Tustin) "
                     f"than in continuous time." if ok else
                     "Sampling destabilises the loop for part of the sweep."),
        section="frequency")


def _bands(bands) -> str:
    """Frequency bands ``[(lo, hi), ...]`` as text with their unit."""
    return "; ".join(f"{lo:.4g} to {hi:.4g} rad/s" for lo, hi in bands) if bands else "none"


def _check_passivity(a) -> Check:
    p = a.passivity
    return Check(
        id="freq-port-passivity-ideal", equations=(26, 27, 30),
        claim="The controller interacts safely with an unknown environment (title, Remark 3), "
              "read for the ideal inner loop (x_cyl = x_c) of Theorem 1.",
        verdict="confirmed" if p.verdict == "passive" else "gap",
        derived=_latex("port_impedance_latex"),
        evidence=(f"port admittance Y = 1/Z: stable = {yes_no(p.stable)}; min Re Y/max|Y| = "
                  f"{p.min_re:.3g}; bands with Re Y < 0: {_bands(p.bands)}; "
                  f"control.ispassive: {yes_no(p.ispassive)}."),
        consequence=_colgate_hogan_text(p),
        section="frequency")
