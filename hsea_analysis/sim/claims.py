"""Ledger verdicts of the simulation section, computed from the metrics of :func:`simulate.analyse`."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..checks import Check, fmt, fmt_list
from .study import WORKS_SS_FRACTION

__all__ = ["FORCE_ERRORS", "drc_works", "simulation_checks"]

_TOL_EST = 0.05  # relative tolerance on converged estimates

#: The two force errors a reader can take (issue 12; ``reading.force_error`` picks the one that
#: decides a check): the label and the metric keys of :func:`hsea_analysis.sim.simulate`.
FORCE_ERRORS = {
    "F_s": {"label": "E = F_r - F_s", "trace": "E", "rms": "rms_force_error_N",
            "max": "max_force_error_N", "ss": "steady_state_error_N", "settle": "settling_time_s"},
    "F_e": {"label": "F_r - F_e", "trace": "E_contact", "rms": "rms_contact_force_error_N",
            "max": "max_contact_force_error_N", "ss": "steady_state_contact_force_error_N",
            "settle": "settling_time_contact_s"},
}


def _m(run, key):
    return run.metrics[key]


def _change_outside(r, t_switch: float, before: bool = False) -> str:
    """Why the completed run ``r`` cannot show the stiffness change at ``t_switch`` ('' when
    it can): the change comes after the run's end (or, ``before``, with no time before it).

    A failed run is judged as such by the checks (its failure is the finding).
    """
    if r.failed:
        return ""
    if not np.any(r.t >= t_switch):
        return (f"the stiffness change at environment.t_switch = {t_switch:g} s comes after "
                f"the end of the run ({r.t[-1]:g} s): there is no response to the change to "
                "judge; make run.t_final at least t_switch + 1 s")
    if before and not np.any(r.t < t_switch):
        return (f"the stiffness change at environment.t_switch = {t_switch:g} s comes at the "
                "start of the run: there is no time before it to compare with")
    return ""


def _other(d: str) -> str:
    return "F_e" if d == "F_s" else "F_s"


def _metrics_text(run, d: str) -> str:
    """RMS, max, steady-state error and settling time of one definition ``d``."""
    k, m = FORCE_ERRORS[d], run.metrics
    st = m[k["settle"]]
    return (f"rms {m[k['rms']]:.3g} N, max {m[k['max']]:.3g} N, ss {m[k['ss']]:.3g} N, "
            + (f"settle {st:.3g} s" if math.isfinite(st) else "never settles to 1 % F_max"))


def _row(run, d: str = "F_s") -> str:
    """One run's metrics, of the deciding definition ``d`` first, then of the other."""
    if run.failed:
        return f"{run.controller}: FAILED ({run.message.split(': ', 1)[1].split('; state')[0]})"
    o = _other(d)
    return (f"{run.controller}: {_metrics_text(run, d)} [{FORCE_ERRORS[o]['label']}: "
            f"{_metrics_text(run, o)}]")


def _judged(fn, an, *args):
    """The check ``fn(an, *args, d=...)`` judged on the definition ``reading.force_error``.

    The other definition is evaluated as well: the evidence opens with which one decided and
    the verdict the other gives (also in ``extra["force_error"]``).
    """
    d = an.params.reading.force_error
    o = _other(d)
    mine, theirs = fn(an, *args, d=d), fn(an, *args, d=o)
    out = []
    for c, co in zip(*((x,) if isinstance(x, Check) else x for x in (mine, theirs))):
        note = (f"[judged on {FORCE_ERRORS[d]['label']} (reading.force_error = {d}); judged on "
                f"{FORCE_ERRORS[o]['label']} the verdict would be {co.verdict}] ")
        out.append(dataclasses.replace(
            c, evidence=note + c.evidence,
            extra={**c.extra, "force_error": {"judged_on": d, "other": o,
                                              "verdict_other": co.verdict}}))
    return out[0] if isinstance(mine, Check) else out


#: "C1 beats C2" needs C1's RMS error or settling time at least this fraction below C2's
MARGIN = 0.10


