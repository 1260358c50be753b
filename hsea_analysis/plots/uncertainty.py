"""Figures of the uncertainty study: probability per claim, Sobol' indices, deciding-parameter scatter."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from . import PlotFigure

__all__ = ["deciding_parameters", "figures", "probability_figure", "scatter_figure",
           "sensitivity_figure"]


def _per_criterion(claims: list) -> list:
    """One entry per criterion (claims sharing a criterion share its numbers)."""
    seen, out = set(), []
    for c in claims:
        if c["criterion"] not in seen:
            seen.add(c["criterion"])
            out.append({**c, "ids": [d["id"] for d in claims
                                     if d["criterion"] == c["criterion"]]})
    return out


def deciding_parameters(entry: dict, names: list) -> list:
    """The two parameters with the largest total index (the first two when none is known)."""
    ranked = [s["parameter"] for s in entry["sensitivity"] if s["ST"] is not None]
    rest = [n for n in names if n not in ranked]
    return (ranked + rest)[:2]


def probability_figure(summary: dict) -> Figure:
    """Probability that each claim holds, with its 95 % interval."""
    claims = summary["claims"]
    fig = Figure(figsize=(6.5, 0.5 + 0.45 * max(1, len(claims))), layout="constrained")
    ax = fig.subplots()
    y = np.arange(len(claims))[::-1]
    for yi, c in zip(y, claims):
        lo, hi = c["ci95"]
        p = c["p_holds"] if c["p_holds"] is not None else np.nan
        ax.plot([lo, hi], [yi, yi], "k-", lw=2)
        ax.plot([p], [yi], "o", color="C2" if p >= 0.5 else "C3", ms=7)
    ax.set_yticks(y, [f"{c['id']} ({c['criterion']})" for c in claims], fontsize=7)
    ax.set_xlim(-0.02, 1.02)
    ax.set_xlabel("probability the claim holds (dot) and 95 % interval (Wilson)")
    ax.grid(True, axis="x", lw=0.3)
    ax.set_title(f"{summary['samples']} samples of the declared uncertainty", fontsize=9)
    return fig


def sensitivity_figure(summary: dict) -> Figure:
    """First-order and total Sobol' indices of each criterion's quantity."""
    entries = _per_criterion(summary["claims"])
    names = [p["parameter"] for p in summary["parameters"]]
    fig = Figure(figsize=(6.5, 0.8 + 2.2 * max(1, len(entries))), layout="constrained")
    axes = np.atleast_1d(fig.subplots(max(1, len(entries)), 1, squeeze=False)[:, 0])
    x = np.arange(len(names))
    for ax, e in zip(axes, entries):
        s = {d["parameter"]: d for d in e["sensitivity"]}
        s1 = [s[n]["S1"] if s[n]["S1"] is not None else np.nan for n in names]
        st = [s[n]["ST"] if s[n]["ST"] is not None else np.nan for n in names]
        ax.bar(x - 0.2, s1, 0.4, color="C0", label="S1 (first order)")
        ax.bar(x + 0.2, st, 0.4, color="C1", label="ST (total)")
        if all(np.isnan(st)):
            ax.text(0.5, 0.5, "quantity constant over the samples: no index",
                    transform=ax.transAxes, ha="center", fontsize=8)
        ax.set_xticks(x, [n.split(".")[-1] for n in names], fontsize=7)
        vals = [v for v in s1 + st if not np.isnan(v)] + [0.0, 1.0]
        ax.set_ylim(min(vals) - 0.05, max(vals) + 0.05)  # estimates may leave [0, 1] at small N
        ax.set_title(f"{e['criterion']}: {e['quantity']}", fontsize=8)
        ax.grid(True, axis="y", lw=0.3)
        ax.legend(fontsize=7, loc="upper right")
    return fig


def scatter_figure(summary: dict, scatter: dict) -> Figure:
    """The two deciding parameters of each criterion, each sample coloured by its verdict."""
    entries = _per_criterion(summary["claims"])
    names = scatter["parameters"]
    units = {p["parameter"]: p["unit"] for p in summary["parameters"]}
    V = np.asarray(scatter["values"], dtype=float)
    feas = np.asarray(scatter["feasible"], dtype=bool)
    n = max(1, len(entries))
    fig = Figure(figsize=(6.5, 3.2 * ((n + 1) // 2)), layout="constrained")
    axes = np.atleast_1d(fig.subplots((n + 1) // 2, 2, squeeze=False).ravel())
    logs = {p["parameter"]: p["law"] == "loguniform" for p in summary["parameters"]}
    for ax, e in zip(axes, entries):
        if len(names) < 2 or not len(V):
            ax.set_axis_off()
            continue
        a, b = deciding_parameters(e, names)
        ia, ib = names.index(a), names.index(b)
        h = np.asarray(scatter["holds"][e["criterion"]], dtype=bool)
        for mask, col, lab in ((feas & h, "C2", "holds"), (feas & ~h, "C3", "fails"),
                               (~feas, "0.6", "infeasible")):
            if mask.any():
                ax.scatter(V[mask, ia], V[mask, ib], s=6, color=col, label=lab)
        ax.set_xscale("log" if logs.get(a) else "linear")
        ax.set_yscale("log" if logs.get(b) else "linear")
        ax.set_xlabel(f"{a} [{units.get(a, '')}]", fontsize=7)
        ax.set_ylabel(f"{b} [{units.get(b, '')}]", fontsize=7)
        ax.set_title(e["criterion"], fontsize=8)
        ax.legend(fontsize=6)
    for ax in axes[len(entries):]:
        ax.set_axis_off()
    return fig


def figures(res) -> list[PlotFigure]:
    """The study's figures; ``res`` a StudyResult (or with ``summary()`` and ``scatter``)."""
    summary = res.summary()
    if not summary["claims"]:
        return []
    return [
        PlotFigure("uncertainty-probability",
         "Probability that each claim holds over the declared uncertainty, with its 95 % "
         "Wilson interval.", probability_figure(summary)),
        PlotFigure("uncertainty-sensitivity",
         "First-order (S1) and total (ST) Sobol' indices of each criterion's continuous "
         "quantity over the declared parameters (SALib).", sensitivity_figure(summary)),
        PlotFigure("uncertainty-scatter",
         "The samples over the two parameters with the largest total index, coloured by "
         "whether the criterion holds.", scatter_figure(summary, res.scatter)),
    ]
