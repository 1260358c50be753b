"""Robustness sweeps: margins against the bulk-modulus ratio, m_load and D_p."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..checks import Check
from ..params import Params
from .claims import _check_beta, _check_pump_displacement
from .full_order import study_loop
from .ideal import ideal_loop
from .polys import _asymptotically_stable, closed_loop_poles
from .stability_margins import margins
from .study import (
    BETA_RATIO_RANGE,
    D_P_FACTOR_RANGE,
    GM_LIMIT_DB,
    M_LOAD_FACTOR_RANGE,
    PM_LIMIT_DEG,
    ROBUSTNESS_FORCE_FRACTION,
    ROBUSTNESS_POINTS,
)
from ..checks import num
from .sweeps import IdealSweep, _with_values

__all__ = [
    "RobustnessStudy",
]


@dataclass(frozen=True)
class RobustnessStudy:
    """Margins against the plant/controller bulk-modulus ratio, m_load and D_p.

    ``sweeps[name]`` holds ``values`` (the swept quantity), ``unit``, and per loop label
    (``ideal``, ``C1 w_p``, ``C2 w_p``, ``C2 E``, ``C1 w_p 1 kHz`` ...) the lists
    ``phase_margin_deg``, ``gain_margin_db`` and ``stable``.
    """

    sweeps: dict
    point: dict
    pm_limit: float = PM_LIMIT_DEG
    gm_limit_db: float = GM_LIMIT_DB

    def summary(self) -> dict:
        out = {"operating_point": self.point, "limits": {"phase_margin_deg": self.pm_limit,
                                                         "gain_margin_db": self.gm_limit_db}}
        for name, sw in self.sweeps.items():
            out[name] = {**sw, "below_limits": self.below(name)}
        return out

    def below(self, name: str) -> dict:
        """Swept values where a loop is unstable or has pm < limit or |gm| < limit (dB)."""
        sw = self.sweeps[name]
        res = {}
        for lab in sw["phase_margin_deg"]:
            bad = []
            for v, pm, gm, st in zip(sw["values"], sw["phase_margin_deg"][lab],
                                     sw["gain_margin_db"][lab], sw["stable"][lab]):
                if st is None:  # operating point not computable: no verdict either way
                    continue
                if (not st) or (pm is not None and pm < self.pm_limit) or (
                        gm is not None and abs(gm) < self.gm_limit_db):
                    bad.append(v)
            res[lab] = bad
        return res

    def checks(self) -> list[Check]:
        out = _check_beta(self)
        dp = self.sweeps.get("D_p")
        if dp is not None and "C2 w_p" in dp["stable"]:
            out.append(_check_pump_displacement(self, dp))
        return out


def _robustness(params: Params, ideal: IdealSweep = None, n: int = ROBUSTNESS_POINTS
                ) -> RobustnessStudy:
    """Sweep the bulk-modulus ratio, m_load and D_p about the nominal operating point."""
    K, B = params.environment.K_e, params.environment.B_e
    F, x = ROBUSTNESS_FORCE_FRACTION * params.reference.F_max, 0.0
    dt = params.run.dt
    pl = params.plant
    sweeps = {
        "beta_ratio": ("", np.geomspace(*BETA_RATIO_RANGE, n),
                       lambda p, v: p.replace("plant", beta_e=v * p.controller.beta_e)),
        "m_load": ("kg", pl.m_load * np.geomspace(*M_LOAD_FACTOR_RANGE, n),
                   lambda p, v: p.replace("plant", m_load=v)),
        "D_p": ("m^3/rad", _with_values(pl.D_p * np.geomspace(*D_P_FACTOR_RANGE, n), [pl.D_p]),
                lambda p, v: p.replace("plant", D_p=v)),
    }
    out = {}
    for name, (unit, values, apply) in sweeps.items():
        res = {k: {} for k in ("phase_margin_deg", "gain_margin_db", "stable")}

        def put(lab, pm, gm, st, res=res):
            res["phase_margin_deg"].setdefault(lab, []).append(num(pm))
            g = float(gm)
            res["gain_margin_db"].setdefault(lab, []).append(
                num(20 * math.log10(g)) if math.isfinite(g) and g > 0 else None)
            res["stable"].setdefault(lab, []).append(None if st is None else bool(st))

        for v in values:
            p = apply(params, float(v))
            il = ideal_loop(p, [K], [B])
            mi = margins(il.L)
            put("ideal", mi.pm[0], mi.gm[0], bool(_asymptotically_stable(closed_loop_poles(il.char))[0]))
            for ctrl in ("C1", "C2"):
                try:
                    fo = study_loop(p, ctrl, K, B, F, x)
                except ValueError:
                    # no equilibrium there: recorded as not computed (None), not as unstable
                    put(f"{ctrl} w_p", np.nan, np.nan, None)
                    if ctrl == "C2":
                        put(f"{ctrl} E", np.nan, np.nan, None)
                    put(f"{ctrl} w_p 1 kHz", np.nan, np.nan, None)
                    continue
                m = margins(fo.loop_wp())
                put(f"{ctrl} w_p", m.pm[0], m.gm[0],
                    bool(_asymptotically_stable(np.linalg.eigvals(fo.A)[None])[0]))
                if ctrl == "C2":
                    mE = margins(fo.loop_E())
                    put(f"{ctrl} E", mE.pm[0], mE.gm[0],
                        bool(_asymptotically_stable(np.linalg.eigvals(fo.A)[None])[0]))
                Ld = fo.loop_wp(dt)
                Ad = Ld.closed_loop_A()
                md = margins(Ld)
                put(f"{ctrl} w_p 1 kHz", md.pm[0], md.gm[0],
                    bool(_asymptotically_stable(np.linalg.eigvals(Ad[0])[None], dt)[0]))
        out[name] = {"values": [float(v) for v in values], "unit": unit, **res}
    point = {"K_e": K, "B_e": B, "F_op": F, "x_cyl": x,
             "controller_beta_e": params.controller.beta_e, "D_p": pl.D_p,
             "m_load": pl.m_load, "plant_beta_e": pl.beta_e}
    return RobustnessStudy(out, point)
