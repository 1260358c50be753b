"""Figures of the Lyapunov certificates: decay rate vs k1, certified K_e intervals, excitation."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from . import PlotFigure

__all__ = ["figures", "decay_rate_figure", "robust_interval_figure", "excitation_figure"]


def decay_rate_figure(res) -> Figure:
    """Certified decay rate of the DRC error system against k1 (Proposition 1)."""
    s = res.k1_sweep
    fig = Figure(figsize=(6.5, 4.2), layout="constrained")
    ax = fig.subplots()
    ax.loglog(s["k1"], s["exact"], "k-", lw=2.5, alpha=0.35, label="exact  -max Re eig(A_z)")
    ax.loglog(s["k1"], s["lmi"], "C0o-", ms=4, label="LMI bisection lambda*")
    ax.loglog(s["k1"], s["identity"], "C2--", label="P = I/2 (paper's V3), cross terms kept")
    ax.loglog(s["k1"], s["paper"], "C3:", lw=2, label="paper: lambda stated in (17)")
    ax.axvline(res.gains["k1"], color="grey", lw=0.8, ls=":")
    ax.set_xlabel("k1 [1/s]")
    ax.set_ylabel("certified decay rate [1/s]")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"DRC error dynamics, k2/m_cyl = {res.gains['k2'] / res.gains['m_cyl']:g} 1/s, "
                 f"k3 + k3s2 = {res.gains['k3'] + res.gains['k3s2']:g} 1/s", fontsize=9)
    return fig


def robust_interval_figure(res) -> Figure:
    """Spectral abscissa of the ideal loop against K_e with the certified intervals shaded."""
    fig = Figure(figsize=(6.5, 4.2), layout="constrained")
    ax = fig.subplots()
    ax.semilogx(res.K_e_grid, res.abscissa_grid, "k-", lw=1.2,
                label="max Re eig (ideal loop, nominal B_e)")
    ymin = float(np.min(res.abscissa_grid))
    ra, rc = res.robust_affine, res.robust_common
    if ra is not None and ra.interval is not None:
        ax.axvspan(*ra.interval, color="C2", alpha=0.15,
                   label=f"P(K_e) = P0 + K_e P1 certified [{ra.interval[0]:.3g}, "
                         f"{ra.interval[1]:.3g}] N/m")
    if rc is not None and rc.interval is not None:
        ax.axvspan(*rc.interval, color="C0", alpha=0.45,
                   label=f"common P certified [{rc.interval[0]:.4g}, {rc.interval[1]:.4g}] N/m")
    for name, style in (("K_e", "C3--"), ("K_e_final", "C1--"), ("K_e_rigid", "C4--")):
        if name in res.K_e_marks:
            ax.axvline(res.K_e_marks[name], color=style[:2], ls="--", lw=0.8, label=name)
    ax.axhline(0.0, color="grey", lw=0.6)
    ax.set_ylim(1.1 * ymin, 0.05 * abs(ymin))
    ax.set_xlabel("K_e [N/m]")
    ax.set_ylabel("spectral abscissa [1/s]")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=7, loc="lower left")
    ax.set_title("Theorem 1 with the ideal inner loop: robust stability over K_e", fontsize=9)
    return fig


def excitation_figure(res) -> Figure:
    """Gain-weighted excitation of phi over windows and the convergence of the estimates."""
    r, tr = res.rates, res.adaptation_traj
    fig = Figure(figsize=(6.5, 5.5), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    tc = r.t_start + 0.5 * r.window
    ax1.semilogy(tc, np.maximum(r.predicted_max, 1e-16), "C0-",
                 label="lambda_max(G^1/2 R G^1/2)")
    ax1.semilogy(tc, np.maximum(r.predicted_min, 1e-16), "C3-",
                 label="lambda_min(G^1/2 R G^1/2)")
    obs = np.where(r.observed > 0, r.observed, np.nan)
    ax1.semilogy(tc, obs, "k.", ms=3, label="observed rate of |Gamma^1/2 theta~|")
    ax1.set_ylabel("rate [1/s]")
    ax1.grid(True, which="both", lw=0.3)
    ax1.legend(fontsize=7)
    ax1.set_title(f"Excitation over {r.window:g} s windows ({res.adaptation_source})",
                  fontsize=8)
    t = tr["t"]
    K_true = tr["K_e_hat"] - tr["theta_tilde"][:, 0]
    B_true = tr["B_e_hat"] - tr["theta_tilde"][:, 1]
    ax2.plot(t, tr["K_e_hat"] / K_true, "C0-", label="K_e_hat / K_e")
    ax2.plot(t, tr["B_e_hat"] / B_true, "C1-", label="B_e_hat / B_e")
    ax2.axhline(1.0, color="grey", lw=0.6)
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("estimate / true")
    ax2.grid(True, lw=0.3)
    ax2.legend(fontsize=7)
    return fig


def figures(res) -> list[PlotFigure]:
    """All figures of an :class:`hsea_analysis.lmi.LMIAnalysis`."""
    out = [
        PlotFigure("lmi-decay-rate-vs-k1",
         "Decay rate of the DRC error system certified by the LMI (bisection), the exact "
         "spectral abscissa, the rate the paper's V3 = |z|^2/2 certifies once the cross terms "
         "are kept, and the rate lambda that (17) states (read from the transcription), against k1 (other gains as in (36)).",
         decay_rate_figure(res)),
        PlotFigure("lmi-robust-K_e",
         "Ideal impedance loop: spectral abscissa against K_e and the K_e intervals certified "
         "by a parameter-dependent Lyapunov function (every constant K_e) and by one common "
         "quadratic function (also for K_e varying arbitrarily in time).",
         robust_interval_figure(res)),
    ]
    if res.rates is not None and res.adaptation_traj:
        out.append(PlotFigure("lmi-excitation",
                    "Excitation of the regressor phi = (x_load - x_e, xdot_load) of (21), weighted "
                    "by the adaptation gain, over sliding windows, with the observed convergence "
                    "rate of the estimator (22) and the estimates.",
                    excitation_figure(res)))
    return out
