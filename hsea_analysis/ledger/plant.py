"""Ledger checks of the plant model: the mechanics (1), hydraulics (2)-(7) and state equations (8)."""

from __future__ import annotations

import sympy as sp

from .. import symbolic as sy
from ..checks import fmt, fmt_list
from ..symbolic import paper_eqs as pe
from ..symbolic import symbols as S
from ._common import (
    _check,
    _res,
    _tex,
    _values,
    _volumes_at,
    _zero,
)

__all__: list[str] = []  # the checks register through @_check on import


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
        evidence=(f"chamber continuity gives a remainder gamma that depends on {fmt_list(extra)} "
                  f"(not only on x_cyl, xdot_cyl); it vanishes iff A1 = A2. At x_cyl = 0, "
                  f"F_1 = 1 kN, P_2 = 1 MPa: gamma = {fmt(gv, '.4g', nonfinite=None)} N/s vs varphi F_1 = {fmt(pv, '.4g', nonfinite=None)} N/s"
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
    ev = (f"residual printed - derived = {r}; at x_cyl = 0 printed {name} = {fmt(pv, '.4g', nonfinite=None)}, "
          f"derived {fmt(dv, '.4g', nonfinite=None)} ({unit})")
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
                evidence=f"V1(-x_lim1) = {fmt(V1lo, '.4g', nonfinite=None)} m^3, V2(x_lim1) = {fmt(V2hi, '.4g', nonfinite=None)} m^3"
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
                         + (f"; at the file's values {fmt_list(diff)} m^3" if bad else ""),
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
                evidence=f"rows with nonzero residual: {fmt_list(bad)} "
                         f"({fmt_list(str(res[i - 1]) for i in bad)}); undefined symbols "
                         f"{fmt_list(undefined)}; residual vanishes with "
                         f"{fmt_list(f'{a} = {b}' for a, b in fixed)}",
                consequence="Notation only: B_load must be the environment damping B_e of (1).")