def _fail_reason(run) -> str:
    return run.message.split(": ", 1)[1].split("; state")[0]


def _clearly_lower(a: float, b: float) -> bool:
    """``a`` at least :data:`MARGIN` below ``b``; ``nan`` (never settles) counts as infinite."""
    a = math.inf if math.isnan(a) else a
    b = math.inf if math.isnan(b) else b
    if math.isinf(a):
        return False
    return math.isinf(b) or a <= (1.0 - MARGIN) * b


def _compare(a, b, d: str = "F_s") -> tuple:
    """Does the working run ``a`` track clearly better than the working run ``b``?

    Both runs must have completed: a claim that compares two working controllers says nothing
    when one of them hits an end-stop or diverges, so a failure gives ``(None, reason)``
    (not-reproduced).  Otherwise ``a`` beats ``b`` if it is at least :data:`MARGIN` (10 %) lower
    on the RMS force error or on the settling time, and not 10 % worse on any of RMS error,
    steady-state error and settling time.  Why 10 %: the metrics are deterministic, but they
    depend on choices the paper does not fix (the reference shape and D_p of paper.toml, the
    1 %-of-F_max settling band, sampled or continuous control); the sampled and continuous runs of
    the same loop differ by up to ~1 %, and the paper's figures cannot be read to better than
    ~10 % either, so a smaller difference is a tie, not an advantage.

    ``d`` is the force error the metrics are of (:data:`FORCE_ERRORS`).

    Returns
    -------
    (bool or None, str)
        Verdict (``None`` if a run failed) and a per-metric explanation.
    """
    failed = [r for r in (a, b) if r.failed]
    if failed:
        why = "; ".join(f"{r.controller} failed ({_fail_reason(r)})" for r in failed)
        return None, f"{why}: no comparison of two working controllers"
    fk = FORCE_ERRORS[d]
    names = (fk["rms"], fk["ss"], fk["settle"])
    lower = {k: _clearly_lower(_m(a, k), _m(b, k)) for k in names}
    higher = {k: _clearly_lower(_m(b, k), _m(a, k)) for k in names}
    better = (lower[fk["rms"]] or lower[fk["settle"]]) and not any(higher.values())
    words = []
    for k, lab in zip(names, ("RMS error", "steady-state error", "settling time")):
        va, vb = _m(a, k), _m(b, k)
        state = ("clearly lower" if lower[k] else "clearly higher" if higher[k]
                 else f"a tie (within {100 * MARGIN:.0f} %)")
        words.append(f"{lab} {fmt(va)} vs {fmt(vb)}: {state}")
    return bool(better), (f"{a.controller} vs {b.controller} on {fk['label']}: "
                          + ", ".join(words))


def _modes(an):
    order = ("sampled", "continuous", "sampled-Dp_alt", "continuous-Dp_alt")
    return sorted({k[0] for k in an.runs}, key=order.index)


def _mode_label(mode, an):
    if mode == "sampled":
        return f"sampled at {1 / an.params.run.dt:.0f} Hz, D_p = {an.params.plant.D_p:.3g} m^3/rad"
    if mode == "continuous":
        return f"continuous control, D_p = {an.params.plant.D_p:.3g} m^3/rad"
    if mode == "sampled-Dp_alt":
        return (f"sampled at {1 / an.params.run.dt:.0f} Hz, D_p = D_p_alt = {an.D_p_alt:.3g} "
                "m^3/rad (where most PID runs work)")
    return (f"continuous control, D_p = D_p_alt = {an.D_p_alt:.3g} m^3/rad (where most PID runs "
            "work)")


