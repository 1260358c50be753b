"""Ledger checks of the backstepping DRC (9)-(17), Proposition 1 and the gains (35), (36)."""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from .. import symbolic as sy
from ..checks import fmt, fmt_list
from ..symbolic import paper_eqs as pe
from ..symbolic import symbols as S
from ._common import (
    _check,
    _consequence,
    _res,
    _sup_d1,
    _tex,
    _values,
    _zero,
)

__all__: list[str] = []  # the checks register through @_check on import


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
                evidence=(f"under the printed law z2' still contains {fmt_list(leftover)}: "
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
                evidence=f"residual printed - derived = {r}; symbols not in the model: {fmt_list(undefined)}",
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
                          f"{r_ii}; printed (ii) holds for both signs of z3 only for "
                          f"{'; '.join(fmt_list(d) for d in sol) or 'no value'}"),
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
                evidence=f"Hessian eigenvalues {fmt_list(ev)}, V3(0) = 0",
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
                          f"(16): {sp.expand(r)}; cross terms dropped by (16): "
                          f"{fmt_list(f'{m} (coefficient {c})' for m, c in cross.items())}. They cancel "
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
                evidence=f"at the file's gains printed lambda = {fmt(lam_p, '.4g', nonfinite=None)}, derived "
                         f"{fmt(lam_d, '.4g', nonfinite=None)} 1/s; k_i - lambda (printed) = {fmt_list(coeffs_p)}, with the "
                         f"derived rates {fmt_list(coeffs_d)}",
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
           f"consistently {fmt_list(np.round(out['minimal'][1], 3).tolist())}, with cancellation "
           f"terms {fmt_list(np.round(out['corrected'][1], 3).tolist())}. ")
    if stable["minimal"]:
        ev += (f"With sup|d1| = {fmt(h, '.4g', nonfinite=None)} N/s, |z1| <= {fmt(z1_bound, '.4g', nonfinite=None)} m ultimately (L1 norm "
               f"of the d1 -> z1 impulse response). ")
    ev += (f"With the controller's beta_e = plant's / rho (rho = {fmt(rho, '.4g', nonfinite=None)} in the file), z3' = "
           f"-rho (k3 + k3s2) z3 + d1 + (rho - 1) xdot_5eq (residual {mm['residual']}): the "
           f"mismatch adds {fmt(rho - 1, '.4g', nonfinite=None)} xdot_5eq to d1, which (39) does not bound")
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
                          f"{fmt_list(sol)}; the printed rule at the file's eps3 = {params.drc.eps3:g} gives "
                          f"k3s2 = {fmt(k_val, '.4g', nonfinite=None)} 1/s"
                          + (" (negative: (ii) fails)" if not meets_ii else "")
                          + f", required >= {fmt(kappa_min, '.4g', nonfinite=None)} 1/s for sup|d1| = {fmt(h, '.4g', nonfinite=None)} N/s"),
                consequence=(_consequence(meets_i and meets_ii,
                                          "The printed rule meets (14). ",
                                          "The printed rule does not meet (14). ")
                             + f"With the file's gain k3s2 = {fmt(k_file, '.4g', nonfinite=None)} 1/s the z3 rate is "
                             f"k3 + k3s2 = {fmt(params.drc.k3 + k_file, '.4g', nonfinite=None)} 1/s"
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
