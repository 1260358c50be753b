"""Ledger checks of the impedance loop (25)-(35) and Theorem 1."""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from .. import symbolic as sy
from ..checks import fmt, fmt_list, yes_no
from ..symbolic import paper_eqs as pe
from ..symbolic import symbols as S
from ._common import (
    _check,
    _consequence,
    _res,
    _tex,
    _values,
    _zero,
)

__all__ = ["_printed_laplace"]  # the checks register through @_check on import


@_check("eq25-27-impedance", [25, 26, 27], "Target impedance (26) is a stable mass-spring-damper.")
def _eq26(params):
    coeffs = sp.Poly(pe.eq26_Z_t, S.s).all_coeffs()
    vals = [float(c.subs(_values(params))) for c in coeffs]
    roots = np.roots(vals)
    ok = all(c > 0 for c in vals)
    zeta = vals[1] / (2 * math.sqrt(vals[0] * vals[2])) if ok else float("nan")
    return dict(verdict="confirmed" if ok else "erratum", printed=_tex(pe.eq26_x_p),
                derived=r"\frac{X_p}{E} = \frac{1}{" + _tex(pe.eq26_Z_t) + "}",
                evidence=f"coefficients at the file's values {fmt_list(vals)}, poles "
                         f"{fmt_list(np.round(roots, 4).tolist())}, "
                         f"damping ratio {fmt(zeta, '.4g', nonfinite=None)}",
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
                evidence=f"undefined symbols {fmt_list(undefined)} (read as x_cyl); third line vs load "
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
                          f"Delta_2 have only positive terms: {yes_no(coeff_pos)}; Delta_3 = "
                          f"{square} + (positive terms): {yes_no(cert)}. At the file's values "
                          f"{fmt_list(num)}; rigid case all > 0: "
                          f"{yes_no(all(v > 0 for v in num_r.values()))}"),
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
                          f"all positive parameters: {yes_no(cert)}"),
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
                evidence=", ".join(f"{k} Routh-Hurwitz satisfied: {yes_no(v[0])}" for k, v in out.items()),
                consequence=_consequence(
                    ok, "The outer loop is stable for both environments of section 4.",
                    "With the printed impedance the ideal loop is unstable for the "
                    + " and the ".join(k for k, v in out.items() if not v[0])
                    + " environment of section 4."))