def _c1_beats_c2(an, mode, scenarios=("rigid", "adaptive"), d="F_s"):
    """C1 against C2 on ``scenarios``: both (the id ``sim-c1-beats-c2-<mode>``, Figs. 4-7) or
    one (``sim-c1-beats-c2-<mode>-<scenario>``: the rigid case of Fig. 4 or the adaptive one
    of Fig. 7, each judged on its own)."""
    R = an.runs
    verdicts, ev, why = [], [], []
    for scen in scenarios:
        a, b = R[(mode, scen, "C1")], R[(mode, scen, "C2")]
        v, text = _compare(a, b, d)
        verdicts.append(v)
        ev.append(f"{scen}: {_row(a, d)}; {_row(b, d)}" + (f"; {text}" if v is not None else ""))
        if v is not True:
            why.append(f"{scen}: " + (text if v is None else
                                       f"C1 is not {100 * MARGIN:.0f} % better ({text})"))
    ok = all(v is True for v in verdicts)
    one = len(scenarios) == 1
    where = ({"rigid": "the rigid environment (Figs. 4, 5)",
              "adaptive": "the adaptive (unknown, soft) environment (Fig. 7)"}[scenarios[0]]
             if one else "rigid and adaptive environments (Figs. 4, 5, 7)")
    return Check(
        id=f"sim-c1-beats-c2-{mode}" + (f"-{scenarios[0]}" if one else ""), equations=(36, 37),
        section="simulation",
        claim="C1 (DRC inner loop) tracks force with smaller steady-state error and faster "
              f"transients than C2 (PID inner loop), {where}",
        verdict="confirmed" if ok else "not-reproduced",
        evidence=f"[{_mode_label(mode, an)}] " + " | ".join(ev),
        consequence=("the DRC advantage holds in this configuration (criterion: both run, C1 at "
                     f"least {100 * MARGIN:.0f} % lower RMS error or settling time, not "
                     f"{100 * MARGIN:.0f} % worse on any metric)") if ok else
                    "the comparison of Figs. 4-7 is not reproduced in this configuration: "
                    + " | ".join(why),
        extra={"mode": mode, "margin": MARGIN,
               "per_scenario": dict(zip(scenarios, verdicts))})


def _c1_best(an, mode, d="F_s"):
    """C1 against each of C2, C3 and C4 on the rigid run (Fig. 4: "compared with other
    controllers"), each pair by :func:`_compare`."""
    runs = {c: an.runs[(mode, "rigid", c)] for c in ("C1", "C2", "C3", "C4")}
    res = [(c, *_compare(runs["C1"], runs[c], d)) for c in ("C2", "C3", "C4")]
    ok = all(v is True for _, v, _ in res)
    why = [f"against {c}: " + (t if v is None else f"C1 is not {100 * MARGIN:.0f} % better "
                                                    f"({t})") for c, v, t in res if v is not True]
    return Check(
        id=f"sim-c1-best-{mode}-rigid", equations=(36, 37, 38), section="simulation",
        claim="C1 has a smaller steady-state error and faster transients than the other "
              "controllers C2, C3 and C4 in the rigid environment (Fig. 4)",
        verdict="confirmed" if ok else "not-reproduced",
        evidence=(f"[{_mode_label(mode, an)}] " + " | ".join(_row(r, d) for r in runs.values())
                  + " | " + "; ".join(t for _, v, t in res if v is not None)),
        consequence=("C1 is clearly better than each of C2-C4 (criterion of sim-c1-beats-c2)"
                     if ok else "Fig. 4's ranking is not reproduced in this configuration: "
                     + " | ".join(why)),
        extra={"mode": mode, "margin": MARGIN,
               "per_controller": {c: v for c, v, _ in res}})


