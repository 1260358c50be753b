"""Simulation checks of the figure-level claims: x_p at the turning points (Fig. 6), the peaking
at the stiffness change and Fig. 9's comparison, the 'best' gains, the Gamma reading and the
stiffness-change reading.

Each check reads the runs of :class:`hsea_analysis.sim.SimulationAnalysis` (``an.runs``) and, for
the gains and the Gamma reading, a few more runs of :func:`~hsea_analysis.sim.simulate`; the
comparisons use :func:`hsea_analysis.sim.claims._compare` and its margin.
"""

from __future__ import annotations

import math
import re
from types import SimpleNamespace

import numpy as np

from ..checks import Check, fmt
from .claims import (
    FORCE_ERRORS,
    MARGIN,
    _change_outside,
    _clearly_lower,
    _compare,
    _estimates,
    _fail_reason,
    _judged,
    _mode_label,
)
from .run import simulate
from .stability import settling_time

__all__ = ["GAIN_FACTORS", "PEAK_FACTOR", "XP_DRASTIC_FACTOR", "XP_OUTSIDE_FRACTION",
           "XP_WINDOW_S", "figure_checks"]

XP_WINDOW_S = 0.5
"""Half-width of the windows around F_r's turning points (start and end of the ramp) [s]."""
XP_OUTSIDE_FRACTION = 0.2
"""x_p 'only comes into play at the turning point': outside the windows |x_p| stays below this
fraction of its peak."""
XP_DRASTIC_FACTOR = 2.0
"""x_p 'varies drastically' for C2: C2's peak |x_p| at least this factor above C1's."""
PEAK_FACTOR = 3.0
"""'Peaking' at the stiffness change: the peak |error| in the second after it at least this
factor above the peak |error| in the second before it."""
GAIN_FACTORS = (0.8, 1.2)
"""Each printed gain is multiplied by these factors, one gain at a time ('best' gains, 4.1.1)."""


def _why(r) -> str:
    """A run's failure in short: what and when, without the state and limits."""
    return re.sub(r" \([^()]*=[^()]*\)", "", _fail_reason(r))


def _xp_profile(r, ref):
    """Peak |x_p| and the largest |x_p| outside the windows around the turning points."""
    xp = np.abs(r.x_p)
    turns = (ref.t_start, ref.t_start + ref.t_rise)
    inside = np.zeros(r.t.shape, dtype=bool)
    for tc in turns:
        inside |= np.abs(r.t - tc) <= XP_WINDOW_S
    peak = float(xp.max()) if xp.size else math.nan
    outside = float(xp[~inside].max()) if (~inside).any() else 0.0
    return peak, outside


def _xp_text(c, peak, outside):
    return (f"{c}: peak |x_p| {fmt(peak, unit='m')}, largest |x_p| outside +-{XP_WINDOW_S:g} s "
            f"of the turning points {fmt(outside, unit='m')} "
            f"({fmt(outside / peak if peak else math.nan, '.3g')} of the peak)")


def _xp_checks(an, mode):
    ref = an.params.reference
    r1, r2 = an.runs[(mode, "rigid", "C1")], an.runs[(mode, "rigid", "C2")]
    failed = [r for r in (r1, r2) if r.failed]
    lab = _mode_label(mode, an)
    if r1.failed:
        ev1 = f"[{lab}] C1 rigid run failed ({_why(r1)})"
        turning = None
    else:
        p1, o1 = _xp_profile(r1, ref)
        turning = o1 <= XP_OUTSIDE_FRACTION * p1
        ev1 = f"[{lab}] " + _xp_text("C1", p1, o1)
    fig6 = Check(
        id=f"sim-xp-turning-points-{mode}", equations=(26, 27), section="simulation",
        claim=f"C1's x_p matters only at F_r's turning points (Fig. 6): outside +-{XP_WINDOW_S:g} "
              f"s of them |x_p| < {100 * XP_OUTSIDE_FRACTION:.0f} % of its peak",
        verdict="confirmed" if turning else "not-reproduced", evidence=ev1,
        consequence="" if turning else (
            "the C1 run fails: there is no x_p to read" if turning is None else
            "C1's x_p is not confined to the turning points in this configuration"))
    if failed:
        ev2 = f"[{lab}] " + "; ".join(f"{r.controller} rigid run failed ({_why(r)})"
                                      for r in failed)
        ok2 = False
        cons2 = "a run fails: the x_p of the two controllers cannot be compared"
    else:
        p2, o2 = _xp_profile(r2, ref)
        drastic = p2 >= XP_DRASTIC_FACTOR * p1 and o2 > XP_OUTSIDE_FRACTION * p2
        ok2 = bool(drastic and turning)
        ev2 = f"[{lab}] " + _xp_text("C1", p1, o1) + "; " + _xp_text("C2", p2, o2)
        cons2 = "" if ok2 else (
            (f"C2's peak |x_p| is not {XP_DRASTIC_FACTOR:g}x C1's or is confined to the turning "
             "points" if not drastic else "") + ("; " if not drastic and not turning else "")
            + ("C1's x_p is not confined to the turning points" if not turning else ""))
    xp_c2 = Check(
        id=f"sim-xp-c2-drastic-{mode}", equations=(26, 27, 37), section="simulation",
        claim=f"x_p varies drastically for C2 (peak >= {XP_DRASTIC_FACTOR:g}x C1's, not confined "
              "to the turning points), for C1 only at the turning points (4.2)",
        verdict="confirmed" if ok2 else "not-reproduced", evidence=ev2, consequence=cons2)
    return [fig6, xp_c2]


