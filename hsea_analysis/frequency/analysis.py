"""The frequency analysis of one parameter set: FrequencyAnalysis and analyse (summary.json)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ..checks import Check
from ..params import Params
from .claims import (
    _check_ess,
    _check_margins,
    _check_passivity,
    _check_sampled,
    _check_stability,
)
from .full_order import _full_order
from .passivity import PassivityResult, _colgate_hogan_text, passivity_ideal
from .robustness import _robustness
from .study import GM_LIMIT_DB, PM_LIMIT_DEG
from .sweeps import (
    BodeData,
    IdealSweep,
    SampledSweep,
    _bode_data,
    _extremes,
    _filter_comparison,
    ideal_sweep,
    sampled_sweep,
)

__all__ = [
    "FrequencyAnalysis",
    "analyse",
]


@dataclass(frozen=True)
class FrequencyAnalysis:
    """Results of :func:`analyse`; ``summary()`` is the ``frequency`` section of summary.json."""

    params_title: str
    ideal: IdealSweep
    sampled: SampledSweep
    passivity: PassivityResult
    bode: BodeData
    full_order: Any = None
    robustness: Any = None
    notes: tuple = ()
    filter_comparison: dict = field(default_factory=dict)
    params: Any = field(default=None, repr=False)

    def summary(self) -> dict:
        """JSON-ready ``frequency`` section (field names of issue 4)."""
        fo = self.full_order
        rb = self.robustness
        pas = {"verdict": self.passivity.verdict,
               "bands": [list(b) for b in self.passivity.bands],
               "ideal": self.passivity.summary(),
               "colgate_hogan": _colgate_hogan_text(self.passivity)}
        if fo is not None and getattr(fo, "passivity", None):
            pas["full_order"] = [p.summary() for p in fo.passivity]
        return {
            "ideal_inner_loop": self.ideal.rows,
            "full_order": [] if fo is None else fo.rows,
            "sampled": self.sampled.rows + ([] if fo is None else fo.sampled_rows),
            "passivity": pas,
            "robustness": None if rb is None else rb.summary(),
            "limits": {"phase_margin_deg": PM_LIMIT_DEG, "gain_margin_db": GM_LIMIT_DB},
            "notes": list(self.notes) + ([] if fo is None else list(fo.notes)),
            "ideal_extremes": _extremes(self.ideal.rows),
            "sampled_extremes": _extremes(self.sampled.rows),
            "sampled_filter_comparison": self.filter_comparison,
        }

    def checks(self) -> list[Check]:
        """Ledger verdicts of the frequency analysis."""
        out = [_check_stability(self), _check_margins(self), _check_ess(self),
               _check_sampled(self), _check_passivity(self)]
        if self.full_order is not None:
            out += self.full_order.checks(self)
        if self.robustness is not None:
            out += self.robustness.checks()
        return out


def analyse(params: Params, K_e=None, B_e_values=None, full_order: bool = True,
            robustness: bool = True) -> FrequencyAnalysis:
    """Frequency-domain analysis of the paper's loop over environment stiffness.

    Parameters
    ----------
    params : Params
        Parameter set; everything is computed from it.
    K_e : array_like, optional
        Stiffness sweep [N/m]; default :func:`default_K_e_grid` (241 points, 1e2-1e9) plus
        the file's ``K_e``, ``K_e_rigid`` and ``K_e_final`` where they are not on it (their
        rows carry ``"from_file": true``).
    B_e_values : sequence of float, optional
        Dampings [N s/m]; default :func:`default_B_e_values`.
    full_order, robustness : bool
        Include the full-order loop and the robustness sweeps (when available).

    Returns
    -------
    FrequencyAnalysis
    """
    ideal = ideal_sweep(params, K_e, B_e_values)
    sampled = sampled_sweep(params, ideal)
    pas = passivity_ideal(params)
    notes = [
        ("Ideal inner loop (Proposition 1, x_cyl = x_c): L = G/Z_t broken at the force error E, "
        "G = Z_e K_s/(Z_e + K_s); x_r = F_r/K_es is a feedforward and does not enter L."),
        ("Margins follow python-control's stability_margins: gain margin as a ratio (null when "
        "infinite), phase margin in degrees at the gain crossover with the smallest |pm|."),
        ("Bandwidth is that of T = L/(1+L); F_s/F_r itself is biproper with high-frequency gain "
        "K_s/K_es >= 1 (the feedforward acts through the spring at once), so it has none."),
        ("m_load enters the ideal loop through Z_e; the bulk moduli and the pump displacement "
        "D_p do not appear in it at all (Proposition 1 removes the hydraulics)."),
        (f"Sampled loop: dt = {params.run.dt:g} s, ZOH on x_c, spring force sampled at t_k^-, "
        "impedance filter 1/Z_t by Tustin (the simulator advances its filter by forward "
        "Euler; sampled_filter_comparison gives the Tustin, ZOH and Euler loops)."),
        ("The default K_e grid also carries the file's K_e, K_e_rigid and K_e_final (rows with "
        "from_file = true)."),
    ]
    fo = None
    if full_order:
        fo = _full_order(params)
    rb = None
    if robustness:
        rb = _robustness(params, ideal)
    return FrequencyAnalysis(params.title, ideal, sampled, pas, _bode_data(params), fo, rb,
                             tuple(notes), _filter_comparison(params, ideal, sampled), params)