def _c4_worst(an, mode, d="F_s"):
    runs = [an.runs[(mode, "rigid", c)] for c in ("C1", "C2", "C3", "C4")]
    c4 = runs[3]
    others = runs[:3]
    failed_others = [o.controller for o in others if o.failed]
    if failed_others:
        worst = False
        why = (f"{', '.join(failed_others)} failed ("
               + "; ".join(f"{o.controller}: {_fail_reason(o)}" for o in others if o.failed)
               + "): C4 cannot be shown to be the worst of working controllers")
    elif c4.failed:
        worst = True
        why = f"C4 fails ({_fail_reason(c4)}) while C1-C3 complete"
    else:
        rk, lab = FORCE_ERRORS[d]["rms"], FORCE_ERRORS[d]["label"]
        larger = [o.controller for o in others if not _clearly_lower(_m(o, rk), _m(c4, rk))]
        worst = not larger
        why = (f"every other RMS error ({lab}) is at least {100 * MARGIN:.0f} % below C4's "
               f"{fmt(_m(c4, rk), unit='N')}" if worst else
               f"{', '.join(larger)} have an RMS error ({lab}) not {100 * MARGIN:.0f} % below "
               f"C4's {fmt(_m(c4, rk), unit='N')}")
    return Check(
        id=f"sim-c4-worst-{mode}", equations=(37,), section="simulation",
        claim="C4 (position PID without the impedance model) has the largest force error in the "
              "rigid environment (Fig. 5)",
        verdict="confirmed" if worst else "not-reproduced",
        evidence=(f"[{_mode_label(mode, an)}] " + " | ".join(_row(r, d) for r in runs)
                  + f" | {why}"),
        consequence=why,
        extra={"mode": mode, "failed_others": failed_others, "margin": MARGIN})


def _estimate_consequence(r, dK, dB, rate_K, rate_B) -> str:
    """Why the estimates miss, from the run's excitation (rates of the estimate-error modes)."""
    if r.failed:
        return f"the C1 adaptive run fails ({_fail_reason(r)}): there is nothing to converge"
    parts = []
    for name, d, rate in (("K_e_hat", dK, rate_K), ("B_e_hat", dB, rate_B)):
        if d < _TOL_EST:
            continue
        if not (rate > 0) or not math.isfinite(rate):
            parts.append(f"{name} ({100 * d:.3g} % off) is not excited at all at the end")
        else:
            parts.append(f"{name} is {100 * d:.3g} % off and its error decays at "
                         f"{rate:.3g} 1/s over the last second (time constant "
                         f"{1 / rate:.3g} s against the {r.t[-1]:.3g} s run)")
    return ("the regressor phi = (x_load - x_e, xdot_load) of the paper.toml reference is not "
            "persistently exciting enough: " + "; ".join(parts))


def _estimates(an, mode):
    env = an.params.environment
    r = an.runs[(mode, "adaptive", "C1")]
    Kf, Bf = _m(r, "K_e_hat_final"), _m(r, "B_e_hat_final")
    ad = an.params.adaptation
    dK = abs(Kf - env.K_e) / env.K_e
    # relative to the actual B_e; for B_e = 0, to the initial error |B_e_hat0 - 0|
    B_ref = abs(env.B_e) if env.B_e != 0.0 else abs(ad.B_e_hat0)
    dB = abs(Bf - env.B_e) / B_ref if B_ref > 0.0 else (0.0 if Bf == env.B_e else math.inf)
    ok = (not r.failed) and dK < _TOL_EST and dB < _TOL_EST
    # excitation actually present at the end of the run: the rate of the K_e_hat error mode is
    # gain_K * phi_1^2; phi_2 = xdot_load ~ 0 once the ramp is over, so B_e_hat is not excited
    last = r.t >= r.t[-1] - 1.0
    phi1 = r.x[last, 0] - env.x_e
    phi2 = r.x[last, 2]
    rate_K = float(ad.gain_K * np.mean(phi1 ** 2)) if len(phi1) else math.nan
    rate_B = float(ad.gain_B * np.mean(phi2 ** 2)) if len(phi2) else math.nan
    if r.failed:
        ev = f"[{_mode_label(mode, an)}] C1 adaptive run failed: {r.message}"
    else:
        ev = (f"[{_mode_label(mode, an)}] after {r.t[-1]:.3g} s: K_e_hat = {Kf:.5g} N/m "
              f"({100 * dK:.3g} % off {env.K_e:.4g}), B_e_hat = {Bf:.4g} N s/m "
              f"({100 * dB:.3g} % off {env.B_e:.4g}"
              + (f", relative to |B_e_hat0| = {B_ref:.4g} as B_e = 0" if env.B_e == 0.0 else "")
              + "), "
              f"from ({ad.K_e_hat0:.4g}, {ad.B_e_hat0:.4g}); excitation over the last second: "
              f"gain_K*mean(phi1^2) = {rate_K:.3g} 1/s (time constant "
              f"{1 / rate_K if rate_K else math.inf:.3g} s), "
              f"gain_B*mean(phi2^2) = {rate_B:.3g} 1/s")
    return Check(
        id=f"sim-estimates-converge-{mode}", equations=(22, 24), section="simulation",
        claim=f"the estimates (K_e_hat, B_e_hat) converge to the actual [{env.K_e:.4g}; "
              f"{env.B_e:.4g}] (Fig. 8, Prop. 2)",
        verdict="confirmed" if ok else "not-reproduced",
        evidence=ev,
        consequence="" if ok else _estimate_consequence(r, dK, dB, rate_K, rate_B),
        extra={"mode": mode, "K_e_hat_final": Kf, "B_e_hat_final": Bf, "rate_K": rate_K,
               "rate_B": rate_B})