def _after_step(r, t_switch, d):
    """Peak |error| in the second after and before the stiffness change, and the settling time
    after it, of the definition ``d``."""
    e = np.abs(getattr(r, FORCE_ERRORS[d]["trace"]))
    after = (r.t >= t_switch) & (r.t < t_switch + 1.0)
    before = (r.t < t_switch) & (r.t >= t_switch - 1.0)
    pa = float(e[after].max()) if after.any() else math.nan
    pb = float(e[before].max()) if before.any() else math.nan
    return pa, pb


def _failed_pair(a, b, what: str):
    """``(False, evidence, consequence)`` when a variable run of the pair failed, else
    ``(None, None, None)``."""
    if not (a.failed or b.failed):
        return None, None, None
    ev = "; ".join(f"{r.controller} variable run failed ({_why(r)})"
                   for r in (a, b) if r.failed)
    return False, ev, f"a run fails: {what}"


def _peaking(an, mode, d="F_s"):
    env = an.params.environment
    r1, r4 = an.runs[(mode, "variable", "C1")], an.runs[(mode, "variable", "C4")]
    lab = FORCE_ERRORS[d]["label"]
    ok, ev, cons = _failed_pair(r1, r4, "no peaking to read")
    outside = "" if ev is not None else _change_outside(r1, env.t_switch, before=True)
    if outside:
        ev, cons = outside, ""
    elif ev is None:
        pa1, pb1 = _after_step(r1, env.t_switch, d)
        pa4, _ = _after_step(r4, env.t_switch, d)
        peak = pa1 >= PEAK_FACTOR * pb1
        absorbs = _clearly_lower(pa1, pa4)
        ok = bool(peak and absorbs)
        ev = (f"C1: peak |{lab}| {fmt(pa1, unit='N')} in the second after the change at "
              f"{env.t_switch:g} s, {fmt(pb1, unit='N')} in the second before; C4 (no "
              f"impedance model): {fmt(pa4, unit='N')} after the change")
        cons = "" if ok else "; ".join(w for w in (
            "" if peak else f"C1's error does not peak ({PEAK_FACTOR:g}x) at the change",
            "" if absorbs else f"C1's peak is not {100 * MARGIN:.0f} % below C4's: the "
                               "impedance model does not absorb it") if w)
    return Check(
        id=f"sim-peaking-{mode}", equations=(26, 27), section="simulation",
        claim=f"the error peaks at the stiffness change (>= {PEAK_FACTOR:g}x the second before) "
              f"and the impedance model absorbs it (C1's peak {100 * MARGIN:.0f} % below C4's) "
              "(4.3)",
        verdict="untestable" if outside else "confirmed" if ok else "not-reproduced",
        evidence=f"[{_mode_label(mode, an)}] " + ev, consequence=cons, error=outside)


