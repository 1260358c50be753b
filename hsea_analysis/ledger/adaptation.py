"""Ledger checks of the environment estimation (18)-(24) and Proposition 2."""

from __future__ import annotations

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
    _tex,
    _values,
    _zero,
)

__all__: list[str] = []  # the checks register through @_check on import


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
                         f"K_es = {fmt(params.K_es, '.4g', nonfinite=None)} N/m",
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
                evidence=f"residuals (19): {r19}, (20): {r20}, (21) vs (20): {r21}, phi: {fmt_list(rphi)}",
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
                evidence=f"residual {fmt_list(r)}",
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
                derived=r"Q = " + _tex(Q), evidence=f"eigenvalues {fmt_list(ev)} (= {fmt_list(num)} at the file's Gamma)",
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
                         f"form matrix with rows {fmt_list(Q.tolist())} has det {det} and eigenvalues "
                         f"{fmt_list(ev)}: negative "
                         "semidefinite, zero for theta_tilde orthogonal to phi",
                consequence="V' <= 0 gives bounded estimates, not convergence.")


@_check("prop2", [21, 22, 24], "Proposition 2: if F_e is persistently exciting, K_e_hat -> K_e and B_e_hat -> B_e.")
def _prop2(params):
    A = sy.derive_adaptation()
    pe_sig = pe.prop2_pe_signal
    same = pe_sig.shape == A.phi.shape and all(_zero(a - b) for a, b in zip(pe_sig, A.phi))
    # the regressor along the quasi-static reference response: phi = (F_r/K_e, F_r'/K_e)
    from ..model.reference import force_reference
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
                          f"phi has eigenvalues (min, max) ({fmt(ramp[0], '.4g', nonfinite=None)}, {fmt(ramp[1], '.4g', nonfinite=None)}) over "
                          f"the ramp and ({fmt(hold[0], '.4g', nonfinite=None)}, {fmt(hold[1], '.4g', nonfinite=None)}) over the hold"
                          + (": after the ramp B_e is not excited" if hold[0] <= 1e-12 * hold[1]
                             else "")),
                consequence="Estimates converge only while phi is PE (during the ramp); with a "
                            "constant F_r, B_e_hat stops where the ramp left it.")
