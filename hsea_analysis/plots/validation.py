"""Figures of the linear-against-nonlinear validation: e_ss over K_e, step overlay, empirical Bode."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from . import PlotFigure

__all__ = ["figures", "ess_figure", "step_figure", "bode_figure"]


def ess_figure(res) -> Figure:
    """Simulated steady-state error against the corrected and printed (34) over K_e."""
    sw = res.ess["C1 continuous"]
    d = sw.dense
    fig = Figure(figsize=(6.8, 5.6), layout="constrained")
    ax, axr = fig.subplots(2, 1, sharex=True, height_ratios=(2.2, 1))
    Kh = sw.cases["wrong_estimate"]["K_e_hat"][0]
    ax.semilogx(d["K_e"], np.abs(d["wrong_estimate"]), "k-", lw=1.2,
                label=f"|e_ss| (34) corrected, K_e_hat = {Kh:g} N/m")
    ax.semilogx(d["K_e"], np.abs(d["x_e_offset_printed"]), "C3:", lw=1.5,
                label="|e_ss| printed (34), x_e != 0, K_e known")
    marks = {"wrong_estimate": ("C0o", "simulator, d1 on"),
             "wrong_estimate_no_d1": ("C1x", "simulator, d1 off")}
    for lab, (st, name) in marks.items():
        if lab in sw.cases:
            c = sw.cases[lab]
            ok = c["status"] == 0
            ax.semilogx(sw.K_e[ok], c["sim_abs"][ok], st, ms=5, mfc="none", label=name)
    c = sw.cases["x_e_offset"]
    ok = c["status"] == 0
    ax.semilogx(c["K_e"][ok], np.maximum(c["sim_abs"][ok], 1e-12), "C2s", ms=4, mfc="none",
                label=f"simulator, x_e = {c['x_e']:g} m, K_e known (corrected: 0)")
    ax.set_yscale("symlog", linthresh=1e-3)
    ax.set_ylabel("steady-state |E| [N]")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=7, loc="center right")
    ax.set_title(f"{sw.controller} ({sw.mode}): mean |E| over the last second of "
                 f"{sw.t_final:g} s runs", fontsize=9)
    for lab, st in (("wrong_estimate", "C0o"), ("wrong_estimate_no_d1", "C1x")):
        if lab in sw.cases:
            rows = sw.rows(lab)
            K = np.array([r["K_e"] for r in rows])
            rel = np.abs(np.array([r["rel_diff"] for r in rows], float))
            good = np.isfinite(rel)
            axr.loglog(K[good], np.maximum(rel[good], 1e-16), st, ms=4, mfc="none")
    axr.axhline(res.tolerances["e_ss_rel"], color="grey", ls="--", lw=0.8, label="tolerance")
    axr.set_xlabel("K_e [N/m]")
    axr.set_ylabel("relative difference")
    axr.grid(True, which="both", lw=0.3)
    axr.legend(fontsize=7)
    return fig


def step_figure(res) -> Figure:
    """Small force step about the operating point: simulator against the linear models."""
    n = len(res.steps)
    fig = Figure(figsize=(6.8, 2.9 * n + 0.4), layout="constrained")
    axes = np.atleast_2d(fig.subplots(n, 2, squeeze=False))
    for (lab, st), (ax, axd) in zip(res.steps.items(), axes):
        ax.plot(st.t, st.dF_r, color="grey", lw=0.8, label="F_r - F0")
        ax.plot(st.t, st.dF_s["simulator"], "k-", lw=2.2, alpha=0.5, label="simulator")
        ax.plot(st.t, st.dF_s["ideal"], "C0--", lw=1.2, label="ideal loop (Theorem 1)")
        ax.plot(st.t, st.dF_s["full_order"], "C3:", lw=1.5, label="full-order linearisation")
        ax.set_ylabel("F_s - F0 [N]")
        ax.set_title(f"{lab}: {st.dF:g} N step about {st.F0:g} N", fontsize=9)
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7)
        for k, style in (("ideal", "C0-"), ("full_order", "C3-")):
            axd.semilogy(st.t, np.maximum(np.abs(st.dF_s["simulator"] - st.dF_s[k]) / st.dF,
                                          1e-14), style, lw=0.9, label=k.replace("_", "-"))
        axd.set_ylabel("|difference| / step")
        axd.grid(True, which="both", lw=0.3)
        axd.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    return fig


def _branch(phase_deg, ref_deg):
    """Shift ``phase_deg`` by multiples of 360 deg to lie nearest ``ref_deg`` (display only)."""
    return phase_deg - 360.0 * np.round((phase_deg - ref_deg) / 360.0)


def bode_figure(res) -> Figure:
    """Empirical F_s/F_r (sine fits) on the linear Bode plots, magnitude and phase."""
    fig = Figure(figsize=(6.8, 7.6), layout="constrained")
    axm, axp = fig.subplots(2, 1, sharex=True)
    drawn_ideal = []
    for i, (lab, fr) in enumerate(res.freq.items()):
        col = f"C{i}"
        wd = fr.omega_dense
        key = (fr.omega_dense[0], fr.omega_dense[-1], complex(fr.H_ideal_dense[0]),
               complex(fr.H_ideal_dense[-1]))
        if key not in drawn_ideal:
            drawn_ideal.append(key)
            axm.semilogx(wd, 20 * np.log10(np.abs(fr.H_ideal_dense)), "-", color=col, lw=3.5,
                         alpha=0.25, label=f"ideal loop (x_cyl = x_c), K_e = "
                                           f"{fr.K_e:.3g} N/m")
            axp.semilogx(wd, np.degrees(np.unwrap(np.angle(fr.H_ideal_dense))), "-",
                         color=col, lw=3.5, alpha=0.25)
        ph_full = np.degrees(np.unwrap(np.angle(fr.H_full_dense)))
        axm.semilogx(wd, 20 * np.log10(np.abs(fr.H_full_dense)), "--", color=col, lw=1.2,
                     label=f"{lab}: full-order linearisation")
        ok = fr.status == 0
        axm.semilogx(fr.omega[ok], 20 * np.log10(np.abs(fr.H_sim[ok])), "o", color=col, ms=5,
                     mfc="none", label=f"{lab}: simulator (sine fits)")
        axp.semilogx(wd, ph_full, "--", color=col, lw=1.2)
        ref = np.interp(np.log(fr.omega[ok]), np.log(wd), ph_full)
        axp.semilogx(fr.omega[ok], _branch(np.degrees(np.angle(fr.H_sim[ok])), ref), "o",
                     color=col, ms=5, mfc="none")
    axm.set_ylabel("|F_s/F_r| [dB]")
    axp.set_ylabel("phase [deg]")
    axp.set_xlabel("omega [rad/s]")
    for ax in (axm, axp):
        ax.grid(True, which="both", lw=0.3)
    fig.legend(*axm.get_legend_handles_labels(), loc="outside lower center", ncol=2, fontsize=6.5)
    return fig


def figures(res) -> list[PlotFigure]:
    """The figures of a :class:`hsea_analysis.validation.ValidationAnalysis`."""
    from ..validation.claims import _check_ess_printed

    if not all("C1 continuous" in d for d in (res.ess, res.steps, res.freq)):
        return []          # the comparisons did not run (the checks say why)
    sw = res.ess["C1 continuous"]
    fr = res.freq["C1 continuous"]
    w = fr.worst()
    xe = sw.cases["x_e_offset"]["x_e"]
    printed = {
        "erratum": "where the printed (34) predicts an error the simulator does not show",
        "confirmed": "where the simulator follows the printed (34)",
        "not-reproduced": "where the simulator follows neither form of (34)",
        "untestable": "where the simulator cannot tell the two forms of (34) apart",
    }[_check_ess_printed(res).verdict]
    F_r = getattr(res, "ess_F_r", None)
    out = [
        PlotFigure("validation-ess",
         f"Steady-state force error of the nonlinear simulator ({sw.controller}, {sw.mode}) "
         "against Theorem 1's e_ss (34) over K_e, with a frozen wrong stiffness estimate (non-zero "
         f"prediction), and with the environment at x_e = {xe:g} m {printed}"
         + (f"; final reference force {F_r:g} N" if F_r is not None
            and F_r != res.params.reference.F_max else "") + ".",
         ess_figure(res)),
        PlotFigure("validation-step",
         "Small force step about the operating point: nonlinear simulator, ideal loop "
         "(x_cyl = x_c) and full-order linearisation; right, the differences over the step size.",
         step_figure(res)),
        PlotFigure("validation-bode",
         f"Empirical frequency response F_s/F_r of the nonlinear simulator (least-squares sine "
         f"fits, markers) on the linear Bode plots. C1 continuous: within "
         f"{w['max_abs_d_mag_db']:.2g} dB and {w['max_abs_d_phase_deg']:.2g} deg of the ideal "
         "loop.",
         bode_figure(res)),
    ]
    return out