def _faster_softer(an, mode, d="F_s"):
    env, ref = an.params.environment, an.params.reference
    r1, r2 = an.runs[(mode, "variable", "C1")], an.runs[(mode, "variable", "C2")]
    lab = FORCE_ERRORS[d]["label"]
    ok, ev, cons = _failed_pair(r1, r2, "no comparison of two working controllers")
    outside = "" if ev is not None else _change_outside(r1, env.t_switch)
    if outside:
        ev, cons = outside, ""
    elif ev is None:
        band = 0.01 * ref.F_max
        tr = FORCE_ERRORS[d]["trace"]
        st = [settling_time(r.t, getattr(r, tr), band, env.t_switch) for r in (r1, r2)]
        pk = [_after_step(r, env.t_switch, d)[0] for r in (r1, r2)]
        faster, softer = _clearly_lower(st[0], st[1]), _clearly_lower(pk[0], pk[1])
        ok = bool(faster and softer)
        dK = abs(env.K_e_final - env.K_e)
        ev = (f"settling after the change (|{lab}| within 1 % F_max): C1 {fmt(st[0], unit='s')}, "
              f"C2 {fmt(st[1], unit='s')}; peak |{lab}| in the second after it per unit "
              f"stiffness change: C1 {fmt(pk[0] / dK, unit='N/(N/m)')}, C2 "
              f"{fmt(pk[1] / dK, unit='N/(N/m)')}")
        cons = "" if ok else ("C1 is not clearly (" + f"{100 * MARGIN:.0f} %) "
                              + " and ".join(w for w, f in (("faster", faster),
                                                             ("softer", softer)) if not f)
                              + " than C2 after the change")
    return Check(
        id=f"sim-c1-faster-softer-{mode}", equations=(26, 27, 36, 37), section="simulation",
        claim="after the stiffness change C1 settles faster and peaks lower per unit change "
              f"than C2 (each {100 * MARGIN:.0f} % lower) (Fig. 9)",
        verdict="untestable" if outside else "confirmed" if ok else "not-reproduced",
        evidence=f"[{_mode_label(mode, an)}] " + ev, consequence=cons, error=outside)


def _best_gains(an, d="F_s"):
    """The printed gains against each gain x GAIN_FACTORS (C1: k1, k2, k3; C2: kp, ki, kd)."""
    p = an.params
    better, rows, base_failed = [], [], []
    for ctrl, section, keys in (("C1", "drc", ("k1", "k2", "k3")),
                                ("C2", "pid_position", ("kp", "ki", "kd"))):
        base = an.runs[("sampled", "rigid", ctrl)]
        if base.failed:
            base_failed.append(f"{ctrl} ({_why(base)})")
        for k in keys:
            v0 = getattr(getattr(p, section), k)
            if v0 == 0.0:
                continue
            for f in GAIN_FACTORS:
                r = simulate(p.replace(section, **{k: v0 * f}), ctrl, "rigid", on_failure="flag")
                wins = (not r.failed) if base.failed else bool(_compare(r, base, d)[0])
                rows.append((ctrl, wins))
                if wins:
                    better.append(f"{ctrl} {k} x {f:g}")
    ok = not better and not base_failed
    cons = "; ".join(w for w in (
        ("with the printed gains " + ", ".join(base_failed) + " fails at the paper's rate: "
         "gains that do not work are not the best") if base_failed else "",
        ("nearby gains track better or work: " + ", ".join(better)) if better else "") if w)
    return Check(
        id="sim-best-gains-sampled", equations=(36, 37), section="simulation",
        claim=f"the printed gains (36)-(37) are the best (4.1.1): no gain x "
              f"{' or x'.join(f'{f:g}' for f in GAIN_FACTORS)} tracks {100 * MARGIN:.0f} % "
              "better on the sampled rigid run, or works where the printed ones fail",
        verdict="confirmed" if ok else "not-reproduced",
        evidence=f"[{_mode_label('sampled', an)}] " + "; ".join(
            f"{ctrl} ({'printed gains fail' if an.runs[('sampled', 'rigid', ctrl)].failed else 'printed gains work'}): "
            f"{sum(w for c, w in rows if c == ctrl)} of {sum(c == ctrl for c, _ in rows)} "
            "perturbed runs " + ("work" if an.runs[("sampled", "rigid", ctrl)].failed
                                 else "track clearly better")
            for ctrl in dict.fromkeys(c for c, _ in rows)),
        consequence=cons)