def _variable(an, mode, d="F_s"):
    env, ref = an.params.environment, an.params.reference
    r = an.runs[(mode, "variable", "C1")]
    Kf = _m(r, "K_e_hat_final")
    dK = abs(Kf - env.K_e_final) / env.K_e_final
    fk, fo = FORCE_ERRORS[d], FORCE_ERRORS[_other(d)]
    ss = _m(r, fk["ss"])
    ok = (not r.failed) and dK < _TOL_EST and ss < 0.01 * ref.F_max
    claim = dict(
        id=f"sim-variable-stiffness-{mode}", equations=(22, 27, 28), section="simulation",
        claim=f"with K_e stepping {env.K_e:.4g} -> {env.K_e_final:.4g} N/m at {env.t_switch:.3g} s "
              "the estimate follows and the force tracking recovers (Figs. 9-10)")
    outside = _change_outside(r, env.t_switch)
    if outside:
        return Check(**claim, verdict="untestable",
                     evidence=f"[{_mode_label(mode, an)}] {outside}", error=outside,
                     extra={"mode": mode})
    if r.failed:
        ev = f"[{_mode_label(mode, an)}] C1 variable run failed: {r.message}"
    else:
        after = r.t >= env.t_switch

        def peak(tr):
            return float(np.max(np.abs(getattr(r, tr)[after]))) if after.any() else math.nan

        ev = (f"[{_mode_label(mode, an)}] K_e: {env.K_e:.3g} -> {env.K_e_final:.3g} N/m at "
              f"{env.t_switch:.3g} s; K_e_hat_final = {Kf:.5g} N/m ({100 * dK:.3g} % off), "
              f"peak |{fk['label']}| after the step {peak(fk['trace']):.3g} N, mean "
              f"|{fk['label']}| last second {ss:.3g} N "
              f"(criterion < 1 % F_max = {0.01 * ref.F_max:.3g} N, estimate within 5 %) "
              f"[{fo['label']}: peak after the step {peak(fo['trace']):.3g} N, mean last second "
              f"{_m(r, fo['ss']):.3g} N]; "
              + "; ".join(_row(an.runs[(mode, 'variable', c)], d) for c in ("C2", "C3", "C4")))
    return Check(
        **claim,
        verdict="confirmed" if ok else "not-reproduced",
        evidence=ev,
        consequence="" if ok else (
            f"the C1 variable run fails ({_fail_reason(r)})" if r.failed else
            "; ".join(w for w in (
                (f"K_e_hat ends {100 * dK:.3g} % off the new stiffness (criterion "
                 f"{100 * _TOL_EST:.0f} %)") if dK >= _TOL_EST else "",
                (f"the mean |{fk['label']}| over the last second, {ss:.3g} N, is not below "
                 "1 % F_max (x_r = F_r / K_es_hat stays biased)")
                if not ss < 0.01 * ref.F_max else "")
                if w)),
        extra={"mode": mode})


def _max_working_dt(grid, ok):
    """Largest period of the (ascending) grid such that it and every shorter one work [s]."""
    best = None
    for g, o in sorted(zip(grid, ok)):
        if not o:
            break
        best = g
    return best


