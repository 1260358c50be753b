"""Figures of the frequency analysis: Bode across K_e, margins against K_e, pole map, passivity."""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter

from . import PlotFigure

__all__ = ["figures", "bode_figure", "margins_figure", "pole_map_figure", "passivity_figure",
           "robustness_figure"]


def _Ke_colors(K):
    norm = LogNorm(vmin=np.min(K), vmax=np.max(K))
    cmap = colormaps["viridis"]
    return norm, cmap


def bode_figure(res) -> Figure:
    """Bode magnitude and phase of L, S and F_s/F_r for several K_e (python-control style)."""
    b = res.bode
    fig = Figure(figsize=(9.0, 7.0), layout="constrained")
    axs = fig.subplots(3, 2, sharex=True)
    norm, cmap = _Ke_colors(b.K_e)
    nyq = np.pi / b.dt
    for k in range(b.K_e.size):
        c = cmap(norm(b.K_e[k]))
        lab = f"K_e = {b.K_e[k]:.0e} N/m"
        for row, (H, name) in enumerate(((b.L, "L = G/Z_t"), (b.S, "S = 1/(1+L)"),
                                         (b.Fs_Fr, "F_s/F_r"))):
            axs[row, 0].loglog(b.w, np.abs(H[k]), color=c, lw=1.2, label=lab if row == 0 else None)
            axs[row, 1].semilogx(b.w, np.unwrap(np.angle(H[k])) * 180 / np.pi, color=c, lw=1.2)
            axs[row, 0].set_ylabel(f"|{name}|")
            axs[row, 1].set_ylabel(f"arg {name} [deg]")
        axs[0, 0].loglog(b.w, np.abs(b.L_sampled[k]), color=c, lw=0.8, ls="--")
        axs[0, 1].semilogx(b.w, np.unwrap(np.angle(b.L_sampled[k])) * 180 / np.pi, color=c,
                           lw=0.8, ls="--")
    axs[0, 0].axhline(1.0, color="k", lw=0.6)
    axs[0, 1].axhline(-180.0, color="k", lw=0.6)
    for ax in axs.ravel():
        ax.axvline(nyq, color="grey", lw=0.6, ls=":")
        ax.grid(True, which="both", lw=0.3)
    for ax in axs[-1]:
        ax.set_xlabel("frequency [rad/s]")
    axs[0, 0].legend(fontsize=6, ncols=2)
    fig.suptitle(f"Ideal inner loop, B_e = {b.B_e[0]:g} N s/m (dashed: 1 kHz ZOH loop; "
                 "dotted: Nyquist frequency)", fontsize=9)
    return fig


def margins_figure(res) -> Figure:
    """Phase, gain, disk and delay margins against K_e, continuous and sampled."""
    fig = Figure(figsize=(9.0, 6.5), layout="constrained")
    axs = fig.subplots(2, 2, sharex=True)
    rows_c, rows_s = res.ideal.rows, res.sampled.rows
    B_vals = sorted({r["B_e"] for r in rows_c})
    styles = ["-", "--", ":", "-."]
    for j, Bv in enumerate(B_vals):
        for rows, col, tag in ((rows_c, "C0", "continuous"), (rows_s, "C3", "1 kHz")):
            sel = [r for r in rows if r["B_e"] == Bv]
            K = np.array([r["K_e"] for r in sel])

            def get(key, rows=sel):
                return np.array([np.nan if r[key] is None else r[key] for r in rows], float)

            lab = f"{tag}, B_e = {Bv:g}"
            ls = styles[j % len(styles)]
            axs[0, 0].semilogx(K, get("phase_margin_deg"), color=col, ls=ls, label=lab)
            gm = get("gain_margin_db")
            axs[0, 1].semilogx(K, np.where(np.isnan(gm), np.inf, gm), color=col, ls=ls)
            axs[1, 0].semilogx(K, get("disk_margin"), color=col, ls=ls)
            axs[1, 1].loglog(K, get("delay_margin_s"), color=col, ls=ls)
    ff = [r for r in rows_c if r.get("from_file")]
    if ff:
        axs[0, 0].semilogx([r["K_e"] for r in ff],
                           [np.nan if r["phase_margin_deg"] is None else r["phase_margin_deg"]
                            for r in ff], "D", color="k", ms=3, ls="none",
                           label="the file's K_e, K_e_rigid, K_e_final")
    fo = getattr(res, "full_order", None)
    if fo is not None and fo.rows:
        for ctrl, mk in (("C1", "o"), ("C2", "s")):
            sel = [r for r in fo.rows if r.get("controller") == ctrl]
            if sel:
                K = [r["K_e"] for r in sel]
                axs[0, 0].semilogx(K, [np.nan if r["phase_margin_deg"] is None else
                                       r["phase_margin_deg"] for r in sel], mk, color="C2",
                                   ms=4, ls="none", label=f"full order {ctrl}, loop at w_p")
    lim = res.summary()["limits"]
    axs[0, 0].axhline(lim["phase_margin_deg"], color="k", lw=0.6, ls=":")
    axs[0, 1].axhline(lim["gain_margin_db"], color="k", lw=0.6, ls=":")
    axs[0, 0].set_ylabel("phase margin [deg]")
    axs[0, 1].set_ylabel("gain margin [dB] (continuous: infinite)")
    axs[1, 0].set_ylabel("balanced disk margin alpha")
    axs[1, 1].set_ylabel("delay margin [s]")
    for ax in axs[-1]:
        ax.set_xlabel("K_e [N/m]")
    for ax in axs.ravel():
        ax.grid(True, which="both", lw=0.3)
    axs[0, 0].legend(fontsize=6)
    return fig


