"""The ledger verdicts of the LMI analysis: Propositions 1 and 2 and Theorem 1 against the paper."""

from __future__ import annotations

import numpy as np

from ..checks import Check, fmt_list, yes_no
from .prop1 import Z_NAMES
from .prop2 import PE_RATIO_THRESHOLD

__all__ = ["lmi_checks"]


def _fmt_iv(iv):
    if iv is None:
        return "none"
    return f"[{iv[0]:.4g}, {iv[1]:.4g}]"



def lmi_checks(an) -> list[Check]:
    """The ledger verdicts of an LMI analysis.

    Parameters
    ----------
    an : hsea_analysis.lmi.LMIAnalysis
        The result of :func:`hsea_analysis.lmi.analyse`.

    Returns
    -------
    list of Check
        ``prop1-v3-rate``, ``prop1-decay-rate``, ``prop1-robust-gain`` (with ultimate bounds),
        ``thm1-robust-stability`` (with both robust intervals) and ``prop2-pe-on-run`` (with
        an excitation).
    """
    out = []
    g = an.gains
    pf = an.paper_forms
    A = an.A_z
    S = 0.5 * (A + A.T)
    lp = an.paper_rate
    # -- the paper's V3 = |z|^2/2 against the stated rate (both read from pe.eq16/eq17)
    printed_diag = -np.asarray(pf["loop_rates"])
    off = float(np.max(np.abs(S - np.diag(np.diag(S)))))
    diag_rel = np.abs(np.diag(S) - printed_diag) / np.maximum(np.abs(printed_diag), 1e-300)
    wrong_diag = [Z_NAMES[i] for i in range(3) if diag_rel[i] > 1e-9]
    v3_ok = an.identity_rate >= lp * (1 - 1e-9)
    reasons = []
    if off > pf["cross"] * (1 + 1e-9) + 1e-300:
        reasons.append(f"cross terms the printed (16) drops (largest |sym A_z| off-diagonal "
                       f"{off:.4g}, printed {pf['cross']:.3g})")
    if wrong_diag:
        reasons.append("z^2 coefficients that differ from the printed (16) for "
                       + ", ".join(wrong_diag))
    out.append(Check(
        id="prop1-v3-rate", equations=(15, 16, 17), section="lmi",
        claim="The paper's V3 = |z|^2/2 certifies, for the DRC loop at the file's gains "
              "(d1 = 0), the decay rate lambda that (17) states",
        verdict="confirmed" if v3_ok else "erratum",
        printed=r"\dot V_3 \le -2\lambda V_3 + \epsilon_3,\ V_3 = \tfrac12|z|^2",
        derived=r"\lambda_{V_3} = -\lambda_{\max}\big(\tfrac12(A_z + A_z^\top)\big)",
        evidence=(f"P = I/2 certifies {an.identity_rate:.8g} 1/s (closed form "
                  f"-lambda_max(sym A_z) = {an.identity_rate_closed_form:.8g}); (17) states "
                  f"{lp:.6g} 1/s; diagonal of sym A_z {fmt_list(np.diag(S).tolist(), '.6g')} against "
                  f"the printed (16) {fmt_list(printed_diag.tolist(), '.6g')}, largest off-diagonal {off:.4g}; "
                  f"V3 adds m^2, (m/s)^2 and N^2, so its rate depends on units: in mm, mm/s "
                  f"and kN the same P = I/2 gives {an.identity_rate_mm_kN:.4g} 1/s"),
        consequence=(("the paper's V3 does certify the stated rate at these gains"
                      if v3_ok else
                      f"the paper's V3 certifies only {an.identity_rate:.10g} 1/s, "
                      f"{(lp - an.identity_rate) / lp:.2e} below the stated {lp:.10g} "
                      f"1/s (in SI units), because of " + "; ".join(reasons or ["its units"]))
                     + f"; with the backstepping cancellation terms (-m_cyl z1 in x5eq, "
                     f"-z2/m_cyl in w_p) P = I/2 certifies "
                     f"{an.identity_rate_backstepping:.6g} 1/s"),
    ))
    # -- the stated rate against the LMI-certified rate
    lam = an.decay.rate
    rel = abs(lam - lp) / lp
    reproduced = an.decay.certificate.reverified
    same = rel <= 1e-3
    own = -np.diag(A)                       # A_z is triangular: its loop rates
    i_bind = int(np.argmin(np.abs(own - an.exact_rate)))
    zb = Z_NAMES[i_bind]
    sw = an.k1_sweep
    departs = [float(k) for k, a, b in zip(sw["k1"], sw["exact"], sw["paper"])
               if abs(a - b) > 1e-3 * b]
    if not reproduced:
        cons = ("no re-verified LMI certificate: " + an.decay.certificate.message)
    elif same:
        cons = (f"the stated rate is right at these gains because the slowest loop is {zb} "
                f"(own rate {own[i_bind]:.6g} 1/s), whose coefficient in the printed (16) is "
                f"{pf['loop_rates'][i_bind]:.6g}")
    else:
        cons = (f"the stated rate {lp:.6g} 1/s {'overstates' if lp > lam else 'understates'}"
                f" the certified {lam:.6g} 1/s: the slowest loop is {zb} with own rate "
                f"{own[i_bind]:.6g} 1/s where the printed (16) has "
                f"{pf['loop_rates'][i_bind]:.6g}")
    if departs:
        cons += (f"; over the k1 sweep the stated rate departs from the exact one for k1 in "
                 f"{[round(k, 4) for k in departs]} 1/s")
    out.append(Check(
        id="prop1-decay-rate", equations=(16, 17), section="lmi",
        claim="The decay rate the paper states ((17) at the file's gains) equals the decay "
              "rate an LMI certifies for the DRC error loop",
        verdict=("untestable" if not reproduced else "confirmed" if same else "erratum"),
        printed=r"\lambda = " + pf["lambda_tex"],
        derived=r"\lambda^\ast = \max\{\lambda : \exists P \succ 0,\ A_z^\top P + P A_z + "
                r"2\lambda P \preceq 0\} = -\max\operatorname{Re}\operatorname{eig}(A_z)",
        evidence=(f"LMI bisection certifies lambda* = {lam:.6g} 1/s (infeasible at "
                  f"{an.decay.upper:.6g}, {an.decay.certificate.solver}, reverified "
                  f"{yes_no(reproduced)}); exact -alpha(A_z) = {an.exact_rate:.6g}; loop rates "
                  f"-diag(A_z) = {fmt_list(own.tolist(), '.6g')}; (17) at the file's gains {lp:.6g} 1/s; "
                  f"relative gap {rel:.2e}"),
        consequence=cons,
    ))
    b = an.bounds
    if b is not None:
        k = g["k3s2"]
        ii = k >= 0
        i_ = k >= b.k_s2_arc
        ok = ii and i_
        fails = [c for c, f in (("(i)", not i_), ("(ii)", not ii)) if f]
        z3_rate = g["k3"] + k
        if ok:
            cons = (f"(14) holds, so V3 -> eps3/(2 lambda) in (17) applies; the continuous "
                    f"matched loop keeps |z1| <= {b.cascade_printed:.3g} m")
        else:
            cons = (f"(14){' and '.join(fails)} fail for the file's gain, so the eps3 bound of "
                    f"(16)-(17) is not established; ")
            cons += (f"the z3 loop still has rate k3 + k3s2 = {z3_rate:.4g} 1/s > 0 and d1 "
                     f"alone leaves |z1| <= {b.cascade_printed:.3g} m (with k_s2 = "
                     f"{b.k_s2_arc:.4g} 1/s: {b.cascade_arc:.3g} m)"
                     if z3_rate > 0 else
                     f"k3 + k3s2 = {z3_rate:.4g} 1/s <= 0: the z3 loop is not stable")
        out.append(Check(
            id="prop1-robust-gain", equations=(14, 17, 39), section="lmi",
            claim="The parameter file's robust gain k3s2 meets the ARC conditions (14)(i) "
                  "z3 (w_s2 + d1) <= eps3 and (ii) z3 w_s2 <= 0 for the disturbance (39)",
            verdict="confirmed" if ok else "erratum",
            printed=r"k_{3s2} = -\frac{1}{4\epsilon_3}",
            derived=r"w_{s2} = -k_{s2} z_3:\ \text{(ii)} \iff k_{s2} \ge 0,\ \text{(i)} "
                    r"\Leftarrow k_{s2} \ge \frac{h^2}{4\epsilon_3},\ h = \sup_t |d_1(t)|",
            evidence=(f"file k3s2 = {k:.6g} 1/s; (ii) needs k3s2 >= 0: "
                      f"{'holds' if ii else 'fails'}; sup|d1| = {b.h:.6g} N/s from the "
                      f"disturbance parameters of (39), so (i) needs k3s2 >= h^2/(4 eps3) = "
                      f"{b.k_s2_arc:.6g} 1/s (eps3 = {g['eps3']:g}): "
                      f"{'holds' if i_ else 'fails'}; ultimate |z1| <= "
                      f"{b.cascade_printed:.3g} m with the file's gain (k3 + k3s2 = "
                      f"{z3_rate:.4g} 1/s), {b.cascade_arc:.3g} m with k_s2 = h^2/(4 eps3)"),
            consequence=cons,
            extra={"vs_simulation": an.bound_vs_simulation, "k3s2_file": k,
                   "k3s2_required_min": b.k_s2_arc, "sup_d1": b.h},
        ))
    ra, rc = an.robust_affine, an.robust_common
    if ra is not None and rc is not None:
        whole = ra.feasible and ra.certificate is not None and ra.certificate.reverified
        kin = [n for n in ("K_e", "K_e_final", "K_e_rigid")
               if ra.interval is not None
               and ra.interval[0] <= an.K_e_marks[n] <= ra.interval[1]]
        out.append(Check(
            id="thm1-robust-stability", equations=(31, 33, 34), section="lmi",
            claim="The force error of the impedance loop converges (e_ss -> 0) for an "
                  "unknown environment stiffness",
            verdict="confirmed" if whole else ("gap" if ra.interval else "not-reproduced"),
            derived=r"P(K_e) = P_0 + K_e P_1,\ A(K_e)^\top P + P A(K_e) \prec 0\ "
                    r"\forall K_e \in [K_{lo}, K_{hi}]",
            evidence=(f"parameter-dependent P certifies the ideal loop for K_e in "
                      f"{_fmt_iv(ra.interval)} N/m with B_e in {_fmt_iv(ra.B_e_range)} (tried "
                      f"{_fmt_iv(ra.tried_max)}); a common quadratic P only for "
                      f"{_fmt_iv(rc.interval)} N/m (first infeasible "
                      f"{_fmt_iv(rc.first_infeasible[0]) if rc.first_infeasible else '-'}); "
                      f"energy function residual {an.energy_residual:.2e}; full-order C1 "
                      f"loop (7 states, bulk-modulus mismatch): parameter-dependent P on "
                      f"{_fmt_iv(an.robust_full_affine.interval if an.robust_full_affine else None)}"
                      f", common P on "
                      f"{_fmt_iv(an.robust_full_common.interval if an.robust_full_common else None)}"
                      f"; pointwise stable on the tried range: {yes_no(ra.pointwise_stable)}"),
            consequence=((f"the paper takes the final value of (33) without showing "
                          f"stability; a parameter-dependent Lyapunov function shows the "
                          f"ideal loop stable for every constant K_e on "
                          f"{_fmt_iv(ra.interval)} N/m (covering {', '.join(kin) or 'none'} "
                          f"of the file's stiffnesses), so the final-value argument is valid "
                          f"there" if whole else
                          f"stability is certified only on {_fmt_iv(ra.interval)} N/m of the "
                          f"tried {_fmt_iv(ra.tried_max)} N/m (covering "
                          f"{', '.join(kin) or 'none'} of the file's stiffnesses); outside it "
                          f"the final-value argument of (33) is not backed")
                         + (f". A common P (stability under arbitrary time-variation of K_e) "
                            f"exists only on {_fmt_iv(rc.interval)} N/m"
                            if not (rc.feasible and rc.certificate is not None
                                    and rc.certificate.reverified) else
                            ". A common P covers the whole tried range as well")),
        ))
    if an.excitation is not None and an.rates is not None:
        r = an.rates
        K = an.adaptation_traj.get("K_e_hat")
        B = an.adaptation_traj.get("B_e_hat")
        th = np.asarray(an.adaptation_traj["theta_tilde"])
        lmin, lmax = float(r.predicted_min[-1]), float(r.predicted_max[-1])
        ratio = lmin / lmax if lmax > 0 else 0.0
        pe_ok = ratio >= PE_RATIO_THRESHOLD
        # weakest direction of the last window's Gamma^-1-weighted Gramian, in eta = G^-1/2 theta~
        Gh = np.diag(np.sqrt(an.gains["adaptation_gain"]))
        Mw = Gh @ (an.excitation.matrices[-1] / r.window) @ Gh
        _w, V_ = np.linalg.eigh(0.5 * (Mw + Mw.T))
        u = V_[:, 0]
        frac_B = float(u[1] ** 2 / (u @ u))
        weak = "B_e" if frac_B >= 0.5 else "K_e"
        K_true = float(K[-1] - th[-1, 0]) if K is not None else float("nan")
        B_true = float(B[-1] - th[-1, 1]) if B is not None else float("nan")
        err_K = float(abs(th[-1, 0]) / abs(K_true)) if K_true else float("nan")
        err_B = float(abs(th[-1, 1]) / abs(B_true)) if B_true else float("nan")
        t_end = float(an.excitation.t_start[-1] + r.window)
        if pe_ok:
            cons = (f"phi is exciting in the last window: the estimator contracts "
                    f"|Gamma^1/2 theta~| at between {lmin:.3g} and {lmax:.3g} 1/s there "
                    f"(observed {r.observed[-1]:.3g} 1/s); final relative errors K_e "
                    f"{err_K:.2e}, B_e {err_B:.2e}")
        else:
            cons = (f"Proposition 2's PE condition fails on this run: the weakly excited "
                    f"direction is mostly {weak} ({max(frac_B, 1 - frac_B):.0%} of V), so "
                    f"{weak}_hat need not converge; at t = {t_end:.3g} s the relative errors "
                    f"are K_e {err_K:.2e}, B_e {err_B:.2e}")
        out.append(Check(
            id="prop2-pe-on-run", equations=(21, 22, 24), section="lmi",
            claim="On the paper's adaptive run the regressor phi = (x_load - x_e, xdot_load) "
                  "is persistently exciting over the last window, as Proposition 2 needs for "
                  "K_e_hat -> K_e and B_e_hat -> B_e",
            verdict="confirmed" if pe_ok else "not-reproduced",
            derived=(r"\lambda_{\min}/\lambda_{\max}\Big(\Gamma^{-1/2}\tfrac1T\int_{t}^{t+T}"
                     r"\phi\phi^\top d\tau\,\Gamma^{-1/2}\Big) \ge "
                     + f"{PE_RATIO_THRESHOLD:g}"),
            evidence=(f"along {an.adaptation_source}, last window [{t_end - r.window:.3g}, "
                      f"{t_end:.3g}] s (T = {r.window} s): Gamma^-1-weighted Gramian "
                      f"eigenvalues {lmin:.3e} and {lmax:.3e} 1/s, ratio {ratio:.2e} "
                      f"(threshold {PE_RATIO_THRESHOLD:g}); weakest direction (K_e, B_e) = "
                      f"({abs(u[0]):.3g}, {abs(u[1]):.3g}) of eta = Gamma^1/2 theta~; observed rate of "
                      f"|Gamma^1/2 theta~| {r.observed[-1]:.3g} 1/s; estimates at the end "
                      f"K_e_hat = {float(K[-1]):.6g} (true {K_true:.6g}), B_e_hat = "
                      f"{float(B[-1]):.6g} (true {B_true:.6g})"),
            consequence=cons,
            extra={"gramian_ratio_last_window": ratio, "threshold": PE_RATIO_THRESHOLD,
                   "weak_direction": u.tolist()},
        ))
    return out
