"""Linearisation of the DRC position loop of Proposition 1: the plant (8) under C1 with the command ``x_c`` given.

No impedance filter, no disturbance: the 5-state plant with the **plant's** bulk modulus, the DRC
(9)-(13) with the **controller's**, at rest with the piston held at a constant ``x_c``.  The
Jacobians are the sympy-generated ``jacobians_C1pos_<variant>`` of
:mod:`hsea_analysis.linear._generated` (see :mod:`hsea_analysis._linearize_codegen`).
"""

from __future__ import annotations

import numpy as np

from ..model.equilibrium import rest_at_x_cyl
from ..model.layout import DRC_VARIANTS, idx, pack
from ..params import Params
from . import _generated as _g
from .loop import _args

__all__ = ["drc_position_jacobian"]


def drc_position_jacobian(params: Params, variant: str = "consistent", *, x_c: float = 0.0,
                          beta_c: float | None = None, robust: str = "printed") -> np.ndarray:
    """Closed-loop Jacobian ``d xdot / d x`` (5 x 5) of plant + DRC at rest with ``x_cyl = x_c``.

    Parameters
    ----------
    params : Params
        Parameter set; the environment ``(K_e, B_e, x_e)`` of the file.
    variant : {"consistent", "backstepping", "printed"}
        DRC step-2 law (:mod:`hsea_analysis.controllers._codegen`).
    x_c : float
        Constant commanded piston position [m]; the state is
        ``(x_load, x_c, 0, 0, F_1)`` with :func:`~hsea_analysis.model.equilibrium.rest_at_x_cyl`.
    beta_c : float, optional
        The controller's bulk modulus [Pa]; default ``controller.beta_e``.  Pass
        ``plant.beta_e`` for matched hydraulics.
    robust : {"printed", "corrected"}
        Robust gain ``k3s2`` (printed sign) or ``|k3s2|``.

    Returns
    -------
    numpy.ndarray, shape (5, 5)
        ``J_X + J_w L_X`` in the state layout of :mod:`hsea_analysis.model.plant`, evaluated at
        the pump speed the law commands there.
    """
    if variant not in DRC_VARIANTS:
        raise ValueError(f"variant must be one of {DRC_VARIANTS}; got {variant!r}")
    P = pack(params, drc_variant=variant, drc_robust=robust, beta_c=beta_c)
    ks2 = abs(P[idx("k3s2")]) if robust == "corrected" else P[idx("k3s2")]
    par = _args(P, ks2, params.pid_position)
    x_load, F1 = rest_at_x_cyl(float(x_c), P[idx("x_e")], P[idx("K_e")], P[idx("K_s")])
    X = (x_load, float(x_c), 0.0, 0.0, F1)
    r = (float(x_c), 0.0, 0.0, 0.0)
    fn = getattr(_g, f"jacobians_C1pos_{variant}")
    w_c = fn(*X, 0.0, *r, *par)[5]   # the command does not depend on the pump input argument
    JX, Jw, _, LX, _, _ = fn(*X, w_c, *r, *par)
    return np.array(JX, float) + np.outer(np.array(Jw, float), np.array(LX, float))
