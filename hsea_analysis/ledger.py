"""The verification ledger: every numbered equation, Propositions 1-2 and Theorem 1, with computed verdicts.

Each check compares a transcription of :mod:`hsea_analysis.paper_eqs` with a derivation of
:mod:`hsea_analysis.symbolic` (a simplified residual, a definiteness test, a root or Routh
test) or with :mod:`hsea_analysis.units` (a dimension check).  The verdicts are computed on
every call; only the derivations are cached.  Numeric evidence is evaluated at the values of
the parameter file passed in.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Callable

import numpy as np
import sympy as sp

from . import paper_eqs as pe
from . import symbolic as sy
from . import symbols as S
from . import units as U
from .checks import Check
from .params import Params

__all__ = ["run_checks", "format_ledger", "write_ledger_json", "check_ids"]

_Registry = list[tuple[str, tuple[int, ...], str, str, Callable]]
_REGISTRY: _Registry = []


def _check(id: str, equations, claim: str, section: str = "symbolic"):
    def deco(fn):
        _REGISTRY.append((id, tuple(equations), claim, section, fn))
        return fn
    return deco


def _tex(e) -> str:
    r"""LaTeX in the subset matplotlib mathtext renders (no environments).

    A column vector prints as ``\left(a, b\right)^T``, a matrix as ``\left[a, b; c, d\right]``.
    """
    if isinstance(e, sp.MatrixBase):
        if e.shape[1] == 1:
            return r"\left(" + ", ".join(sp.latex(x) for x in e) + r"\right)^T"
        rows = [", ".join(sp.latex(x) for x in e.row(i)) for i in range(e.shape[0])]
        return r"\left[" + "; ".join(rows) + r"\right]"
    return sp.latex(e)


def _zero(e) -> bool:
    """Exact zero test of a residual (cancel, then simplify if needed)."""
    e = sp.sympify(e)
    if isinstance(e, sp.MatrixBase):
        return all(_zero(x) for x in e)
    r = sp.cancel(sp.together(sp.expand(e)))
    if r == 0:
        return True
    return sp.simplify(r) == 0


def _res(e) -> sp.Expr:
    """Canonical residual: cancelled to one fraction, then factored."""
    return sp.factor(sp.cancel(e))


def _values(params: Params) -> dict[sp.Symbol, float]:
    """Symbol -> numeric value from the parameter file (plant's beta_e)."""
    pl, env, imp, drc = params.plant, params.environment, params.impedance, params.drc
    return {
        S.m_cyl: pl.m_cyl, S.m_load: pl.m_load, S.B_cyl: pl.B_cyl, S.K_s: pl.K_s,
        S.A1: pl.A1, S.A2: pl.A2, S.V_A0: pl.V_A0, S.V_B0: pl.V_B0, S.L_p: pl.L_p,
        S.D_p: pl.D_p, S.beta_e: pl.beta_e, S.x_lim1: pl.x_lim1, S.x_lim2: pl.x_lim2,
        S.K_e: env.K_e, S.B_e: env.B_e, S.x_e: env.x_e, S.M_t: imp.M_t, S.B_t: imp.B_t,
        S.K_t: imp.K_t, S.k1: drc.k1, S.k2: drc.k2, S.k3: drc.k3, S.k3s2: drc.k3s2,
        S.eps3: drc.eps3, S.Gamma_K: 1.0 / params.adaptation.gain_K,
        S.Gamma_B: 1.0 / params.adaptation.gain_B,
    }


def _volumes_at(x, params):
    v = _values(params)
    return (float(pe.eq5_V1.subs(S.x_cyl, x).subs(v)), float(pe.eq5_V2.subs(S.x_cyl, x).subs(v)))


def _sup_d1(params: Params) -> float:
    """sup_t |d1(t)| of (39) with the file's coefficients over [0, max(t_final, 50/c)] (dense grid)."""
    d = params.disturbance
    T = max(params.run.t_final, 50.0 / d.c if d.c > 0 else params.run.t_final)
    tt = np.linspace(0.0, T, 400_001)
    return float(np.max(np.abs((d.a + d.b * np.exp(-d.c * (tt - d.t0))) * np.sin(d.omega * tt))))


def _fmt(x: float) -> str:
    return f"{x:.4g}"


def _consequence(ok: bool, if_ok: str, if_not: str) -> str:
    """The consequence text that matches the verdict's own boolean ``ok``."""
    return if_ok if ok else if_not


# =============================================================================== (1)-(8)


@_check("eq1-newton", [1], "Piston and load dynamics (1) follow from Newton's law on the two masses.")
def _eq1(params):
    cyl, load = sy.newton_balances()
    r_cyl = _res(pe.eq1_cyl.lhs - pe.eq1_cyl.rhs - cyl)
    r_load = _res(pe.eq1_load.lhs - pe.eq1_load.rhs - load)
    x_e = params.environment.x_e
    r_load_file = sp.simplify(r_load.subs(S.x_e, x_e))
    if r_cyl == 0 and r_load == 0:
        verdict, cons = "confirmed", "Holds for any environment position."
    elif r_cyl == 0 and r_load_file == 0:
        verdict = "confirmed"
        cons = (f"Holds for the file's x_e = {x_e:g} m; for x_e != 0 the load equation needs "
                "K_e (x_load - x_e), as (30) writes.")
    else:
        verdict, cons = "erratum", "The model used by every later step differs from (1)."
    return dict(verdict=verdict, printed=_tex(pe.eq1_cyl) + r",\quad " + _tex(pe.eq1_load),
                derived=_tex(sp.Eq(cyl, 0)) + r",\quad " + _tex(sp.Eq(load, 0)),
                evidence=f"residual printed - derived: piston {r_cyl}, load {r_load} "
                         f"(= {r_load_file} at the file's x_e)", consequence=cons)


@_check("eq2-gamma", [2], "F_1' = alpha w_p + beta xdot_cyl + varphi F_1 + gamma(x_cyl, xdot_cyl).")
def _eq2(params):
    H = sy.derive_hydraulics()
    g = sy.gamma_remainder(H.alpha, H.beta, H.varphi_equal_area)
    allowed = set(pe.eq2_gamma_arguments) | set(S.CONSTANTS) | {S.V1, S.V2, S.t}
    extra = sorted((g.free_symbols - allowed), key=str)
    v = _values(params)
    V1, V2 = _volumes_at(0.0, params)
    # size of gamma relative to varphi F_1 at x_cyl = 0, F_1 = 1 kN, P2 = 1 MPa
    gv = float(g.subs({S.F_1: 1e3, S.P2: 1e6, S.V1: V1, S.V2: V2}).subs(v))
    pv = float((H.varphi_equal_area * S.F_1).subs({S.F_1: 1e3, S.V1: V1, S.V2: V2}).subs(v))
    verdict = "erratum" if extra else "confirmed"
    return dict(erratum_only=True, 
        verdict=verdict, printed=_tex(pe.eq2_rate.rhs) + r",\ \gamma(x_{cyl},\dot{x}_{cyl})",
        derived=r"\gamma = " + _tex(g),
        evidence=(f"chamber continuity gives a remainder gamma that depends on {extra} "
                  f"(not only on x_cyl, xdot_cyl); it vanishes iff A1 = A2. At x_cyl = 0, "
                  f"F_1 = 1 kN, P_2 = 1 MPa: gamma = {_fmt(gv)} N/s vs varphi F_1 = {_fmt(pv)} N/s"
                  if extra else "remainder depends only on the printed arguments"),
        consequence="Harmless for the design: Remark 1 lumps gamma into d1, which needs a "
                    "pressure-dependent (bounded) d1.")


def _coef_check(printed, derived, name, params, unit):
    r = _res(printed - derived)
    V1, V2 = _volumes_at(0.0, params)
    v = _values(params)
    pv = float(printed.subs({S.V1: V1, S.V2: V2}).subs(v))
    dv = float(derived.subs({S.V1: V1, S.V2: V2}).subs(v))
    verdict = "confirmed" if r == 0 else "erratum"
    ev = (f"residual printed - derived = {r}; at x_cyl = 0 printed {name} = {_fmt(pv)}, "
          f"derived {_fmt(dv)} ({unit})")
    return verdict, ev, pv, dv


@_check("eq3-alpha", [3], "alpha = (V1/A1 + V2/A2) beta_e D_p.")
def _eq3(params):
    H = sy.derive_hydraulics()
    verdict, ev, pv, dv = _coef_check(pe.eq3_alpha, H.alpha, "alpha", params, "N/rad")
    return dict(erratum_only=True, extra={"printed_at_x0": pv, "derived_at_x0": dv}, verdict=verdict, printed=_tex(pe.eq3_alpha), derived=_tex(H.alpha), evidence=ev,
                consequence="DRC divides by alpha, so an exact alpha matters only through the "
                            "controller's model; the plant and the PID loops need the derived form.")


@_check("eq4-beta", [4], "beta = (A1^2/V1 + A2^2/V2) beta_e.")
def _eq4(params):
    H = sy.derive_hydraulics()
    verdict, ev, pv, dv = _coef_check(pe.eq4_beta, H.beta, "beta", params, "N/m")
    return dict(erratum_only=True, extra={"printed_at_x0": pv, "derived_at_x0": dv}, verdict=verdict, printed=_tex(pe.eq4_beta), derived=_tex(H.beta), evidence=ev,
                consequence="With the printed sign the piston motion would raise the force: the "
                            "hydraulic spring would be negative. DRC cancels beta, so it survives "
                            "if the controller uses the derived sign.")


@_check("eq5-varphi", [5], "varphi = (1/V1 + 1/V2) L_p beta_e.")
def _eq5(params):
    H = sy.derive_hydraulics()
    verdict, ev, pv, dv = _coef_check(pe.eq5_varphi, H.varphi_equal_area, "varphi", params, "1/s")
    ev += ("; the derived varphi is the leakage term divided by F_1 for A1 = A2; for A1 != A2 the "
           f"leakage is {H.leakage}, not proportional to F_1")
    return dict(erratum_only=True, extra={"printed_at_x0": pv, "derived_at_x0": dv}, verdict=verdict,
                printed=_tex(pe.eq5_varphi), derived=_tex(H.varphi_equal_area),
                evidence=ev, consequence="Leakage damps the force (varphi < 0); the printed "
                "sign would make the open-loop force dynamics unstable.")


@_check("eq6-stroke", [6], "The stroke |x_cyl| <= x_lim1 keeps both chamber volumes positive.")
def _eq6(params):
    lo, hi = (float(e.subs(_values(params))) for e in pe.eq6_x_cyl_range)
    V1lo, _ = _volumes_at(lo, params)
    _, V2hi = _volumes_at(hi, params)
    ok = V1lo > 0 and V2hi > 0
    assumed = [e.name for e in params.entries
               if e.section == "plant" and e.name in ("x_lim1", "x_lim2") and e.assumed]
    return dict(verdict="confirmed" if ok else "gap",
                printed=_tex(sp.And(sp.Le(pe.eq6_x_cyl_range[0], S.x_cyl),
                                    sp.Le(S.x_cyl, pe.eq6_x_cyl_range[1]))),
                derived=r"V_{A0} - A_1 x_{lim1} > 0,\ V_{B0} - A_2 x_{lim1} > 0",
                evidence=f"V1(-x_lim1) = {_fmt(V1lo)} m^3, V2(x_lim1) = {_fmt(V2hi)} m^3"
                         + (f"; {', '.join(assumed)} assumed by the parameter file (not in the paper)"
                            if assumed else ""),
                consequence="(3)-(5) stay finite over the stroke." if ok else
                "A chamber empties inside the stroke: (3)-(5) are singular.")


@_check("eq7-volume-range", [6, 7], "Ranges of V1, V2 over the stroke (7).")
def _eq7(params):
    lo, hi = pe.eq6_x_cyl_range
    V1 = [pe.eq5_V1.subs(S.x_cyl, x) for x in (lo, hi)]
    V2 = [pe.eq5_V2.subs(S.x_cyl, x) for x in (lo, hi)]
    # volumes are affine in x_cyl: extremes at the ends of the interval; A1, A2 > 0 order them
    derived = {"V_Amin": V1[0], "V_Amax": V1[1], "V_Bmin": V2[1], "V_Bmax": V2[0]}
    printed = {"V_Amin": pe.eq7_V_Amin, "V_Amax": pe.eq7_V_Amax, "V_Bmin": pe.eq7_V_Bmin,
               "V_Bmax": pe.eq7_V_Bmax}
    res = {k: _res(printed[k] - derived[k]) for k in printed}
    bad = [k for k, r in res.items() if r != 0]
    v = _values(params)
    diff = {k: float(res[k].subs(v)) for k in bad}
    return dict(erratum_only=True, verdict="erratum" if bad else "confirmed",
                printed=", ".join(f"{k} = {_tex(e)}" for k, e in printed.items()),
                derived=", ".join(f"{k} = {_tex(e)}" for k, e in derived.items()),
                evidence="residuals " + ", ".join(f"{k}: {r}" for k, r in res.items())
                         + (f"; at the file's values {diff} m^3" if bad else ""),
                consequence="Only a bound used nowhere else; no conclusion depends on it.")


@_check("eq8-states", [1, 8], "State equations (8) follow from (1) and (2).")
def _eq8(params):
    derived = sy.derive_state_equations()
    res = [_res(p - d) for p, d in zip(pe.eq8_rhs, derived)]
    model = set(S.CONSTANTS) | {S.x1, S.x2, S.x3, S.x4, S.x5, S.alpha, S.beta, S.varphi, S.d1,
                                S.w_p}
    undefined = sorted({s for p in pe.eq8_rhs for s in p.free_symbols} - model, key=str)
    fixed = []
    if undefined:
        # which model symbol makes the residual vanish?
        for u in undefined:
            for cand in sorted(model, key=str):
                if all(_zero(r.subs(u, cand)) for r in res):
                    fixed.append((u, cand))
                    break
    bad = [i + 1 for i, r in enumerate(res) if r != 0]
    return dict(erratum_only=True, verdict="erratum" if bad else "confirmed",
                printed=r"\dot{x}_3 = " + _tex(pe.eq8_rhs[2]),
                derived=r"\dot{x}_3 = " + _tex(derived[2]),
                evidence=f"rows with nonzero residual: {bad} ({[str(res[i - 1]) for i in bad]}); "
                         f"undefined symbols {undefined}; residual vanishes with "
                         f"{[(str(a), str(b)) for a, b in fixed]}",
                consequence="Notation only: B_load must be the environment damping B_e of (1).")


# =============================================================================== (9)-(17)


def _field():
    return sy.plant_field(S.w_p)


@_check("eq9-z2", [9], "z2 = z1' + k1 z1 = x4 - x4eq with x4eq = xdot_c - k1 z1.")
def _eq9(params):
    f = _field()
    z1 = pe.eq9_z1
    x4eq = pe.eq9_x4eq.subs(S.z1, z1)
    r1 = _res(sy.ddt(z1, f) + S.k1 * z1 - pe.eq9_z2.subs(pe.x_4eq, x4eq))
    ok = r1 == 0
    return dict(verdict="confirmed" if ok else "erratum", printed=_tex(pe.eq9_x4eq),
                derived=r"\dot{z}_1 + k_1 z_1 = " + _tex(sp.expand(sy.ddt(z1, f) + S.k1 * z1)),
                evidence=f"residual (z1' + k1 z1) - (x4 - x4eq) = {r1}",
                consequence=_consequence(
                    ok, "Step 1 of the backstepping design holds.",
                    "Step 1 fails as printed: z1' + k1 z1 is not x4 - x4eq, so z2 is not the "
                    "error variable the later steps assume."))


@_check("eq10-z2dot", [8, 9, 10], "Error dynamics of z2 (10).")
def _eq10(params):
    f = _field()
    x4eq = pe.eq9_x4eq.subs(S.z1, pe.eq9_z1)
    z2 = S.x4 - x4eq
    derived = sy.ddt(z2, f)
    printed = pe.eq10_z2dot.subs(pe.xdot_4eq, sy.ddt(x4eq, f))
    r = _res(printed - derived)
    ok = r == 0
    return dict(verdict="confirmed" if ok else "erratum", printed=_tex(pe.eq10_z2dot),
                derived=r"\dot{z}_2 = " + _tex(derived), evidence=f"residual = {r}",
                consequence=_consequence(
                    ok, "Step 2 starts from the right error dynamics.",
                    "Step 2 starts from error dynamics that (8) and (9) do not give."))


@_check("eq11-x5eq", [10, 11], "Virtual control (11) makes z2' depend on the errors only.")
def _eq11(params):
    printed_law = pe.eq11_x5eqa + pe.eq11_x5eqs1
    Bp = sy.derive_backstepping(pe.eq9_x4eq, printed_law, sp.Integer(0))
    x4eq, x5eq, extra = sy.minimal_laws()
    Bm = sy.derive_backstepping(x4eq, x5eq, extra)
    zs = {S.z1, S.z2, S.z3}
    leftover = sorted(Bp.zdot[1].free_symbols - zs - set(S.CONSTANTS) - {S.k1, S.k2}, key=str)
    ok = not leftover
    return dict(erratum_only=True, verdict="confirmed" if ok else "erratum", printed=_tex(printed_law),
                derived=r"x_{5eq} = " + _tex(x5eq) + r",\ \dot{z}_2 = " + _tex(Bm.zdot[1]),
                evidence=(f"under the printed law z2' still contains {leftover}: "
                          f"z2' = {Bp.zdot[1]}" if leftover else f"z2' = {Bp.zdot[1]}"),
                consequence="The printed law does not cancel the piston dynamics (it multiplies "
                            "them by m_cyl); the minimal consistent law does, with rate k2/m_cyl.")


@_check("eq12-z3dot", [8, 12], "Error dynamics of z3 (12).")
def _eq12(params):
    x5dot = sy.derive_state_equations()[4]
    derived = x5dot - pe.xdot_5eq
    r = _res(pe.eq12_z3dot - derived)
    undefined = sorted(pe.eq12_z3dot.free_symbols - (derived.free_symbols | {S.x_v}) |
                       (pe.eq12_z3dot.free_symbols & {S.x_v}), key=str)
    return dict(erratum_only=True, verdict="confirmed" if r == 0 else "erratum", printed=_tex(pe.eq12_z3dot),
                derived=r"\dot{z}_3 = " + _tex(derived),
                evidence=f"residual printed - derived = {r}; symbols not in the model: {undefined}",
                consequence="Typo: x_v stands for x4 = xdot_cyl; (13) compensates beta x4.")


@_check("eq13-law", [12, 13], "Law (13) gives z3' = -k3 z3 + w_s2 + d1.")
def _eq13(params):
    x4eq, x5eq, extra = sy.minimal_laws()
    B = sy.derive_backstepping(x4eq, x5eq, extra)
    target = pe.eq13_w_s1 + pe.eq13_w_s2 + S.d1
    r = _res(B.zdot[2] - target)
    ok = r == 0
    return dict(verdict="confirmed" if ok else "erratum",
                printed=r"w_p = \frac{w_a + w_{s1} + w_{s2}}{\alpha},\ w_a = " + _tex(pe.eq13_w_a),
                derived=r"\dot{z}_3 = " + _tex(B.zdot[2]),
                evidence=f"z3' under (13) with (12) read as x_v = x4, minus (w_s1 + w_s2 + d1): {r}",
                consequence=_consequence(
                    ok, "(13) cancels the model terms exactly when the controller's alpha, beta, "
                        "varphi equal the plant's; the rest is in d1.",
                    "(13) leaves model terms in z3' (the residual above), so z3' is not "
                    "-k3 z3 + w_s2 + d1."))


@_check("eq14-conditions", [13, 14], "Robust conditions (14) on the robust term.")
def _eq14(params):
    x4eq, x5eq, extra = sy.minimal_laws()
    B = sy.derive_backstepping(x4eq, x5eq, extra)
    # robust part of z3 z3': everything except the stabilising -k3 z3^2
    robust = sp.expand(S.z3 * B.zdot[2] + S.k3 * S.z3**2)
    derived_i = S.z3 * (S.w_s2 + S.d1)
    r_i = _res(pe.eq14_i.lhs - robust)
    r_i_form = _res(robust - derived_i.subs(S.w_s2, pe.eq13_w_s2))
    derived_ii = S.z3 * S.w_s2
    r_ii = _res(pe.eq14_ii.lhs - derived_ii.subs(S.w_s2, pe.eq13_w_s2))
    # can the printed (ii) hold for every z3? only if it holds at z3 = +1 and z3 = -1
    sol = sp.solve([pe.eq14_ii.lhs.subs(S.z3, 1), pe.eq14_ii.lhs.subs(S.z3, -1)], S.k3s2,
                   dict=True)
    ok = r_i == 0 and r_ii == 0
    return dict(erratum_only=True, verdict="confirmed" if ok else "erratum",
                printed=r"(i)\ " + _tex(pe.eq14_i) + r",\ (ii)\ " + _tex(pe.eq14_ii),
                derived=r"(i)\ z_3 (w_{s2} + d_1) \leq \epsilon_3,\ (ii)\ z_3 w_{s2} \leq 0",
                evidence=(f"robust part of z3 z3' is {robust} (= z3 (w_s2 + d1): residual "
                          f"{r_i_form}); printed (i) minus it: {r_i}; printed (ii) minus z3 w_s2: "
                          f"{r_ii}; printed (ii) holds for both signs of z3 only for {sol}"),
                consequence="(14) puts the gain k3s2 where the control term w_s2 belongs and "
                            "-d1 for +d1; with the standard conditions the argument works.")


@_check("eq15-V3", [15], "V3 (15) is positive definite in (z1, z2, z3).")
def _eq15(params):
    z = (S.z1, S.z2, S.z3)
    Hs = sp.hessian(pe.eq15_V3, z)
    ev = [sp.simplify(e) for e in Hs.eigenvals(multiple=True)]
    ok = all(e.is_positive for e in ev) and _zero(pe.eq15_V3.subs({zi: 0 for zi in z}))
    return dict(verdict="confirmed" if ok else "erratum", printed=_tex(pe.eq15_V3),
                derived=r"\nabla^2 V_3 = " + _tex(Hs),
                evidence=f"Hessian eigenvalues {ev}, V3(0) = 0",
                consequence=_consequence(
                    ok, "Positive definite (its units are mixed: see units-eq15).",
                    "V3 is not positive definite, so it cannot serve as the Lyapunov function "
                    "of Proposition 1."))


def _V3dot_versions():
    x4eq, x5eq, extra = sy.minimal_laws()
    Bm = sy.derive_backstepping(x4eq, x5eq, extra)
    x4c, x5c, exc = sy.corrected_laws()
    Bc = sy.derive_backstepping(x4c, x5c, exc)
    return Bm, Bc


@_check("eq16-cross-terms", [9, 11, 13, 15, 16],
        "V3' along (9)-(13) equals -k1 z1^2 - k2 z2^2 - k3 z3^2 + z3 (k3s2 - d1) (16).")
def _eq16_cross(params):
    Bm, Bc = _V3dot_versions()
    r = _res(Bm.V3dot - pe.eq16_line1)
    P = sp.Poly(sp.expand(r), S.z1, S.z2, S.z3)
    cross = {str(m): P.coeff_monomial(m) for m in (S.z1 * S.z2, S.z2 * S.z3, S.z1 * S.z3)}
    cross = {k: c for k, c in cross.items() if c != 0}
    gains = sy.cross_term_cancelling_gains()
    verdict = "gap" if cross else ("confirmed" if r == 0 else "erratum")
    return dict(verdict=verdict, printed=_tex(pe.eq16_line1),
                derived=r"\dot{V}_3 = " + _tex(Bm.V3dot),
                evidence=(f"V3' (every term kept, (11) read dimensionally consistently) minus "
                          f"(16): {sp.expand(r)}; cross terms dropped by (16): {cross}. They cancel "
                          f"iff x5eq gets -c1 z1 and the w_p numerator -c3 z2 with c1 = "
                          f"{gains['c1']}, c3 = {gains['c3']} (for weights w_i in V: c1 = "
                          f"{gains['c1_w']}, c3 = {gains['c3_w']})"),
                consequence=(
                    "(16) follows from the laws as printed; Proposition 1's argument goes through."
                    if verdict == "confirmed" else
                    ("The printed proof does not establish (16): it drops the cross terms. "
                     if verdict == "gap" else
                     "(16) differs from V3' beyond the cross terms (residual above). ")
                    + "With the cancelling terms added (the standard backstepping law) V3' = "
                    + str(Bc.V3dot) + "."))


@_check("eq16-robust-term", [13, 14, 16],
        "The remaining terms of (16): -k2 z2^2 and the robust term z3 (k3s2 - d1).")
def _eq16_robust(params):
    _, Bc = _V3dot_versions()
    r = _res(Bc.V3dot - pe.eq16_line1)
    derived = (-S.k1 * S.z1**2 - S.k2 / S.m_cyl * S.z2**2 - S.k3 * S.z3**2
               + S.z3 * (S.w_s2 + S.d1))
    r_form = _res(Bc.V3dot - derived.subs(S.w_s2, pe.eq13_w_s2))
    return dict(erratum_only=True, verdict="confirmed" if r == 0 else "erratum", printed=_tex(pe.eq16_line1),
                derived=r"\dot{V}_3 = " + _tex(derived),
                evidence=f"V3' under the corrected laws minus (16): {sp.expand(r)} "
                         f"(minus the derived form: {r_form})",
                consequence="The z2 rate is k2/m_cyl (k2 is a damping in N s/m) and the robust "
                            "term is z3 (w_s2 + d1).")


@_check("eq16-lambda", [16, 17], "The decay rate of (16)-(17) is lambda = min{k1, k2, k3}.")
def _eq16_lambda(params):
    v = _values(params)
    lam_p = float(pe.eq17_lambda.subs(v))
    rates = (S.k1, S.k2 / S.m_cyl, S.k3)
    lam_d_expr = sp.Min(*rates)
    lam_d = float(lam_d_expr.subs(v))
    # line 2 -> line 3 with the printed lambda, at the file's gains: sum (k_i - lam) z_i^2 >= 0
    coeffs_p = [float((k - pe.eq17_lambda).subs(v)) for k in (S.k1, S.k2, S.k3)]
    coeffs_d = [float((k - lam_d_expr).subs(v)) for k in rates]
    step_ok = min(coeffs_p) >= 0
    same = _zero(pe.eq17_lambda - lam_d_expr)
    verdict = "confirmed" if (same and step_ok) else "erratum"
    return dict(verdict=verdict, printed=r"\lambda = " + _tex(pe.eq17_lambda),
                derived=r"\lambda = " + _tex(lam_d_expr),
                evidence=f"at the file's gains printed lambda = {_fmt(lam_p)}, derived "
                         f"{_fmt(lam_d)} 1/s; k_i - lambda (printed) = {coeffs_p}, with the "
                         f"derived rates {coeffs_d}",
                consequence=(
                    "The printed lambda is the derived rate; the bound holds." if verdict ==
                    "confirmed" else
                    ("The numbers agree for the file's gains (the same rate is the smallest); "
                     "the bound holds with the derived lambda." if abs(lam_p - lam_d) <=
                     1e-12 * max(1.0, lam_d) and step_ok else
                     "The printed lambda overstates the convergence rate at the file's gains.")))


@_check("eq17-bound", [16, 17], "V3' <= -2 lambda V3 + eps3 implies the bound (17).")
def _eq17(params):
    ode, ic = sy.comparison_bound_residual(pe.eq17_bound)
    ok = ode == 0 and ic == 0
    return dict(verdict="confirmed" if ok else "erratum", printed=r"V_3 \leq " + _tex(pe.eq17_bound),
                derived=r"W' = -2\lambda W + \epsilon_3,\ W(0) = V_3(0)",
                evidence=f"residual of W' + 2 lambda W - eps3: {ode}; W(0) - V3(0): {ic}",
                consequence=_consequence(
                    ok, "The comparison lemma gives (17) from the second line of (16).",
                    "(17) is not the solution of the comparison equation: the bound does not "
                    "follow from (16)."))


@_check("prop1", [9, 13, 15, 16, 17],
        "Proposition 1: the DRC loop achieves x_cyl ~ x_c (ultimately bounded z1).")
def _prop1(params):
    Bm, Bc = _V3dot_versions()
    v = _values(params)
    z = (S.z1, S.z2, S.z3)
    out = {}
    for tag, B in (("minimal", Bm), ("corrected", Bc)):
        A = sp.Matrix(3, 3, lambda i, j: sp.diff(B.zdot[i], z[j]))
        eig = np.linalg.eigvals(np.array(A.subs(v), dtype=float))
        out[tag] = (A, eig)
    stable = {k: bool(np.all(e.real < 0)) for k, (A, e) in out.items()}
    printed_closes = _zero(Bm.V3dot - pe.eq16_line1)
    h = _sup_d1(params)
    z1_bound = _cascade_l1_bound(np.array(out["minimal"][0].subs(v), dtype=float), h) \
        if stable["minimal"] else float("inf")
    mm = sy.bulk_modulus_mismatch()
    rho = params.plant.beta_e / params.controller.beta_e
    if printed_closes:
        verdict = "confirmed"
    elif stable["minimal"] or stable["corrected"]:
        verdict = "gap"
    else:
        verdict = "erratum"
    extra = {"eig_minimal": [[float(e.real), float(e.imag)] for e in out["minimal"][1]],
             "eig_corrected": [[float(e.real), float(e.imag)] for e in out["corrected"][1]],
             "sup_d1": h, "z1_ultimate_bound_m": float(z1_bound), "rho": rho}
    ev = ("(16) follows from the laws. " if printed_closes else
          "(16) does not follow from the laws (eq16-cross-terms). ")
    ev += (f"The z-dynamics are linear; eigenvalues at the file's gains: printed laws read "
           f"consistently {np.round(out['minimal'][1], 3).tolist()}, with cancellation terms "
           f"{np.round(out['corrected'][1], 3).tolist()}. ")
    if stable["minimal"]:
        ev += (f"With sup|d1| = {_fmt(h)} N/s, |z1| <= {_fmt(z1_bound)} m ultimately (L1 norm "
               f"of the d1 -> z1 impulse response). ")
    ev += (f"With the controller's beta_e = plant's / rho (rho = {_fmt(rho)} in the file), z3' = "
           f"-rho (k3 + k3s2) z3 + d1 + (rho - 1) xdot_5eq (residual {mm['residual']}): the "
           f"mismatch adds {_fmt(rho - 1)} xdot_5eq to d1, which (39) does not bound")
    if stable["minimal"] and printed_closes:
        cons = ("The printed Lyapunov argument proves it, and at the file's gains the error "
                "cascade is exponentially stable with z1 ultimately small.")
    elif stable["minimal"]:
        cons = ("The conclusion survives at the file's gains: the error cascade is exponentially "
                "stable and z1 is ultimately small; but the printed Lyapunov argument and the "
                "robust gain (36) do not prove it.")
    elif printed_closes:
        cons = ("(16) follows from the laws, but at the file's gains the error dynamics are "
                "unstable.")
    elif stable["corrected"]:
        cons = "At the file's gains the conclusion needs the cross-term cancelling laws."
    else:
        cons = ("At the file's gains the error dynamics are unstable under every reading of the "
                "laws: Proposition 1 fails.")
    return dict(extra=extra, verdict=verdict, printed=r"x_{cyl} \approx x_c",
                derived=r"\dot{z} = A z + (0, 0, d_1)^T,\ A = " + _tex(out["minimal"][0]),
                evidence=ev, consequence=cons)


def _cascade_l1_bound(A: np.ndarray, h: float) -> float:
    """h times the L1 norm of the impulse response d1 -> z1 of the stable ``z' = A z + e3 d1``."""
    from scipy.linalg import expm
    rate = float(min(-np.linalg.eigvals(A).real))
    tt = np.linspace(0.0, 20.0 / rate, 4001)
    dt = tt[1] - tt[0]
    M = expm(A * dt)
    xcur, acc = np.array([0.0, 0.0, 1.0]), 0.0
    for _ in tt:
        acc += abs(xcur[0]) * dt
        xcur = M @ xcur
    return h * acc


@_check("eq36-k3s2", [14, 36], "k3s2 = -1/(4 eps3) is a positive robust gain meeting (14).")
def _eq36(params):
    arc = sy.arc_gain_requirement()
    k_pr = pe.eq36_k3s2
    h2 = sp.Symbol("h2")
    sol = sp.solve(sp.Eq(arc["kappa_min"].subs(S.h_d**2, h2), k_pr), h2)
    v = _values(params)
    h = _sup_d1(params)
    kappa_min = float(arc["kappa_min"].subs({S.h_d: h, S.eps3: params.drc.eps3}))
    k_val = float(k_pr.subs(v))          # the printed rule (36) at the file's eps3
    meets_ii = k_val >= 0
    meets_i = k_val >= kappa_min
    k_file = params.drc.k3s2             # the gain the parameter file uses
    file_ok = k_file >= kappa_min
    return dict(extra={"k3s2_printed_rule": k_val, "k3s2_file": k_file,
                       "k3s2_required_min": kappa_min, "sup_d1": h},
                verdict="confirmed" if (meets_i and meets_ii) else "erratum",
                printed=r"k_{3s2} = " + _tex(k_pr),
                derived=r"k_{3s2} \geq " + _tex(arc["kappa_min"]) + r",\ h \geq \max_t |d_1|",
                evidence=(f"worst case of z3(-kappa z3 + d1) over z3, |d1| <= h is "
                          f"{arc['worst']}; the printed gain equals h^2/(4 eps3) only for h^2 = "
                          f"{sol}; the printed rule at the file's eps3 = {params.drc.eps3:g} gives "
                          f"k3s2 = {_fmt(k_val)} 1/s"
                          + (" (negative: (ii) fails)" if not meets_ii else "")
                          + f", required >= {_fmt(kappa_min)} 1/s for sup|d1| = {_fmt(h)} N/s"),
                consequence=(_consequence(meets_i and meets_ii,
                                          "The printed rule meets (14). ",
                                          "The printed rule does not meet (14). ")
                             + f"With the file's gain k3s2 = {_fmt(k_file)} 1/s the z3 rate is "
                             f"k3 + k3s2 = {_fmt(params.drc.k3 + k_file)} 1/s"
                             + ((" > 0, so z3 stays bounded, "
                                 + ("and (14) holds." if file_ok else
                                    "but (14) and the bound eps3 of (16)-(17) are not achieved."))
                                if params.drc.k3 + k_file > 0 else
                                " <= 0, so z3 is not stabilised.")))


@_check("eq36-values", [35, 36], "The parameter file's impedance and DRC gains are the printed (35), (36).")
def _eq36_values(params):
    printed = dict(zip(("M_t", "B_t", "K_t"), sp.Poly(pe.eq35_Z_t, S.s).all_coeffs()))
    printed.update({k: v for k, v in pe.eq36_gains.items()})
    file = dict(M_t=params.impedance.M_t, B_t=params.impedance.B_t, K_t=params.impedance.K_t,
                k1=params.drc.k1, k2=params.drc.k2, k3=params.drc.k3, eps3=params.drc.eps3)
    diff = {k: (float(printed[k]), file[k]) for k in printed
            if not math.isclose(float(printed[k]), file[k], rel_tol=1e-12)}
    k3s2_pr = float(pe.eq36_k3s2.subs(S.eps3, printed["eps3"]))
    if not math.isclose(k3s2_pr, params.drc.k3s2, rel_tol=1e-12):
        diff["k3s2"] = (k3s2_pr, params.drc.k3s2)
    return dict(verdict="confirmed" if not diff else "untestable",
                printed=_tex(pe.eq35_Z_t), derived=", ".join(f"{k} = {v:g}" for k, v in file.items()),
                evidence="parameter file reproduces (35), (36)" if not diff else
                f"parameter file differs from the printed values: {diff}",
                consequence="The simulation and frequency checks use the paper's gains."
                if not diff else "Results are for the file's gains, not the paper's.")


# =============================================================================== (18)-(24)


@_check("eq18-28-29-static", [18, 28, 29],
        "x_r = x_e + F_r/K_es with K_es = K_e K_s/(K_e + K_s) gives F_s = F_r at rest.")
def _eq18(params):
    # static equilibrium of the load (1)/(30) with x_cyl = x_c
    xl = sp.solve(sp.Eq(S.K_s * (S.x_c - S.x_load), S.K_e * (S.x_load - S.x_e)), S.x_load)[0]
    Fs = sp.factor(S.K_s * (S.x_c - xl))
    K_es_d = sp.factor(sp.diff(Fs, S.x_c))
    x_r_d = sp.solve(sp.Eq(Fs, S.F_r), S.x_c)[0]
    r29 = _res(pe.eq29_K_es - K_es_d)
    r28 = _res(pe.eq28_x_r.subs(S.K_es, pe.eq29_K_es) - x_r_d)
    r18 = _res(pe.eq18_x_r.subs(S.K_es, pe.eq29_K_es) - x_r_d)
    ok = r18 == 0 and r28 == 0 and r29 == 0
    return dict(verdict="confirmed" if ok else "erratum",
                printed=_tex(sp.Eq(S.x_r, pe.eq28_x_r)) + r",\ " + _tex(sp.Eq(S.K_es, pe.eq29_K_es)),
                derived=r"F_s = " + _tex(Fs) + r",\ x_r = " + _tex(x_r_d),
                evidence=f"residuals (18): {r18}, (28): {r28}, (29): {r29}; at the file's values "
                         f"K_es = {_fmt(params.K_es)} N/m",
                consequence=_consequence(
                    ok, "The reference is right when K_es is known; with estimates it uses "
                        "K_es_hat, so its accuracy rests on Proposition 2.",
                    "The printed reference does not give F_s = F_r at rest (residuals above): "
                    "the steady force is off even with exact K_e."))


@_check("eq19-21-error", [19, 20, 21], "Estimation error (20) and its regressor form (21).")
def _eq19(params):
    A = sy.derive_adaptation()
    r19 = _res(pe.eq19_F_e_hat - (A.F_e_tilde + A.F_e_true))
    r20 = _res(pe.eq20_rhs - A.F_e_tilde)
    r21 = _res(pe.eq21_F_e_tilde - pe.eq20_rhs)
    rphi = sp.simplify(pe.eq21_phi - A.phi)
    ok = r19 == 0 and r20 == 0 and r21 == 0 and all(x == 0 for x in rphi)
    return dict(verdict="confirmed" if ok else "erratum", printed=_tex(pe.eq20_rhs),
                derived=r"\tilde{F}_e = " + _tex(A.F_e_tilde) + r",\ \phi = " + _tex(A.phi),
                evidence=f"residuals (19): {r19}, (20): {r20}, (21) vs (20): {r21}, phi: {list(rphi)}",
                consequence=_consequence(
                    ok, "Holds with F_e the spring-damper force K_e (x_load - x_e) + B_e "
                        "xdot_load (not the F_e of (30)).",
                    "The printed estimation error or regressor does not follow from (19): the "
                    "adaptive law (22) built on it is not a gradient law."))


@_check("eq22-gradient", [21, 22], "Adaptive law (22) is the gradient law for F_e_tilde^2/2.")
def _eq22(params):
    A = sy.derive_adaptation()
    r = sp.simplify(pe.eq22_theta_tilde_dot - A.theta_tilde_dot)
    ok = all(x == 0 for x in r)
    return dict(verdict="confirmed" if ok else "erratum",
                printed=r"\dot{\tilde{\theta}} = -\Gamma^{-1}\phi\tilde{F}_e",
                derived=r"\dot{\hat{\theta}} = " + _tex(A.theta_tilde_dot),
                evidence=f"residual {list(r)}",
                consequence=_consequence(
                    ok, "Implementable with the measured F_e (theta constant, so "
                        "theta_tilde' = theta_hat').",
                    "The printed law is not the gradient law: (24) does not follow from it."))


@_check("eq23-V", [23], "V = theta_tilde^T Gamma theta_tilde is positive definite.")
def _eq23(params):
    Q = sy.quadratic_form_matrix(pe.eq23_V)
    ev = [sp.simplify(e) for e in Q.eigenvals(multiple=True)]
    num = [float(e.subs(_values(params))) for e in ev]
    ok = all(e.is_positive for e in ev)
    return dict(verdict="confirmed" if ok else "erratum", printed=_tex(pe.eq23_V),
                derived=r"Q = " + _tex(Q), evidence=f"eigenvalues {ev} (= {num} at the file's Gamma)",
                consequence=_consequence(
                    ok, "Positive definite for any positive diagonal Gamma.",
                    "V is not positive definite: it cannot serve as Proposition 2's Lyapunov "
                    "function."))


@_check("eq24-Vdot", [22, 23, 24], "V' = 2 theta_tilde^T Gamma theta_tilde' = -2 theta_tilde^T phi phi^T theta_tilde < 0.")
def _eq24(params):
    A = sy.derive_adaptation()
    r_mid = _res(pe.eq24_middle - A.Vdot)
    r_rhs = _res(pe.eq24_rhs - A.Vdot)
    Q = sy.quadratic_form_matrix(pe.eq24_rhs)
    det = sp.simplify(Q.det())
    ev = [sp.simplify(e) for e in Q.eigenvals(multiple=True)]
    strict = isinstance(pe.eq24_relation, sp.StrictLessThan)
    negdef = det != 0 and all(sp.simplify(e).is_negative for e in ev)
    ok = r_mid == 0 and r_rhs == 0 and (negdef or not strict)
    return dict(erratum_only=True, verdict="confirmed" if ok else "erratum",
                printed=_tex(pe.eq24_rhs) + " < 0",
                derived=r"\dot{V} = " + _tex(A.Vdot) + r" \leq 0",
                evidence=f"middle - derived V': {r_mid}; right side - derived: {r_rhs}; quadratic "
                         f"form matrix {Q.tolist()} has det {det} and eigenvalues {ev}: negative "
                         "semidefinite, zero for theta_tilde orthogonal to phi",
                consequence="V' <= 0 gives bounded estimates, not convergence.")


@_check("prop2", [21, 22, 24], "Proposition 2: if F_e is persistently exciting, K_e_hat -> K_e and B_e_hat -> B_e.")
def _prop2(params):
    A = sy.derive_adaptation()
    pe_sig = pe.prop2_pe_signal
    same = pe_sig.shape == A.phi.shape and all(_zero(a - b) for a, b in zip(pe_sig, A.phi))
    # the regressor along the quasi-static reference response: phi = (F_r/K_e, F_r'/K_e)
    from .model.reference import force_reference
    ref, K_e = params.reference, params.environment.K_e
    t_end = ref.t_start + ref.t_rise

    def gram_min(t0, t1):
        tt = np.linspace(t0, t1, 2001)
        Fr = force_reference(tt, ref, order=1)
        phi = np.vstack([Fr[0] / K_e, Fr[1] / K_e])
        G = (phi @ phi.T) * (tt[1] - tt[0])
        w = np.linalg.eigvalsh(G)
        return float(w[0]), float(w[-1])

    ramp = gram_min(ref.t_start, t_end)
    hold = gram_min(t_end, max(params.run.t_final, t_end + 1.0))
    return dict(erratum_only=True, extra={"gramian_eig_ramp": list(ramp), "gramian_eig_hold": list(hold)},
                verdict="confirmed" if same else "gap",
                printed=r"\mathrm{PE\ of}\ " + _tex(pe_sig),
                derived=r"\mathrm{PE\ of}\ \phi = " + _tex(A.phi),
                evidence=(f"V' = -2 (phi^T theta_tilde)^2 is only semidefinite (eq24-Vdot): "
                          f"convergence needs PE of the regressor phi, not of the scalar F_e. "
                          f"Along the quasi-static response to the file's reference the Gramian of "
                          f"phi has eigenvalues (min, max) ({_fmt(ramp[0])}, {_fmt(ramp[1])}) over "
                          f"the ramp and ({_fmt(hold[0])}, {_fmt(hold[1])}) over the hold"
                          + (": after the ramp B_e is not excited" if hold[0] <= 1e-12 * hold[1]
                             else "")),
                consequence="Estimates converge only while phi is PE (during the ramp); with a "
                            "constant F_r, B_e_hat stops where the ramp left it.")


# =============================================================================== (25)-(35)


@_check("eq25-27-impedance", [25, 26, 27], "Target impedance (26) is a stable mass-spring-damper.")
def _eq26(params):
    coeffs = sp.Poly(pe.eq26_Z_t, S.s).all_coeffs()
    vals = [float(c.subs(_values(params))) for c in coeffs]
    roots = np.roots(vals)
    ok = all(c > 0 for c in vals)
    zeta = vals[1] / (2 * math.sqrt(vals[0] * vals[2])) if ok else float("nan")
    return dict(verdict="confirmed" if ok else "erratum", printed=_tex(pe.eq26_x_p),
                derived=r"\frac{X_p}{E} = \frac{1}{" + _tex(pe.eq26_Z_t) + "}",
                evidence=f"coefficients at the file's values {vals}, poles {np.round(roots, 4).tolist()}, "
                         f"damping ratio {_fmt(zeta)}",
                consequence=_consequence(
                    ok, "The outer loop filter is stable; (25) and (27) are definitions.",
                    "The target impedance has a non-positive coefficient at the file's values: "
                    "the outer loop filter 1/Z_t is not stable."))


@_check("eq30-forces", [19, 30], "Spring and contact forces (30).")
def _eq30(params):
    A = sy.derive_adaptation()
    model = {S.x_cyl, S.x_load, S.x_e, S.K_s, S.K_e}
    undefined = sorted(pe.eq30_F_s.free_symbols - model, key=str)
    Fs = pe.eq30_F_s.subs({u: S.x_cyl for u in undefined})
    _, load = sy.newton_balances()
    bal = _res((pe.eq30_balance.lhs - pe.eq30_balance.rhs).subs({S.F_s: Fs, S.F_e: pe.eq30_F_e})
               + load)
    r_fe = _res(pe.eq30_F_e - A.F_e_true)
    ok = not undefined and r_fe == 0 and bal == 0
    return dict(erratum_only=True, verdict="confirmed" if ok else "erratum",
                printed=r"F_s = " + _tex(pe.eq30_F_s) + r",\ F_e = " + _tex(pe.eq30_F_e),
                derived=r"F_s = K_s (x_{cyl} - x_{load}),\ F_e = " + _tex(A.F_e_true),
                evidence=f"undefined symbols {undefined} (read as x_cyl); third line vs load "
                         f"dynamics (1): residual {bal}; F_e of (30) minus the F_e of (20): {r_fe}",
                consequence="With x_m = x_cyl the load balance is right; (30)'s F_e omits the "
                            "damper force that (19)-(20) include, so two different F_e are used.")


def _printed_laplace(expr):
    """Printed (31)-(33) with the placeholders Z_e, Z_t expanded and K_s(s) read as K_s."""
    return (expr.subs({pe.Z_e_placeholder: pe.eq31_Z_e, pe.Z_t_placeholder: pe.eq26_Z_t})
            .subs(pe.K_s_of_s, S.K_s))


@_check("eq31-Fs", [1, 30, 31], "F_s(s) = Z_e K_s/(Z_e + K_s) X_c + K_s K_e/(Z_e + K_s) X_e.")
def _eq31(params):
    L = sy.derive_impedance_loop()
    printed = _printed_laplace(pe.eq31_F_s)
    notes = []
    if S.k_e in printed.free_symbols:
        notes.append("Z_e prints k_e for K_e")
    if pe.eq31_F_s.has(pe.K_s_of_s):
        notes.append("K_s(s) read as the constant K_s")
    printed = printed.subs(S.k_e, S.K_e)
    r = _res(printed - L.F_s)
    return dict(erratum_only=True, verdict="confirmed" if r == 0 else "erratum", printed=_tex(pe.eq31_F_s),
                derived=r"F_s(s) = " + _tex(L.F_s),
                evidence=f"residual printed - derived = {r}; " + "; ".join(notes),
                consequence="The X_e term has the wrong sign; it propagates to (32)-(34).")


@_check("eq32-E", [25, 27, 31, 32], "E(s) = F_r - F_s with X_c = X_r + X_p (32).")
def _eq32(params):
    L = sy.derive_impedance_loop()
    printed = _printed_laplace(pe.eq32_E).subs(S.k_e, S.K_e)
    derived = S.F_r - L.F_s.subs(S.X_c, S.X_r + S.X_p)
    from_31 = S.F_r - _printed_laplace(pe.eq31_F_s).subs(S.k_e, S.K_e).subs(S.X_c, S.X_r + S.X_p)
    r = _res(printed - derived)
    r31 = _res(printed - from_31)
    return dict(erratum_only=True, verdict="confirmed" if r == 0 else "erratum", printed=_tex(pe.eq32_E),
                derived=r"E(s) = " + _tex(derived),
                evidence=f"residual vs derivation: {r}; vs the printed (31): {r31}",
                consequence="Consistent with the printed (31), so it inherits its sign error.")


@_check("eq33-E", [26, 32, 33], "Closed-loop force error (33).")
def _eq33(params):
    L = sy.derive_impedance_loop()
    printed = _printed_laplace(pe.eq33_E).subs(S.k_e, S.K_e)
    r = _res(printed - L.E)
    return dict(erratum_only=True, verdict="confirmed" if r == 0 else "erratum", printed=_tex(pe.eq33_E),
                derived=r"E(s) = " + _tex(L.E),
                evidence=f"residual printed - derived = {r}",
                consequence="Only the sign of the X_e term differs; the loop dynamics are right.")


@_check("eq33-char-poly", [26, 33], "The loop's characteristic polynomial Z_t Z_e + K_s (Z_t + Z_e) is Hurwitz.")
def _eq33_poly(params):
    L = sy.derive_impedance_loop()
    printed_den = sp.fraction(sp.cancel(sp.together(
        pe.eq33_E.subs({pe.Z_e_placeholder: L.Z_e, pe.Z_t_placeholder: L.Z_t}).subs(pe.K_s_of_s, S.K_s)
        .subs({S.F_r: 1, S.X_r: 0, S.X_e: 0}))))[1]
    derived_den = sp.fraction(sp.cancel(sp.together(L.E.subs({S.F_r: 1, S.X_r: 0, S.X_e: 0}))))[1]
    ratio = sp.cancel(sp.expand(printed_den) / sp.expand(derived_den))
    same = ratio.free_symbols.isdisjoint({S.s})
    square, rem, cert = sy.hurwitz_delta3_certificate()
    cond = sy.routh_hurwitz_conditions()
    coeff_pos = all(sy.has_positive_coefficients(cond[k]) for k in ("a4", "a3", "a2", "a1", "a0",
                                                                      "hurwitz_2"))
    env, imp = params.environment, params.impedance
    num = sy.routh_conditions_numeric(env.K_e, env.B_e, imp.M_t, imp.B_t, imp.K_t,
                                      params.plant.K_s, params.plant.m_load)
    num_r = sy.routh_conditions_numeric(env.K_e_rigid, env.B_e_rigid, imp.M_t, imp.B_t, imp.K_t,
                                        params.plant.K_s, params.plant.m_load)
    ok = same and cert and coeff_pos and all(v > 0 for v in num.values())
    return dict(extra={"routh_adaptive": num, "routh_rigid": num_r},
                verdict="confirmed" if ok else "gap",
                printed=r"Z_t Z_e + K_s (Z_t + Z_e)",
                derived=_tex(sy.ideal_loop_polynomial().as_expr()),
                evidence=(f"denominator of the printed (33) / derived: {ratio}; coefficients and "
                          f"Delta_2 have only positive terms: {coeff_pos}; Delta_3 = "
                          f"{square} + (positive terms): {cert}. At the file's values "
                          f"{ {k: float(f'{v:.4g}') for k, v in num.items()} }; rigid case all > 0: "
                          f"{all(v > 0 for v in num_r.values())}"),
                consequence=_consequence(
                    ok, "The ideal loop (x_cyl = x_c) is stable for every positive K_e, B_e, "
                        "M_t, B_t, K_t, K_s, m_load: a fact the proof of Theorem 1 needs "
                        "(final-value theorem) but does not state.",
                    "Stability of the ideal loop is not established for all positive parameters "
                    "(or the printed denominator is not the derived one), so the final-value "
                    "theorem in Theorem 1's proof is not justified."))


@_check("eq34-ess", [33, 34], "e_ss = K_t/(K_t + K_es) (F_r - K_es x_r - K_es x_e).")
def _eq34(params):
    L = sy.derive_impedance_loop()
    derived = L.e_ss.subs({S.X_r: S.x_r, S.X_e: S.x_e})
    printed = pe.eq34_e_ss.subs(S.K_es, pe.eq29_K_es)
    r = _res(printed - derived)
    K_es = S.K_es
    compact = K_es * 0 + S.K_t / (S.K_t + K_es) * (S.F_r - K_es * S.x_r + K_es * S.x_e)
    return dict(erratum_only=True, verdict="confirmed" if r == 0 else "erratum", printed=_tex(pe.eq34_e_ss),
                derived=r"e_{ss} = " + _tex(compact),
                evidence=f"residual printed - derived (K_es from (29)) = {r}",
                consequence="The x_e term has the wrong sign.")


@_check("theorem1", [27, 28, 33, 34], "Theorem 1: with (27) and (28), e_ss -> 0.")
def _theorem1(params):
    L = sy.derive_impedance_loop()
    sub28 = {S.x_r: pe.eq28_x_r}
    printed = sp.simplify(pe.eq34_e_ss.subs(sub28))
    derived = L.e_ss_under_28
    _, _, cert = sy.hurwitz_delta3_certificate()
    x_e = params.environment.x_e
    printed_file = float(printed.subs({S.K_es: params.K_es, S.K_t: params.impedance.K_t,
                                       S.x_e: x_e, S.F_r: params.reference.F_max}))
    Khat = sp.Symbol("Khat_es", positive=True)
    e_hat = sp.factor(L.e_ss.subs(S.X_r, S.X_e + S.F_r / Khat))
    e_hat_compact = S.K_t / (S.K_t + S.K_es) * S.F_r * (1 - S.K_es / Khat)
    compact_ok = _zero(e_hat - e_hat_compact.subs(S.K_es, S.K_e * S.K_s / (S.K_e + S.K_s)))
    if derived == 0 and cert and printed == 0:
        verdict = "confirmed"
    elif derived == 0 and cert:
        verdict = "gap"
    else:
        verdict = "erratum"
    return dict(extra={"printed_e_ss_under_28_at_file_N": printed_file}, verdict=verdict,
                printed=r"e_{ss} = " + _tex(printed),
                derived=r"e_{ss} = " + _tex(derived),
                evidence=(f"printed (34) under (28): {printed} (= {printed_file:g} N at the file's "
                          f"x_e = {x_e:g} m); derived e_ss under (28): {derived}; loop Hurwitz for "
                          f"all positive parameters: {cert}"),
                consequence=(("The theorem and its printed proof hold for the ideal inner loop "
                              "with exact K_es. " if verdict == "confirmed" else
                              "The theorem holds for the ideal inner loop with exact K_es"
                              + ("" if printed == 0 else
                                 "; the printed proof reaches 0 only when x_e = 0")
                              + " and the proof omits the stability the final-value theorem "
                              "needs. " if verdict == "gap" else
                              "The theorem fails: the derived e_ss under (28) is not 0 or the "
                              "loop is not shown stable. ")
                             + "With x_r built from an estimate K_es_hat the error is "
                             + (str(e_hat_compact) if compact_ok else str(e_hat)) + "."))


@_check("eq35-loop", [26, 33, 35], "The printed impedance (35) gives a stable ideal loop.")
def _eq35(params):
    M_t, B_t, K_t = (float(c) for c in sp.Poly(pe.eq35_Z_t, S.s).all_coeffs())
    env, pl = params.environment, params.plant
    out = {}
    for tag, (Ke, Be) in (("adaptive", (env.K_e, env.B_e)), ("rigid", (env.K_e_rigid, env.B_e_rigid))):
        c = sy.routh_conditions_numeric(Ke, Be, M_t, B_t, K_t, pl.K_s, pl.m_load)
        roots = np.roots(sy.ideal_loop_char_poly_coeffs(Ke, Be, M_t, B_t, K_t, pl.K_s, pl.m_load))
        out[tag] = (all(v > 0 for v in c.values()), roots)
    ok = all(v[0] for v in out.values())
    return dict(verdict="confirmed" if ok else "erratum", printed=_tex(pe.eq35_Z_t),
                derived=", ".join(f"{k}: poles {np.round(v[1], 2).tolist()}" for k, v in out.items()),
                evidence=", ".join(f"{k} Routh-Hurwitz satisfied: {v[0]}" for k, v in out.items()),
                consequence=_consequence(
                    ok, "The outer loop is stable for both environments of section 4.",
                    "With the printed impedance the ideal loop is unstable for the "
                    + " and the ".join(k for k, v in out.items() if not v[0])
                    + " environment of section 4."))


# =============================================================================== (37)-(39)


def _pid_sign(params, error, rate, gains):
    p0 = sy.pid_loop_constant_coefficient(error, rate)
    a0, kp, ki, kd = sp.symbols("alpha_0 k_p k_i k_d", positive=True)
    H = sy.derive_hydraulics()
    V1, V2 = _volumes_at(0.0, params)
    v = _values(params)
    alpha0 = float(H.alpha.subs({S.V1: V1, S.V2: V2}).subs(v))
    val = float(p0.subs({a0: alpha0, ki: gains.ki, kp: gains.kp, kd: gains.kd}).subs(v))
    sign_ok = bool(sp.simplify(p0).is_positive)
    flipped = sy.pid_loop_constant_coefficient(-error, -rate)
    return p0, val, sign_ok, flipped


def _pid_text(p0, val, ok, flipped, flipped_name, section, params):
    neg = bool(sp.simplify(p0).is_negative)
    sign = getattr(params, section).sign
    ev = (f"monic closed-loop polynomial p(s) of the linearised plant (8) + PID has p(0) = {p0} "
          f"(= {val:.4g} at the file's values)")
    ev += (", negative for all positive parameters: a real pole in the right half-plane"
           if neg else ", positive for all positive parameters" if ok else "")
    ev += f". With {flipped_name}, p(0) = {flipped}"
    cons = ("As printed the loop is positive feedback for a pump with D_p > 0. "
            if neg else _consequence(ok, "The printed sign passes the p(0) test. ",
                                     "The printed sign does not give p(0) > 0 for all positive "
                                     "parameters. "))
    cons += (f"The parameter file sets {section}.sign = {sign:+g} "
             + ("(the stabilising sign)." if sign < 0 else "(as printed)."))
    return ev, cons


@_check("eq37-pid-sign", [8, 37], "C2/C4 position PID u = k_p (x_cyl - x_r) + ... stabilises the plant.")
def _eq37(params):
    p0, val, ok, flipped = _pid_sign(params, pe.eq37_error, pe.eq37_error_rate,
                                     params.pid_position)
    ev, cons = _pid_text(p0, val, ok, flipped, "e = x_r - x_cyl", "pid_position", params)
    return dict(extra={"p0_at_file": val}, verdict="confirmed" if ok else "erratum", printed=r"e = " + _tex(pe.eq37_error),
                derived=r"e = " + _tex(-pe.eq37_error), evidence=ev, consequence=cons)


@_check("eq38-pid-sign", [8, 38], "C3 force PID u = k_p (F_e - F_r) + ... stabilises the plant.")
def _eq38(params):
    p0, val, ok, flipped = _pid_sign(params, pe.eq38_error, pe.eq38_error_rate,
                                     params.pid_force)
    ev, cons = _pid_text(p0, val, ok, flipped, "e = F_r - F_e", "pid_force", params)
    return dict(extra={"p0_at_file": val}, verdict="confirmed" if ok else "erratum", printed=r"e = " + _tex(pe.eq38_error),
                derived=r"e = " + _tex(-pe.eq38_error), evidence=ev, consequence=cons)


@_check("eq39-d1", [39], "Disturbance (39), bounded as Remark 1 requires.")
def _eq39(params):
    d = params.disturbance
    a, b, c, t0, w = sp.symbols("a b c t_0 omega", real=True)
    param_form = (a + b * sp.exp(-c * (S.t - t0))) * sp.sin(w * S.t)
    file_form = param_form.subs({a: d.a, b: d.b, c: d.c, t0: d.t0, w: d.omega})
    rng = np.random.default_rng(39)
    ts = rng.uniform(0.0, 20.0, 16)
    f_pr = sp.lambdify(S.t, pe.eq39_d1, "math")
    f_file = sp.lambdify(S.t, file_form, "math")
    err = max(abs(f_pr(float(x)) - f_file(float(x))) for x in ts)
    h = _sup_d1(params)
    env_bound = abs(d.a) + abs(d.b) * math.exp(d.c * d.t0)
    ok = err <= 1e-9 * max(1.0, h) and h <= env_bound + 1e-9
    return dict(verdict="confirmed" if ok else "untestable", printed=r"d_1 = " + _tex(pe.eq39_d1),
                derived=r"d_1 = " + _tex(param_form),
                evidence=f"max |printed - file| at 16 random t: {err:.3g} N/s; sup |d1| = {_fmt(h)} "
                         f"N/s <= |a| + |b| e^(c t0) = {_fmt(env_bound)} N/s",
                consequence="Bounded, as the robust design needs; its bound sets k3s2 (eq36-k3s2)."
                if ok else "The parameter file's disturbance is not the printed one.")


# =============================================================================== units


def _laplace_units():
    um = dict(U.unit_map())
    for name in ("F_r", "F_s", "E"):
        um[sp.Symbol(name, real=True)] = "N*s"
    return um


def _pid_units(gains_section: str, params: Params):
    import dataclasses as dc
    um = dict(U.unit_map(params))
    sec = getattr(params, gains_section)
    syms = {}
    for f in dc.fields(sec):
        if f.name in ("kp", "ki", "kd"):
            sym = sp.Symbol(f"{f.name}_{gains_section}", positive=True)
            um[sym] = f.metadata["unit"]
            syms[f.name] = sym
    tau = sp.Symbol("tau_int", positive=True)  # the missing dt of the printed integral
    um[tau] = "s"
    return um, syms, tau


def _units_table(params: Params):
    """(id, equations, claim, lhs, rhs, corrected (lhs, rhs) or None, units) of every unit check."""
    um = U.unit_map(params)
    lap = _laplace_units()
    H = sy.derive_hydraulics()
    V3 = pe.V3
    rows = [
        ("units-eq1-cyl", [1], "piston balance (1)", pe.eq1_cyl.lhs, pe.eq1_cyl.rhs, None, um),
        ("units-eq1-load", [1], "load balance (1)", pe.eq1_load.lhs, pe.eq1_load.rhs, None, um),
        ("units-eq2-force", [2], "F_1 = P1 A1 - P2 A2", pe.eq2_force.lhs, pe.eq2_force.rhs, None, um),
        ("units-eq2-rate", [2], "force rate (2)", pe.eq2_rate.lhs, pe.eq2_rate.rhs, None, um),
        ("units-eq3", [3], "alpha (3) has the unit that (2) needs (N/rad)", S.alpha, pe.eq3_alpha,
         (S.alpha, H.alpha), um),
        ("units-eq4", [4], "beta (4) in N/m", S.beta, pe.eq4_beta, (S.beta, H.beta), um),
        ("units-eq5", [5], "varphi (5) in 1/s", S.varphi, pe.eq5_varphi, None, um),
        ("units-eq5-volumes", [5], "V1 = V_A0 + A1 x_cyl, V2 = V_B0 - A2 x_cyl", S.V1 + S.V2,
         pe.eq5_V1 + pe.eq5_V2, None, um),
        ("units-eq7", [7], "volume bounds (7)", S.V1 * 4, pe.eq7_V_Amin + pe.eq7_V_Amax
         + pe.eq7_V_Bmin + pe.eq7_V_Bmax, None, um),
        ("units-eq8-load", [8], "x3' row of (8)", S.xddot_load, pe.eq8_rhs[2], None, um),
        ("units-eq8-cyl", [8], "x4' row of (8)", S.xddot_cyl, pe.eq8_rhs[3], None, um),
        ("units-eq8-force", [8], "x5' row of (8)", S.Fdot_1, pe.eq8_rhs[4], None, um),
        ("units-eq9", [9], "x4eq = xdot_c - k1 z1", pe.x_4eq, pe.eq9_x4eq, None, um),
        ("units-eq10", [10], "z2' (10)", pe.xdot_4eq, pe.eq10_z2dot, None, um),
        ("units-eq11", [11], "x5eq (11) is a force", pe.x_5eq, pe.eq11_x5eqa + pe.eq11_x5eqs1,
         (pe.x_5eq, sy.minimal_laws()[1]), um),
        ("units-eq12", [12], "z3' (12)", pe.xdot_5eq, pe.eq12_z3dot, None, um),
        ("units-eq13", [13], "w_p (13) is a pump speed", S.w_p,
         (pe.eq13_w_a + pe.eq13_w_s1 + pe.eq13_w_s2) / pe.eq13_w_p_denominator, None, um),
        ("units-eq14", [14], "condition (14)(i)", pe.eq14_i.lhs, pe.eq14_i.rhs,
         (S.z3 * (S.w_s2 + S.d1), S.eps3), um),
        ("units-eq14-ii", [14], "condition (14)(ii)", pe.eq14_ii.lhs, pe.eq14_ii.rhs,
         (S.z3 * S.w_s2, sp.Integer(0)), um),
        ("units-eq15", [15], "V3 (15) adds commensurable terms", V3, pe.eq15_V3,
         (V3, (sp.Symbol("K_1", positive=True) * S.z1**2 + S.m_cyl * S.z2**2) / 2
          + S.z3**2 / (2 * sp.Symbol("K_3", positive=True))),
         {**um, sp.Symbol("K_1", positive=True): "N/m", sp.Symbol("K_3", positive=True): "N/m",
          V3: "J"}),
        ("units-eq16", [16], "V3' (16)", sp.Symbol("Vdot_3"), pe.eq16_line1, None,
         {**um, sp.Symbol("Vdot_3"): "N^2/s"}),
        ("units-eq17-lambda", [16, 17], "lambda = min{k1, k2, k3}", S.lam, pe.eq17_lambda,
         (S.lam, sp.Min(S.k1, S.k2 / S.m_cyl, S.k3)), um),
        ("units-eq17", [17], "bound (17)", V3, pe.eq17_bound, None, um),
        ("units-eq18", [18], "x_r (18)", S.x_r, pe.eq18_x_r, None, um),
        ("units-eq19", [19], "F_e_hat (19)", S.F_e_hat, pe.eq19_F_e_hat, None, um),
        ("units-eq20", [20], "estimation error (20)", pe.eq20_lhs, pe.eq20_rhs, None, um),
        ("units-eq21", [21], "F_e_tilde = phi^T theta_tilde", pe.eq20_lhs, pe.eq21_F_e_tilde, None, um),
        ("units-eq22-K", [22], "K_e_hat' row of (22)", S.K_e / S.t, pe.eq22_theta_tilde_dot[0],
         None, um),
        ("units-eq22-B", [22], "B_e_hat' row of (22)", S.B_e / S.t, pe.eq22_theta_tilde_dot[1],
         None, um),
        ("units-eq23", [23], "V (23) adds commensurable terms", sp.Symbol("V_a"), pe.eq23_V, None,
         {**um, sp.Symbol("V_a"): "N^2*s"}),
        ("units-eq24", [24], "V' (24)", sp.Symbol("V_a") / S.t, pe.eq24_middle, None,
         {**um, sp.Symbol("V_a"): "N^2*s"}),
        ("units-eq25", [25], "E = F_r - F_s", S.E, pe.eq25_E, None, um),
        ("units-eq26", [26], "x_p = E/Z_t", S.x_p, pe.eq26_x_p, None, um),
        ("units-eq27", [27], "x_c = x_r + x_p", S.x_c, pe.eq27_x_c, None, um),
        ("units-eq28", [28], "x_r (28)", S.x_r, pe.eq28_x_r, None, um),
        ("units-eq29", [29], "K_es (29)", S.K_es, pe.eq29_K_es, None, um),
        ("units-eq30-Fs", [30], "F_s (30)", S.F_s, pe.eq30_F_s, None, um),
        ("units-eq30-balance", [30], "load balance (30)", pe.eq30_balance.lhs, pe.eq30_balance.rhs,
         None, um),
        ("units-eq31", [31], "F_s(s) (31)", S.F_s, _printed_laplace(pe.eq31_F_s), None, lap),
        ("units-eq32", [32], "E(s) (32)", S.E, _printed_laplace(pe.eq32_E), None, lap),
        ("units-eq33", [33], "E(s) (33)", S.E, _printed_laplace(pe.eq33_E), None, lap),
        ("units-eq34", [34], "e_ss (34)", sp.Symbol("e_ss"), pe.eq34_e_ss, None, um),
        ("units-eq36", [36], "k3s2 = -1/(4 eps3) is a rate (1/s)", S.k3s2, pe.eq36_k3s2,
         (S.k3s2, sy.arc_gain_requirement()["kappa_min"]), um),
    ]
    for tag, sec, err, rate, eq in (("eq37", "pid_position", pe.eq37_error, pe.eq37_error_rate, 37),
                                    ("eq38", "pid_force", pe.eq38_error, pe.eq38_error_rate, 38)):
        umg, g, tau = _pid_units(sec, params)
        rows.append((f"units-{tag}", [eq], f"PID ({eq}) output is a pump speed", sp.Symbol("u"),
                     g["kp"] * err + g["ki"] * err * tau + g["kd"] * rate, None, umg))
    a, b, c, t0, w = sp.symbols("a_d b_d c_d t0_d omega_d", real=True)
    umd = dict(um)
    for sym, name in ((a, "a"), (b, "b"), (c, "c"), (t0, "t0"), (w, "omega")):
        import dataclasses as dc
        f = next(f for f in dc.fields(params.disturbance) if f.name == name)
        umd[sym] = f.metadata["unit"]
    rows.append(("units-eq39", [39], "d1 (39) with the parameter file's units", S.d1,
                 (a + b * sp.exp(-c * (S.t - t0))) * sp.sin(w * S.t), None, umd))
    return rows


def _unit_checks(params: Params) -> list[Check]:
    out = []
    try:
        rows = _units_table(params)
    except Exception as exc:  # pragma: no cover - reported as an errored check
        return [Check(id="units-table", equations=(), claim="unit checks", verdict="untestable",
                      error=f"{type(exc).__name__}: {exc}", section="units")]
    for id_, eqs, claim, lhs, rhs, corrected, um in rows:
        try:
            r = U.check_equation(lhs, rhs, um)
            derived, ev = "", r.message
            if not r.ok:
                ev = f"failing term {r.failing_term}: {r.message}"
                if corrected is not None:
                    rc = U.check_equation(corrected[0], corrected[1], um)
                    derived = _tex(sp.Eq(corrected[0], corrected[1], evaluate=False))
                    ev += f"; corrected form: {rc.message}"
            out.append(Check(id=id_, equations=tuple(eqs), claim=f"Units: {claim}.",
                             verdict="confirmed" if r.ok else "erratum",
                             printed=_tex(sp.Eq(lhs, rhs, evaluate=False)), derived=derived,
                             evidence=ev, section="units",
                             consequence="Dimensionally consistent." if r.ok else
                             "Dimensionally inconsistent: the printed relation cannot hold in any "
                             "system of units; the numbers work only in the paper's implicit SI."))
        except Exception as exc:
            out.append(Check(id=id_, equations=tuple(eqs), claim=f"Units: {claim}.",
                             verdict="untestable", section="units",
                             error=f"{type(exc).__name__}: {exc}"))
    return out


# =============================================================================== API


def check_ids() -> list[str]:
    """Ids of the symbolic checks in ledger order (the unit checks follow)."""
    return [r[0] for r in _REGISTRY]


def run_checks(params: Params, ids=None) -> list[Check]:
    """Compute every ledger entry of the symbolic and units sections.

    Parameters
    ----------
    params : Params
        Parameter set; numeric evidence is evaluated at its values.
    ids : iterable of str, optional
        Compute only these checks (default: all).

    Returns
    -------
    list of Check
        One entry per claim.  A check whose computation raises is returned with ``error`` set
        (and verdict ``untestable``) instead of stopping the run.
    """
    if not isinstance(params, Params):
        raise ValueError(f"params must be a hsea_analysis.params.Params; got {type(params).__name__}")
    want = None if ids is None else set(ids)
    out: list[Check] = []
    for id_, eqs, claim, section, fn in _REGISTRY:
        if want is not None and id_ not in want:
            continue
        try:
            r = fn(params)
            if r.pop("erratum_only", False) and r["verdict"] == "confirmed":
                # the consequence text describes the error; it does not apply
                r["consequence"] = "The printed form agrees with the derivation."
            out.append(Check(id=id_, equations=eqs, claim=claim, section=section, **r))
        except Exception as exc:
            out.append(Check(id=id_, equations=eqs, claim=claim, section=section,
                             verdict="untestable", error=f"{type(exc).__name__}: {exc}"))
    if want is None or any(i.startswith("units-") for i in want):
        out.extend(c for c in _unit_checks(params) if want is None or c.id in want)
    return out


def format_ledger(checks: list[Check]) -> str:
    """The ledger as a plain-text table (id, equations, verdict, evidence), rendered with rich."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    table = Table(title="Verification ledger", show_lines=False, expand=False)
    for col in ("id", "eqs", "verdict", "evidence"):
        table.add_column(col, overflow="fold")
    for c in checks:
        verdict = c.verdict + (" (ERROR)" if c.error else "")
        ev = c.error if c.error else c.evidence
        table.add_row(escape(c.id), ",".join(str(e) for e in c.equations), verdict,
                      escape(ev if len(ev) <= 240 else ev[:237] + "..."))
    counts: dict[str, int] = {}
    for c in checks:
        counts[c.verdict] = counts.get(c.verdict, 0) + 1
    import io

    console = Console(width=160, record=True, file=io.StringIO(), color_system=None)
    console.print(table)
    errors = sum(1 for c in checks if c.error)
    console.print(f"{len(checks)} checks: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
                  + (f"; {errors} could not be computed" if errors else ""))
    return console.export_text()


def write_ledger_json(checks: list[Check], path) -> None:
    """Write ``{"checks": [c.to_json() ...]}`` to ``path`` (UTF-8, indented)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps({"checks": [c.to_json() for c in checks]}, indent=2, default=str),
                 encoding="utf-8")
