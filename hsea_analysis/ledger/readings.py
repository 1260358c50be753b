"""Ledger checks of the paper's readings: K_s's unit, K_es for a rigid wall, Fig. 3's ramp."""

from __future__ import annotations

import sympy as sp

from ..checks import fmt, fmt_list
from ..model.hydraulics import series_stiffness
from ..model.reference import force_reference
from ._common import _check, _tex

__all__ = ["SIMILAR_FACTOR"]  # the checks register through @_check on import

SIMILAR_FACTOR = 10.0
"""'Similar' stiffnesses (section 4.3's K_e = 1e4 N/m 'similar to the HSEAs'): within this
factor of each other."""

_N_PER_MM = 1e3  # N/m in one N/mm


@_check("ks-unit-reading", [1], "K_s is the spring stiffness of SEA in [N/mm] (after (1)); "
        "Table 1 prints K_s = 10,000.")
def _ks_unit(params):
    K_e, F = params.environment.K_e, params.reference.F_max
    table = 10_000.0
    readings = {"N/m": table, "N/mm (as printed)": table * _N_PER_MM}
    rows, similar = [], {}
    for lab, Ks in readings.items():
        r = K_e / Ks
        similar[lab] = 1.0 / SIMILAR_FACTOR <= r <= SIMILAR_FACTOR
        rows.append(f"{lab}: K_s = {Ks:.3g} N/m, K_e/K_s = {r:.3g} (section 4.3's K_e = "
                    f"{K_e:.3g} N/m), K_es = {series_stiffness(K_e, Ks):.4g} N/m, spring "
                    f"deflection at F_max = {F:.3g} N: {fmt(F / Ks * 1e3, '.3g', 'mm')}")
    ok = similar["N/mm (as printed)"]
    return dict(
        verdict="confirmed" if ok else "erratum",
        printed=r"K_s = 10{,}000\ \mathrm{N/mm}",
        derived="" if ok else r"K_s = 10{,}000\ \mathrm{N/m}",
        evidence="; ".join(rows) + f" ('similar' = within a factor {SIMILAR_FACTOR:g})",
        consequence=("The printed unit agrees with section 4.3." if ok else
                     "Read in N/mm as printed, K_s = 1e7 N/m is a thousand times stiffer than "
                     "the environment section 4.3 calls 'similar to the HSEAs', and the spring "
                     "would deflect a hundredth of a millimetre: only N/m (the file's reading, "
                     f"K_s = {params.plant.K_s:.3g} N/m) agrees with the text."))


@_check("s42-kes-limit", [29], "If the environment stiffness is infinite or much greater than "
        "the stiffness of the HSEAs, then K_es ~ K_s (section 4.2).")
def _kes_limit(params):
    K_e, K_s = sp.symbols("K_e K_s", positive=True)
    K_es = K_e * K_s / (K_e + K_s)
    lim = sp.limit(K_es, K_e, sp.oo)
    ok = sp.simplify(lim - K_s) == 0
    Kr, Ks = params.environment.K_e_rigid, params.plant.K_s
    ratio = series_stiffness(Kr, Ks) / Ks
    return dict(
        verdict="confirmed" if ok else "erratum",
        printed=r"K_{es} \approx K_s",
        derived=r"\lim_{K_e\to\infty} " + _tex(K_es) + " = " + _tex(lim),
        evidence=(f"limit of K_es = {K_es} as K_e -> oo: {lim}; relative error of the "
                  f"approximation 1 - K_es/K_s = K_s/(K_e + K_s): at the file's K_e_rigid = "
                  f"{Kr:.3g} N/m it is {1 - ratio:.3g} (K_es/K_s = {ratio:.4g})"),
        consequence=("The limit holds; at a finite K_e the approximation errs by "
                     "K_s/(K_e + K_s)." if ok else "The limit of (29) is not K_s."))


@_check("fig3-linear-ramp", [18], "The desired trajectory is a linear ramp up profile, which "
        "has a third-order derivative (Fig. 3).")
def _linear_ramp(params):
    ref = params.reference
    t, F, t0, T = sp.symbols("t F_max t_0 T", positive=True)
    pieces = {"before": sp.Integer(0), "ramp": F * (t - t0) / T, "after": F}
    d3 = {k: sp.diff(v, t, 3) for k, v in pieces.items()}
    d1 = {k: sp.diff(v, t) for k, v in pieces.items()}
    jump = sp.simplify(d1["ramp"] - d1["before"])
    literal_ok = any(v != 0 for v in d3.values()) and jump == 0
    # the file's reading: a smooth ramp; its third derivative is continuous at the corners
    eps = 1e-7
    gaps = []
    for tc in (ref.t_start, ref.t_start + ref.t_rise):
        lo, hi = force_reference([tc - eps, tc + eps], ref, order=3)[3]
        gaps.append(abs(hi - lo))
    peak = float(abs(force_reference([ref.t_start + 0.5 * ref.t_rise], ref, order=3)[3]).max())
    return dict(
        verdict="confirmed" if literal_ok else "erratum",
        printed=r"F_r = F_{max} \frac{t - t_0}{T}\ \text{(linear ramp)}",
        derived=r"\dddot F_r = 0 \text{ on every piece; } \dot F_r \text{ jumps by } "
                + _tex(jump) + r" \text{ at } t_0",
        evidence=(f"third derivative of the pieces (before, ramp, after): "
                  f"{fmt_list([str(v) for v in d3.values()])}; first derivative jumps by {jump} at the "
                  f"corners, so the second and third derivatives there are impulses, not "
                  f"signals; the file's smooth ramp: |jump of d3F_r/dt3| across each corner "
                  f"{fmt_list(gaps, '.3g', 'N/s^3')} (peak {peak:.3g} N/s^3)"),
        consequence=("" if literal_ok else
                     "A linear ramp has no third derivative a controller can use (zero on each "
                     "piece, impulses at the corners): the sentence contradicts itself. The "
                     "runs use a smooth ramp (paper.toml's reading) whose derivatives up to "
                     "the third are continuous; its timing is an assumption envelope."))