def drc_works(r, F_max: float, d: str = "F_s") -> bool:
    """The criterion of ``sim-drc-gains-sampled`` on one run: it completes and its mean
    |force error| (definition ``d`` of :data:`FORCE_ERRORS`) over the last second is below
    :data:`~.study.WORKS_SS_FRACTION` ``F_max``."""
    return (not r.failed) and _m(r, FORCE_ERRORS[d]["ss"]) < WORKS_SS_FRACTION * F_max


def _drc_gains(an, d="F_s"):

    r = an.runs[("sampled", "rigid", "C1")]
    rc = an.runs[("continuous", "rigid", "C1")]
    r_alt = an.runs.get(("sampled-Dp_alt", "rigid", "C1"))
    sw_k2, sw_b, sw_dt = (an.sweeps["k2/C1/rigid"], an.sweeps["beta_p/C1/rigid"],
                          an.sweeps["dt/C1/rigid"])
    pl, drc, F_max = an.params.plant, an.params.drc, an.params.reference.F_max
    dt = an.params.run.dt
    lab = FORCE_ERRORS[d]["label"]
    ss = _m(r, FORCE_ERRORS[d]["ss"])
    ok = drc_works(r, F_max, d)
    ev = (f"sampled at {1 / dt:.0f} Hz: "
          + (r.message if r.failed else _row(r, d))
          + f" (criterion: completes and mean |{lab}| over the last second < "
            f"{100 * WORKS_SS_FRACTION:.0f} % F_max = {WORKS_SS_FRACTION * F_max:.3g} N)"
          + f" | continuous control: {_row(rc, d)}"
          + f" | k2/m_cyl = {drc.k2 / pl.m_cyl:.4g} 1/s against the sampling rate "
            f"{1 / dt:.0f} 1/s"
          + f" | stable k2 ranges at {1 / dt:.0f} Hz [N s/m] (sweep criterion on "
            f"E = F_r - F_s): {fmt_list(sw_k2['ok_ranges'])}"
          + f" | stable plant beta_e ranges at k2 = {drc.k2:.3g} [Pa]: {fmt_list(sw_b['ok_ranges'])}"
            f" (controller beta_e = {an.params.controller.beta_e:.3g} Pa)"
          + f" | stable control periods dt at k2 = {drc.k2:.3g} [s]: {fmt_list(sw_dt['ok_ranges'])}")
    lin = an.sweeps.get("linear_sampled/C1/rigid")
    if lin:
        dom = lin["paper_gains_dominant_eigenvalue"]
        rho = lin["paper_gains_spectral_radius"]
        flip = dom[0] < 0 and abs(dom[1]) <= 1e-9 * abs(dom[0])
        kind = ("a sample-to-sample sign flip" if flip else
                "a real, monotone mode" if abs(dom[1]) <= 1e-9 * abs(dom[0]) else
                "an oscillatory mode")
        w_gc, w_ny = lin["continuous_loop_crossover_rad_s"], lin["nyquist_rad_s"]
        ev += (f" | linearised sampled-data loop: spectral radius {rho:.4g} "
               f"({'unstable' if rho >= 1 else 'stable'}) at the paper's gains (dominant "
               f"eigenvalue {dom[0]:.4g}{dom[1]:+.3g}j: {kind}); |z| < 1 for "
               f"k2 in {fmt_list(lin['stable_ranges']['k2'])}, plant beta_e in "
               f"{fmt_list(lin['stable_ranges']['beta_p'])}, dt in "
               f"{fmt_list(lin['stable_ranges']['dt'])}"
               f" | continuous loop broken at w_p: gain crossover {w_gc:.4g} rad/s "
               f"{'above' if w_gc > w_ny else 'below'} the Nyquist frequency "
               f"pi/dt = {w_ny:.4g} rad/s (phase margin "
               f"{lin['continuous_loop_phase_margin_deg']:.3g} deg)")
    dt_max = _max_working_dt(sw_dt["grid"], sw_dt["ok"])
    fixes = []
    if rc.failed:
        fixes.append("continuous control fails as well")
    elif dt_max is not None and dt_max < dt:
        fixes.append(f"continuous control or sampling at >= {1 / dt_max:.3g} Hz (the longest "
                     f"working period on the dt grid is {dt_max:.3g} s)")
    elif dt_max is None:
        fixes.append(f"continuous control (no period on the dt grid down to "
                     f"{min(sw_dt['grid']):.3g} s works)")
    k2_ok = [hi for lo, hi in sw_k2["ok_ranges"] if hi < drc.k2]
    if k2_ok:
        fixes.append(f"k2 <= {max(k2_ok):.3g} N s/m at {1 / dt:.0f} Hz (paper {drc.k2:.3g})")
    bp_ok = sw_b["ok_ranges"]
    if bp_ok:
        fixes.append("a plant bulk modulus in "
                     + ", ".join(f"[{lo:.3g}, {hi:.3g}]" for lo, hi in bp_ok)
                     + f" Pa (assumed {pl.beta_e:.3g} Pa)")
    if r_alt is not None and r.failed:
        same = r_alt.failed and _fail_reason(r_alt) == _fail_reason(r)
        fixes.append(f"at D_p_alt = {an.D_p_alt:.3g} m^3/rad the run "
                     + ("fails the same way, so the unstated D_p is not the cause (it cancels "
                        "in w_p = .../alpha_c)" if same else
                        f"{'fails differently' if r_alt.failed else 'works'}"))
    if not ok and r.failed:
        head = "the paper's DRC gains do not work at the paper's sample time; they need "
    elif not ok:
        head = (f"the run completes but its steady-state error {fmt(ss, unit='N')} exceeds the "
                "criterion; it would need ")
    else:
        head = ""
    return Check(
        id="sim-drc-gains-sampled", equations=(36,), section="simulation",
        claim=f"the DRC gains (36) give the tracking of Figs. 4-10 with the {dt:g} s sample time "
              "of section 4.1",
        verdict="confirmed" if ok else "not-reproduced",
        evidence=ev,
        consequence="" if ok else head + "; ".join(fixes),
        extra={"k2_ranges": sw_k2["ok_ranges"], "beta_p_ranges": sw_b["ok_ranges"],
               "dt_ranges": sw_dt["ok_ranges"], "max_working_dt_s": dt_max})


