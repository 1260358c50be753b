"""Figures of the time-domain simulation (the paper's Figs. 3-10 and the stability sweeps); drawing only."""

from __future__ import annotations

import zlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ..controllers import CONTROLLERS  # noqa: E402
from . import PlotFigure  # noqa: E402

__all__ = ["figures", "FIG_MODE"]

FIG_MODE = "continuous-Dp_alt"
_COLORS = {"C1": "tab:blue", "C2": "tab:orange", "C3": "tab:green", "C4": "tab:red"}
#: colours of controllers without one in _COLORS, in the registry's order (then cycled)
_SPARE_COLORS = ("tab:purple", "tab:brown", "tab:pink", "tab:gray", "tab:olive", "tab:cyan")


def _color(controller: str) -> str:
    """The declared colour of ``controller``, else the next spare one by its place in
    :data:`~hsea_analysis.controllers.CONTROLLERS` (a name outside it: by its CRC-32)."""
    if controller in _COLORS:
        return _COLORS[controller]
    rest = [c for c in CONTROLLERS if c not in _COLORS]
    i = rest.index(controller) if controller in rest else zlib.crc32(controller.encode())
    return _SPARE_COLORS[i % len(_SPARE_COLORS)]


def _label(run):
    if not run.failed:
        return run.controller
    why = run.message.split(": ", 1)[1].split(" (")[0].split(" at t")[0]
    return f"{run.controller} (FAILED at t = {run.t[-1]:.3g} s: {why})"


def _mark_failure(ax, run, y):
    if run.failed:
        ax.plot(run.t[-1], y[-1], "x", color=_color(run.controller), ms=9, mew=2)


def _mode_text(result, mode):
    """How a figure's runs were computed; says which values differ from the parameter file
    and why."""
    p = result.params
    file_dp = p.plant.D_p
    dp = result.D_p_alt if mode.endswith("Dp_alt") else file_dp
    rate = f"{1 / p.run.dt:.0f} Hz"
    how = "continuous control" if mode.startswith("continuous") else (
        f"sampled at {rate} (ZOH)")
    text = f"{how}, D_p = {dp:.3g} m³/rad"
    differs = []
    failed = [c for c in ("C1", "C2", "C3", "C4")
              if (r := result.runs.get(("sampled", "rigid", c))) is not None and r.failed]
    fails = (f" (with the file's values {', '.join(failed)} fail in the rigid run)"
             if failed else "")
    if dp != file_dp:
        differs.append(f"D_p = {dp:.3g} m³/rad instead of the parameter file's {file_dp:.3g} "
                       "m³/rad: the displacement of the D_p sweep at which most PID runs "
                       "(C2–C4) work")
    if mode.startswith("continuous"):
        differs.append(f"continuous control instead of the file's sampling at {rate}")
    if differs:
        text += (". Not the parameter file's values: " + "; ".join(differs) + fails +
                 ". The runs with the file's values are in the figure 'Force tracking, rigid "
                 "environment, the paper's gains and the assumed D_p'")
    return text


def _fig_reference(result):
    ref = result.reference_traces
    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(7, 7))
    names = ("F_r [N]", "dF_r/dt [N/s]", "d2F_r/dt2 [N/s^2]", "d3F_r/dt3 [N/s^3]")
    for k, ax in enumerate(axes):
        ax.plot(ref["t"], ref["F_r"][k], color="k")
        ax.set_ylabel(names[k])
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    return fig


def _fig_force(result, mode, scen, ctrls, what="force"):
    fig, ax = plt.subplots(figsize=(7, 4))
    first = result.runs[(mode, scen, ctrls[0])]
    if what == "force":
        ax.plot(first.t, first.F_r, "k--", lw=1.2, label="F_r")
    for c in ctrls:
        r = result.runs[(mode, scen, c)]
        y = {"force": r.F_s, "error": r.E, "x_p": r.x_p * 1e3}[what]
        ax.plot(r.t, y, color=_color(c),
                label=_label(r) + (": E = F_r - F_s" if what == "error" else ""))
        _mark_failure(ax, r, y)
        if what == "error":  # both force errors (issue 12): the contact-force error dashed
            ax.plot(r.t, r.E_contact, color=_color(c), ls="--", lw=0.9,
                    label=f"{r.controller}: F_r - F_e")
            _mark_failure(ax, r, r.E_contact)
    ax.set_xlabel("t [s]")
    ax.set_ylabel({"force": "spring force F_s [N]",
                   "error": "force error [N]: E = F_r - F_s (solid), F_r - F_e (dashed)",
                   "x_p": "x_p [mm]"}[what])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def _fig_estimates(result, mode, scen, ctrls):
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    first = result.runs[(mode, scen, ctrls[0])]
    axes[0].plot(first.t, first.K_e, "k--", lw=1.2, label="K_e (actual)")
    axes[1].axhline(result.params.environment.B_e, color="k", ls="--", lw=1.2,
                    label="B_e (actual)")
    for c in ctrls:
        r = result.runs[(mode, scen, c)]
        axes[0].plot(r.t, r.K_e_hat, color=_color(c), label=_label(r))
        axes[1].plot(r.t, r.B_e_hat, color=_color(c), label=_label(r))
        _mark_failure(axes[0], r, r.K_e_hat)
        _mark_failure(axes[1], r, r.B_e_hat)
    axes[0].set_ylabel("K_e_hat [N/m]")
    axes[1].set_ylabel("B_e_hat [N s/m]")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return fig