def pole_map_figure(res) -> Figure:
    """Closed-loop poles of the ideal loop over the sweep, coloured by K_e."""
    fig = Figure(figsize=(9.0, 4.2), layout="constrained")
    axs = fig.subplots(1, 2)
    P = res.ideal.poles
    K = res.ideal.loop.K_e
    norm, cmap = _Ke_colors(K)
    KK = np.repeat(K[:, None], P.shape[1], axis=1)
    for ax, zoom in zip(axs, (False, True)):
        sc = ax.scatter(P.real.ravel(), P.imag.ravel(), c=KK.ravel(), cmap=cmap, norm=norm, s=4)
        ax.axvline(0, color="k", lw=0.6)
        ax.set_xlabel("Re s [1/s]")
        ax.set_ylabel("Im s [rad/s]")
        ax.grid(True, lw=0.3)
        if zoom:
            ax.set_xlim(-20, 1)
            ax.set_ylim(-80, 80)
            ax.set_title("near the imaginary axis", fontsize=9)
        else:
            ax.set_xscale("symlog", linthresh=1.0)
            ax.set_yscale("symlog", linthresh=1.0)
            ax.set_title("ideal inner loop, all poles", fontsize=9)
    fig.colorbar(sc, ax=axs, label="K_e [N/m]")
    return fig


def passivity_figure(res) -> Figure:
    """Re Y(jw) of the port admittance the environment sees (ideal and full-order)."""
    fig = Figure(figsize=(7.0, 4.0), layout="constrained")
    ax = fig.subplots()
    items = [res.passivity]
    fo = getattr(res, "full_order", None)
    if fo is not None and getattr(fo, "passivity", None):
        items += list(fo.passivity)
    for k, p in enumerate(items):
        scale = np.max(np.abs(p.re_Y)) or 1.0
        ax.semilogx(p.w, p.re_Y / scale, color=f"C{k}", label=f"{p.label}: {p.verdict}")
        for lo, hi in p.bands:
            ax.axvspan(lo, hi, color=f"C{k}", alpha=0.15)
    ax.axhline(0, color="k", lw=0.6)
    ax.set_yscale("symlog", linthresh=1e-6)
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("Re Y(jw) / max |Re Y|")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=7)
    ax.set_title("Port admittance V_load/F_env (shaded: Re Y < 0)", fontsize=9)
    return fig


def robustness_figure(res) -> Figure | None:
    """Phase margin against bulk-modulus mismatch, m_load and D_p (full-order loop)."""
    rb = getattr(res, "robustness", None)
    if rb is None or not rb.sweeps:
        return None
    names = list(rb.sweeps)
    fig = Figure(figsize=(3.2 * len(names), 3.6), layout="constrained")
    axs = np.atleast_1d(fig.subplots(1, len(names)))
    for ax, name in zip(axs, names):
        sw = rb.sweeps[name]
        x = np.asarray(sw["values"], float)
        for lab, pm in sw["phase_margin_deg"].items():
            ax.semilogx(x, [np.nan if v is None else v for v in pm], marker=".", label=lab)
        ax.axhline(rb.pm_limit, color="k", lw=0.6, ls=":")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel(f"{name} [{sw['unit']}]" if sw["unit"] else
                      "plant / controller bulk modulus" if name == "beta_ratio" else name)
        ax.set_ylabel("phase margin [deg]")
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=6)
    return fig


def figures(result) -> list[PlotFigure]:
    """All figures of a :class:`hsea_analysis.frequency.FrequencyAnalysis`."""
    out = [
        PlotFigure("bode_across_Ke", "Bode magnitude and phase of the ideal loop gain L, the "
                   "sensitivity S and F_s/F_r for several environment stiffnesses (dashed: the "
                   "1 kHz sampled loop).", bode_figure(result)),
        PlotFigure("margins_vs_Ke", "Phase, gain, disk and delay margins against K_e for the "
                   "continuous and the 1 kHz loops (dotted: 30 deg and 6 dB).",
                   margins_figure(result)),
        PlotFigure("pole_map_Ke", "Closed-loop poles of the ideal loop over the K_e sweep, "
                   "coloured by K_e.", pole_map_figure(result)),
        PlotFigure("passivity_port", "Real part of the driving-point admittance seen by the "
                   "environment; positive real means stable coupling with every passive "
                   "environment.", passivity_figure(result)),
    ]
    rf = robustness_figure(result)
    if rf is not None:
        out.append(PlotFigure("robustness_margins", "Phase margin of the full-order loop "
                              "against the bulk-modulus mismatch, m_load and the pump "
                              "displacement D_p.", rf, section="robustness"))
    return out