def _pid_gains(an, d="F_s"):

    pl, F_max = an.params.plant, an.params.reference.F_max
    bad = [(s, c) for (m, s, c), r in an.runs.items()
           if m == "sampled" and c in ("C2", "C3", "C4") and s in ("rigid", "adaptive")
           and (r.failed or not r.metrics[FORCE_ERRORS[d]["ss"]] < WORKS_SS_FRACTION * F_max)]
    ranges = {k.split("/", 1)[1]: v["ok_ranges"] for k, v in an.sweeps.items()
              if k.startswith("D_p/")}
    ok = not bad
    alt = an.D_p_alt
    w_alt = max((r.metrics["max_abs_w_p_rad_s"] for (m, s, c), r in an.runs.items()
                 if m == "sampled-Dp_alt" and not r.failed), default=math.nan)
    n_ok = an.sweeps["D_p/all_pid"].get("n_ok_at_alt")
    common = an.sweeps["D_p/all_pid"]["ok_ranges"]
    ev = (f"assumed D_p = {pl.D_p:.3g} m^3/rad: PID runs that fail or miss the criterion "
          f"{fmt_list(f'{c}/{m}' for m, c in bad)} (criterion: completes and mean |{FORCE_ERRORS[d]['label']}| last "
          f"second < {100 * WORKS_SS_FRACTION:.0f} % F_max); working D_p ranges [m^3/rad] "
          f"(sweep: run completes, mean |E = F_r - F_s| last second "
          f"< {100 * WORKS_SS_FRACTION:.0f} % F_max): {fmt_list(ranges, '.3g')}; "
          f"D_p where all of C2, C3, C4 work, rigid and adaptive: "
          f"{fmt_list(common, '.3g', empty='none on the grid')}; "
          f"best compromise D_p_alt = {fmt(alt, unit='m^3/rad')} = "
          f"{fmt(alt * 2 * math.pi * 1e6, unit='cm^3/rev')} ({n_ok} of 6 PID runs work), needing "
          f"|w_p| up to {fmt(w_alt, unit='rad/s')}")
    return Check(
        id="sim-pid-gains-displacement", equations=(37, 38), section="simulation",
        claim="the PID gains (37)-(38) give working controllers C2-C4 (Figs. 4-7)",
        verdict="confirmed" if ok else "gap",
        evidence=ev,
        consequence="" if ok else
        (f"at the assumed D_p = {pl.D_p:.3g} m^3/rad (the paper does not state D_p) "
         f"{len(bad)} of 6 sampled PID runs do not work; the PID loop gain scales with D_p and "
         + (f"all six work only for D_p in {common} m^3/rad" if common else
            f"no D_p on the grid makes all six work (at most {n_ok} at D_p_alt)")),
        extra={"ranges": ranges, "D_p_alt": alt})


