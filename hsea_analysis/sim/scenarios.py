"""The simulation scenarios (rigid, adaptive, variable, known): packed parameters and initial state."""

from __future__ import annotations

import inspect

import numpy as np

from ..controllers import CONTROLLERS
from ..model.layout import CTRL_STATE_NAMES, NC, idx, pack
from ..model.plant import STATE_NAMES
from ..params import Params
from ..params.model import suggest

__all__ = ["SCENARIOS", "scenario_setup"]


SCENARIOS = ("rigid", "adaptive", "variable", "known")
_OVERRIDES = (set(inspect.signature(pack).parameters) - {"params"}) | {"K_e_hat0", "B_e_hat0",
                                                                        "x0"}


def _ctrl_id(controller: str) -> int:
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {CONTROLLERS}; got {controller!r}")
    return CONTROLLERS.index(controller) + 1


def scenario_setup(params: Params, scenario: str = "rigid", **overrides):
    """Packed parameters ``P`` and initial augmented state ``X0`` for a named scenario.

    Parameters
    ----------
    params : Params
        Parameter set.
    scenario : {"rigid", "adaptive", "variable", "known"}
        ``rigid``: ``K_e_rigid``, ``B_e_rigid``, estimates fixed at the true values (section 4.2).
        ``adaptive``: ``K_e``, ``B_e``, estimator (22) from ``K_e_hat0``, ``B_e_hat0`` (Figs. 7-8).
        ``variable``: as adaptive with ``K_e -> K_e_final`` at ``t_switch`` (Figs. 9-10): a
        step, or with ``reading.stiffness_change = "ramp"`` a linear change over
        ``reading.stiffness_change_duration``.
        ``known``: ``K_e``, ``B_e`` known exactly, no estimation (for comparison with the
        linear analysis).
    **overrides
        Passed to :func:`hsea_analysis.model.layout.pack` (``K_e``, ``B_e``, ``form``,
        ``d1_on``, ``drc_variant``, ``drc_robust``, ``beta_p``, ``beta_c``, ``D_p``, ``F_div``)
        plus ``K_e_hat0``, ``B_e_hat0`` and ``x0`` (initial plant state).

    Returns
    -------
    P : ndarray
    X0 : ndarray, shape (10,)
    """
    if scenario not in SCENARIOS:
        raise ValueError(f"scenario must be one of {SCENARIOS}; got {scenario!r}")
    unknown = set(overrides) - _OVERRIDES
    if unknown:
        bad = min(unknown)
        raise ValueError(f"unknown scenario override {bad!r}{suggest(bad, _OVERRIDES)}")
    env, ad = params.environment, params.adaptation
    ov = dict(overrides)
    K_hat0 = ov.pop("K_e_hat0", None)
    B_hat0 = ov.pop("B_e_hat0", None)
    x0 = ov.pop("x0", None)
    if scenario == "rigid":
        kw = dict(K_e=env.K_e_rigid, B_e=env.B_e_rigid, adapt=False)
    elif scenario == "known":
        kw = dict(K_e=env.K_e, B_e=env.B_e, adapt=False)
    elif scenario == "adaptive":
        kw = dict(K_e=env.K_e, B_e=env.B_e, adapt=True)
    else:
        rd = params.reading
        kw = dict(K_e=env.K_e, B_e=env.B_e, adapt=True, K_e_final=env.K_e_final,
                  t_switch=env.t_switch,
                  K_e_ramp=rd.stiffness_change_duration if rd.stiffness_change == "ramp" else 0.0)
    kw.update(ov)
    P = pack(params, **kw)
    if K_hat0 is None:
        K_hat0 = ad.K_e_hat0 if kw["adapt"] else P[idx("K_e")]
    if B_hat0 is None:
        B_hat0 = ad.B_e_hat0 if kw["adapt"] else P[idx("B_e")]
    X0 = np.zeros(5 + NC)
    if x0 is not None:
        x0 = np.asarray(x0, dtype=float)
        if x0.shape != (5,):  # a NaN in it is the kernel's to report (non-finite state)
            raise ValueError(f"x0 must be 5 numbers, the plant state {STATE_NAMES}; got "
                             f"{x0.tolist()!r}")
        X0[:5] = x0
    X0[5 + CTRL_STATE_NAMES.index("K_e_hat")] = K_hat0
    X0[5 + CTRL_STATE_NAMES.index("B_e_hat")] = B_hat0
    return P, X0