def _fig_sweeps(result):
    sw = result.sweeps
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.6))
    ax = axes[0]
    rows = [k for k in sw if k.startswith("D_p/C")]
    for i, k in enumerate(rows):
        g, ok = sw[k]["grid"], sw[k]["ok"]
        ax.scatter(g, [i] * len(g), c=["tab:green" if o else "tab:red" for o in ok], s=12)
    ax.axvline(result.params.plant.D_p, color="k", ls="--", lw=1, label="assumed D_p")
    ax.set_xscale("log")
    ax.set_yticks(range(len(rows)), [k[4:] for k in rows])
    ax.set_xlabel("D_p [m^3/rad]")
    ax.set_title("PID loops: works (green) / fails", fontsize=9)
    ax.legend(fontsize=7)
    for ax, key, xl, ref in ((axes[1], "k2/C1/rigid", "k2 [N s/m]", result.params.drc.k2),
                             (axes[2], "beta_p/C1/rigid", "plant beta_e [Pa]",
                              result.params.plant.beta_e)):
        g, ok = sw[key]["grid"], sw[key]["ok"]
        ax.scatter(g, [0] * len(g), c=["tab:green" if o else "tab:red" for o in ok], s=16)
        ax.axvline(ref, color="k", ls="--", lw=1, label="paper / assumed")
        ax.set_xscale("log")
        ax.set_yticks([])
        ax.set_xlabel(xl)
        ax.set_title(f"C1 at {1 / result.params.run.dt:.0f} Hz: works (green) / fails", fontsize=9)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def figures(result) -> list[PlotFigure]:
    """The figures of a :class:`hsea_analysis.sim.SimulationAnalysis`.

    Failed runs are drawn up to the failure time, marked with a cross and labelled with the
    reason, never dropped.  Figs. 4-10 are shown with the claims that cite them; the
    reference (Fig. 3) stays in this analysis's section: the claims citing Fig. 3 are judged
    on the paper's wording (a "linear ramp" with a third derivative; which derivatives the
    DRC law uses), and the figure draws the smooth ramp the toolkit assumed, not evidence
    they are judged on.
    """
    m = FIG_MODE
    mt = _mode_text(result, m)
    all4 = ("C1", "C2", "C3", "C4")
    env = result.params.environment
    fe = result.params.reading.force_error
    rate = f"{1 / result.params.run.dt:.0f} Hz"
    ke_ad = f"K_e = {env.K_e:.4g} N/m, B_e = {env.B_e:.4g} N s/m"
    ke_var = (f"K_e {env.K_e:.4g} -> {env.K_e_final:.4g} N/m at {env.t_switch:.3g} s")
    failed = [c for c in all4 if result.runs[("sampled", "rigid", c)].failed]
    failed_text = (f"{', '.join(failed)} fail (crosses mark where)" if failed
                   else "every controller completes the run")
    out = [
        # Fig. 3 with no claim, on purpose (see above): paper_figures=()
        PlotFigure("sim-fig3-reference", "F_r and its first three derivatives (Fig. 3 "
                   "equivalent; septic smoothstep of paper.toml).", _fig_reference(result),
                   paper_figures=()),
        PlotFigure("sim-fig4-rigid-force", f"Force tracking (spring force F_s against F_r), "
                   f"rigid environment (K_e = {env.K_e_rigid:.3g} N/m), C1-C4 (Fig. 4); {mt}.",
                   _fig_force(result, m, "rigid", all4), paper_figures=(4,)),
        PlotFigure("sim-fig5-rigid-error", "Force errors, rigid environment (Fig. 5): E = F_r "
                   "- F_s (solid) and the contact-force error F_r - F_e (dashed); the checks "
                   f"are judged on {'E = F_r - F_s' if fe == 'F_s' else 'F_r - F_e'} "
                   f"(reading.force_error = {fe}); {mt}.",
                   _fig_force(result, m, "rigid", all4, "error"), paper_figures=(5,)),
        PlotFigure("sim-fig6-rigid-xp", f"Impedance perturbation x_p, rigid environment, C1 "
                   f"and C2 (Fig. 6); {mt}.",
                   _fig_force(result, m, "rigid", ("C1", "C2"), "x_p"), paper_figures=(6,)),
        PlotFigure("sim-fig7-adaptive-force", f"Force tracking (F_s against F_r) with "
                   f"estimation, {ke_ad} (Fig. 7); {mt}.",
                   _fig_force(result, m, "adaptive", ("C1", "C2")), paper_figures=(7,)),
        PlotFigure("sim-fig8-adaptive-estimates", f"Estimates K_e_hat, B_e_hat (Fig. 8); {mt}.",
                   _fig_estimates(result, m, "adaptive", ("C1", "C2")), paper_figures=(8,)),
        PlotFigure("sim-fig9-variable-force", f"Force tracking (F_s against F_r), {ke_var} "
                   f"(Fig. 9); {mt}.",
                   _fig_force(result, m, "variable", ("C1", "C2")), paper_figures=(9,)),
        PlotFigure("sim-fig10-variable-estimates", "Estimates for the variable stiffness "
                   f"(Fig. 10); {mt}.",
                   _fig_estimates(result, m, "variable", ("C1", "C2")), paper_figures=(10,)),
        PlotFigure("sim-rigid-force-sampled-paper", "Force tracking (F_s against F_r), rigid "
                   "environment, the paper's gains and the assumed D_p; "
                   f"{_mode_text(result, 'sampled')}: {failed_text}.",
                   _fig_force(result, "sampled", "rigid", all4)),
        PlotFigure("sim-stability-sweeps", "Which unstated parameters make the paper's gains "
                   "work: D_p for the PID loops C2-C4, k2 and the plant's beta_e for the DRC "
                   f"sampled at {rate}.", _fig_sweeps(result), section="robustness"),
    ]
    return out