def _sign(an, d="F_s"):
    """Simulated evidence on the PID error signs of (37)-(38).

    The symbolic ledger owns the claim that the printed sign stabilises the plant
    (``eq37-pid-sign``, ``eq38-pid-sign``); these checks state their own claim about the
    simulated closed loop and give the runs as numbers.  The printed error is read from
    :mod:`hsea_analysis.symbolic.paper_eqs` (lazily: sympy only for the LaTeX of the printed form).
    """
    import sympy as sp

    from ..symbolic import paper_eqs as pe

    F_max = an.params.reference.F_max
    out = []
    for ctrl, eq, err, section in (("C4", 37, pe.eq37_error, "pid_position"),
                                   ("C3", 38, pe.eq38_error, "pid_force")):
        pr, co = an.sign_runs[(ctrl, 1.0)], an.sign_runs[(ctrl, -1.0)]

        def works(r):
            return ((not r.failed)
                    and r.metrics[FORCE_ERRORS[d]["ss"]] < WORKS_SS_FRACTION * F_max)

        verdict = ("confirmed" if works(pr) else
                   "erratum" if works(co) else "not-reproduced")
        tex = sp.latex(err)
        cons = {"erratum": f"with the printed error ({tex}) and positive gains the simulated loop "
                           f"fails ({_fail_reason(pr) if pr.failed else 'large steady error'}) and "
                           f"with the flipped sign it works: the simulator uses {section}.sign = -1",
                "not-reproduced": "neither sign gives a working loop in this configuration",
                "confirmed": ""}[verdict]
        out.append(Check(
            id=f"sim-eq{eq}-error-sign", equations=(eq,), section="simulation",
            claim=f"simulated: {ctrl} with the error of ({eq}) as printed and positive gains "
                  f"tracks F_r in the known environment (evidence for the ledger's "
                  f"eq{eq}-pid-sign)",
            verdict=verdict, printed=f"e = {tex}",
            evidence=(f"printed sign (+1), {ctrl}, known environment: "
                      f"{pr.message if pr.failed else _row(pr, d)} | corrected sign (-1): "
                      f"{_row(co, d)} (works: completes and mean |{FORCE_ERRORS[d]['label']}| "
                      "last second < "
                      f"{100 * WORKS_SS_FRACTION:.0f} % F_max)"),
            consequence=cons,
            extra={"controller": ctrl}))
    return out


def simulation_checks(an) -> list:
    """All simulation verdicts of a :class:`hsea_analysis.sim.SimulationAnalysis`."""
    out = []
    for mode in _modes(an):
        out.append(_judged(_c1_beats_c2, an, mode))
        if mode == "sampled":  # the model the comparison claims are judged on, case by case
            out.extend(_judged(_c1_beats_c2, an, mode, (s,)) for s in ("rigid", "adaptive"))
            out.append(_judged(_c1_best, an, mode))
        out.append(_judged(_c4_worst, an, mode))
        out.append(_estimates(an, mode))
        out.append(_judged(_variable, an, mode))
    out.append(_judged(_drc_gains, an))
    out.append(_judged(_pid_gains, an))
    out.extend(_judged(_sign, an))
    return out