def _gamma_reading(an):
    """(22)'s gain [1000, 0; 0, 66] read as Gamma^-1 (the file) and as Gamma: does either give
    Fig. 8's convergence (the check sim-estimates-converge) on the sampled run?"""
    p, ad = an.params, an.params.adaptation
    readings = {"Gamma^-1 = [1000, 66] (the file)": p,
                "Gamma = [1000, 66], Gamma^-1 = [1e-3, 1/66]":
                p.replace("adaptation", gain_K=1.0 / ad.gain_K, gain_B=1.0 / ad.gain_B)}
    ok, rows = [], []
    for lab, q in readings.items():
        for mode in ("sampled", "continuous"):
            r = simulate(q, "C1", "adaptive", on_failure="flag", continuous=mode == "continuous")
            c = _estimates(SimpleNamespace(params=q, runs={(mode, "adaptive", "C1"): r},
                                           D_p_alt=math.nan), mode)
            ex, env = c.extra, q.environment
            rows.append(f"{lab}, {mode}: " + (f"run fails ({_why(r)})" if r.failed else
                        f"K_e_hat = {ex['K_e_hat_final']:.4g} N/m (K_e {env.K_e:.4g}), "
                        f"B_e_hat = {ex['B_e_hat_final']:.4g} N s/m (B_e {env.B_e:.4g})"))
            if mode == "sampled":
                ok.append(c.verdict == "confirmed")
    verdict = "confirmed" if any(ok) else "not-reproduced"
    return Check(
        id="sim-gamma-reading", equations=(22,), section="simulation",
        claim="[1000, 0; 0, 66] of (22), as Gamma^-1 or as Gamma, gives Fig. 8's convergence "
              "on the sampled run (criterion of sim-estimates-converge)",
        verdict=verdict, evidence=" | ".join(rows),
        consequence="" if any(ok) else
        "neither reading gives converged estimates on the sampled run at the paper's rate",
        extra={"sampled_converges": dict(zip(readings, ok))})


def _stiffness_reading(an):
    """'changes from 1.0e4 to 1.2e4 in 5 s' read as a step at t_switch and as a linear change
    over reading.stiffness_change_duration: which reading shows the peaking (sim-peaking's
    criterion) on the sampled run."""
    p = an.params
    d = p.reading.force_error
    rows, shows, errors = [], {}, []
    for rd in ("step", "ramp"):
        q = p.replace(**{"reading.stiffness_change": rd})
        for mode in ("sampled", "continuous"):
            runs = {(mode, "variable", c): simulate(q, c, "variable", on_failure="flag",
                                                    continuous=mode == "continuous")
                    for c in ("C1", "C4")}
            c = _peaking(SimpleNamespace(params=q, runs=runs, D_p_alt=math.nan), mode, d)
            rows.append(f"{rd}, {mode}: {c.verdict}"
                        + (f" ({c.consequence or c.error})" if c.consequence or c.error
                           else ""))
            if mode == "sampled":
                shows[rd] = c.verdict == "confirmed"
                if c.error:
                    errors.append(c.error)
    ok = any(shows.values())
    # untestable when a sampled run cannot show the change and none shows the peaking
    error = errors[0] if errors and not ok else ""
    dur = p.reading.stiffness_change_duration
    return Check(
        id="sim-stiffness-change-reading", equations=(26, 27), section="simulation",
        claim=f"'changes ... in 5 s' as a step at t_switch = {p.environment.t_switch:g} s or a "
              f"ramp over {dur:g} s: one reading shows 4.3's peaking on the sampled run",
        verdict="untestable" if error else "confirmed" if ok else "not-reproduced",
        evidence=f"[force error {FORCE_ERRORS[d]['label']}] " + " | ".join(rows), error=error,
        consequence=("the reading(s) " + ", ".join(k for k, v in shows.items() if v)
                     + " show the peaking" if ok else
                     "neither reading shows the peaking on the sampled run at the paper's rate"),
        extra={"sampled_shows_peaking": shows})


def figure_checks(an) -> list:
    """The figure-level checks of a :class:`hsea_analysis.sim.SimulationAnalysis`."""
    out = []
    for mode in ("sampled", "continuous"):
        out.extend(_xp_checks(an, mode))
        out.append(_judged(_peaking, an, mode))
        out.append(_judged(_faster_softer, an, mode))
    out.append(_judged(_best_gains, an))
    out.append(_gamma_reading(an))
    out.append(_stiffness_reading(an))
    return out
