"""Proposition 1 (eqs. (9)-(17)): the DRC error dynamics, their decay rate and ultimate bounds.

The full 5-state position loop (:func:`closed_loop_jacobian`) is the generated linearisation
:func:`hsea_analysis.linear.position.drc_position_jacobian`; this module only names its laws.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..linear.position import drc_position_jacobian
from ..params import Params
from .certificates import (
    _LOCK,
    _SOLVERS,
    _scaled,
    _solve,
    diagonal_scaling,
    rate_certified_by,
    spectral_abscissa,
)

__all__ = [
    "DRC_LAWS",
    "Z_NAMES",
    "Z_UNITS",
    "UltimateBounds",
    "closed_loop_jacobian",
    "compare_bound_with_trajectory",
    "disturbance_sup",
    "ultimate_bounds",
    "z_dynamics_matrix",
]

Z_NAMES = ("z1", "z2", "z3")
Z_UNITS = ("m", "m/s", "N")

# Names against the controllers' (hsea_analysis.controllers.drc, ``drc_variant`` and
# ``drc_robust``): every law here keeps the printed robust term ``- k3s2 z3`` (the printed
# sign of k3s2), i.e. ``drc_robust="printed"``; "corrected" is ``drc_variant="consistent"``,
# "backstepping" and "printed" are the variants of the same names.  The values are public
# (summary.json keys ``<law>_matched``), so they keep these names.
_VARIANTS = {"corrected": "consistent", "backstepping": "backstepping", "printed": "printed"}
#: law names of this package (see the comment above for the controllers' names)
DRC_LAWS = tuple(_VARIANTS)
# (c_z1, c_z2) of the closed z-system: zdot2 gets - c_z1 z1, zdot3 gets - c_z2 z2 / m_cyl
_Z_TERMS = {"corrected": (0.0, 0.0), "backstepping": (1.0, 1.0)}


def z_dynamics_matrix(params: Params, law: str = "corrected", *, k3s2: float | None = None,
                      k2: float | None = None, k1: float | None = None) -> np.ndarray:
    """Matrix A of the closed-loop DRC error dynamics ``zdot = A z + (0, 0, d1)``.

    Parameters
    ----------
    params : Params
        Gains ``drc.k1 [1/s], k2 [N s/m], k3 [1/s], k3s2 [1/s]`` and ``plant.m_cyl [kg]``.
    law : {"corrected", "backstepping"}
        The names of :data:`DRC_LAWS`.  ``corrected`` is the controllers'
        ``drc_variant="consistent"`` with the printed robust sign (``drc_robust="printed"``,
        the term ``- k3s2 z3`` with the file's k3s2), not their ``drc_robust="corrected"``;
        every law here uses the printed robust sign.
        ``corrected``: eq. (11) made dimensionally consistent,
        ``x5eq = B_cyl x4 + K_s (x2 - x1) + m_cyl xdot_4eq - k2 z2``, and (13) as printed.
        ``backstepping``: additionally ``- m_cyl z1`` in x5eq and ``- z2/m_cyl`` in the
        w_p numerator, the terms standard backstepping adds to cancel the cross terms.
        The printed law (11) does not close in z (its zdot2 keeps the terms
        ``(1 - 1/m_cyl)(B_cyl x4 + K_s (x2 - x1))``); use :func:`closed_loop_jacobian`.
    k3s2, k2, k1 : float, optional
        Override the file's gains (for sweeps and for the ARC gain ``h^2/(4 eps3)``).

    Returns
    -------
    numpy.ndarray, shape (3, 3)
        Rows/columns ``(z1 [m], z2 [m/s], z3 [N])``; units 1/s on the diagonal.

    Notes
    -----
    From (9), (10), (12) with the laws substituted, matched hydraulics (the
    controller's alpha, beta, phi equal the plant's) and ``x_c`` three times
    differentiable:
    ``zdot1 = -k1 z1 + z2``,
    ``zdot2 = -c_z1 z1 - (k2/m_cyl) z2 + z3/m_cyl``,
    ``zdot3 = -c_z2 z2/m_cyl - (k3 + k3s2) z3 + d1``.
    """
    if law == "printed":
        raise ValueError("the printed law (11) does not close in z: zdot2 keeps "
                         "(1 - 1/m_cyl)(B_cyl x4 + K_s(x2 - x1)) and (1/m_cyl - 1) xdot_4eq; "
                         "use closed_loop_jacobian(params, law='printed') for the full loop")
    if law not in _Z_TERMS:
        raise ValueError(f"law must be one of {DRC_LAWS}; got {law!r}")
    m = params.plant.m_cyl
    cz1, cz2 = _Z_TERMS[law]
    g = params.drc
    k1 = g.k1 if k1 is None else float(k1)
    k2 = g.k2 if k2 is None else float(k2)
    k3s2 = g.k3s2 if k3s2 is None else float(k3s2)
    return np.array([
        [-k1, 1.0, 0.0],
        [-cz1, -k2 / m, 1.0 / m],
        [0.0, -cz2 / m, -(g.k3 + k3s2)],
    ])


def closed_loop_jacobian(params: Params, law: str = "corrected", *, matched: bool = True,
                         x_c: float = 0.0) -> np.ndarray:
    """Jacobian of the 5-state plant (8) under DRC, at its equilibrium for constant x_c.

    The generated linearisation :func:`~hsea_analysis.linear.position.drc_position_jacobian`
    with the controllers' variant of ``law`` and the printed robust term, d1 off.

    Parameters
    ----------
    law : {"corrected", "backstepping", "printed"}
        See :func:`z_dynamics_matrix`; ``printed`` is (11) verbatim,
        ``x5eqa = m_cyl (B_cyl x4 + K_s (x2 - x1)) + xdot_4eq``.
    matched : bool
        True: the controller's bulk modulus equals the plant's (the setting of
        Proposition 1).  False: the controller uses ``controller.beta_e`` and the plant
        ``plant.beta_e`` (section 4.1.2).
    x_c : float
        Constant commanded piston position, m.

    Returns
    -------
    numpy.ndarray, shape (5, 5), in the state layout of :mod:`hsea_analysis.model.plant`.
    """
    if law not in _VARIANTS:
        raise ValueError(f"law must be one of {DRC_LAWS}; got {law!r}")
    return drc_position_jacobian(params, _VARIANTS[law], x_c=x_c, robust="printed",
                                 beta_c=params.plant.beta_e if matched else None)


def disturbance_sup(params: Params, n: int = 20001) -> float:
    """``h = sup_{t >= 0} |d1(t)|`` of eq. (39) [N/s], computed.

    The envelope ``a + b exp(-c (t - t0))`` is monotone, so the supremum is either
    the limit ``|a|`` or attained on a bounded interval; a dense grid over
    ``[0, t_end]`` is refined with bounded scalar optimisation around its maximum.
    """
    from scipy.optimize import minimize_scalar

    d = params.disturbance
    if d.omega == 0:
        return 0.0
    period = math.pi / d.omega
    t_end = max(2 * period, (d.t0 + 40.0 / d.c) if d.c > 0 else 2 * period)
    t_end = min(t_end, 1e6 * period)
    t = np.linspace(0.0, t_end, n)
    y = np.abs((d.a + d.b * np.exp(-d.c * (t - d.t0))) * np.sin(d.omega * t))
    i = int(np.argmax(y))
    lo, hi = t[max(i - 1, 0)], t[min(i + 1, n - 1)]

    def neg(s):
        return -abs((d.a + d.b * math.exp(-d.c * (s - d.t0))) * math.sin(d.omega * s))

    r = minimize_scalar(neg, bounds=(lo, hi), method="bounded", options={"xatol": 1e-12})
    return float(max(-r.fun, y[i], abs(d.a)))


@dataclass(frozen=True)
class UltimateBounds:
    """Ultimate bounds on |z1| = |x_cyl - x_c| under the disturbance of (39).

    Attributes
    ----------
    h : float
        ``sup |d1|`` [N/s].
    k_s2_arc : float
        The standard ARC gain ``h^2 / (4 eps3)`` [1/s].
    cascade_printed, cascade_abs, cascade_arc : float
        ``h / (k1 (k2/m_cyl) m_cyl (k3 + k_s2))`` = ``h / (k1 k2 (k3 + k_s2))`` [m]:
        the peak-to-peak (L1) gain of the triangular z-system, exact here because
        its impulse response from d1 to z1 is non-negative.  With the printed
        ``k_s2 = k3s2``, with ``|k3s2|`` (the simulator's "corrected" robust term)
        and with the ARC gain.
    lmi_printed, lmi_arc : float
        Invariant-ellipsoid bound ``sqrt(Q11) h / lambda`` from an LMI certificate
        ``P = Q^-1`` (minimised over Q and over a grid of rates; see ``_lmi_bound``) [m].
    paper_route_arc : float
        ``sqrt(eps3 / lambda_paper)`` from (17), ``V3 -> eps3/(2 lambda)``, with the
        printed lambda read from ``pe.eq17_lambda`` at the file's gains (mixed
        units m, m/s and N inside V3), valid only when condition (14)(i) holds.
    condition_ii_printed : bool
        Whether the printed gain satisfies (14)(ii) ``z3 w_s2 <= 0`` for all z3,
        i.e. ``k3s2 >= 0``.
    """

    h: float
    k_s2_arc: float
    cascade_printed: float
    cascade_abs: float
    cascade_arc: float
    lmi_printed: float
    lmi_arc: float
    paper_route_arc: float
    condition_ii_printed: bool


def _lmi_bound(A: np.ndarray, h: float, lam_max: float, n_rates: int = 12,
               solvers: Sequence[str] = _SOLVERS) -> tuple[float, float]:
    """Smallest invariant-ellipsoid bound on |z1| for ``zdot = A z + e3 d1``, |d1| <= h.

    For a rate lambda and ``Q = P^-1``: ``A Q + Q A' + 2 lambda Q <= 0`` and
    ``e3' Q^-1 e3 <= 1`` (a Schur complement) give ``V = z'Pz`` with
    ``Vdot <= -2 lambda V + 2 sqrt(V) h``, so ``sqrt(V) -> h/lambda`` and
    ``|z1| <= sqrt(Q11) h / lambda``.  Q11 is minimised (an SDP) for ``n_rates``
    rates in ``(0, lam_max)`` and the best bound returned with its rate.  Each
    answer is re-checked with numpy before it is used.
    """
    import cvxpy as cp

    sc = diagonal_scaling([A])
    d = np.asarray(sc.d)
    Ah = _scaled(A, sc)
    e3 = np.zeros(A.shape[0])
    e3[-1] = 1.0
    b = e3 / d  # input direction in scaled coordinates (z = d * z_hat)
    best = (math.inf, float("nan"))
    with _LOCK:
        prob, Q, Ap, bp, rp = _ellipsoid_problem(A.shape[0])
        Ap.value, bp.value = Ah, b.reshape(-1, 1)
        for frac in np.geomspace(0.02, 0.98, n_rates):
            lam = frac * lam_max
            rp.value = lam / sc.omega
            solver, st = _solve(prob, solvers)
            if not solver or Q.value is None or st not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
                continue
            best = _ellipsoid_check(np.array(Q.value), A, d, e3, h, lam, best)
    return best


@functools.lru_cache(maxsize=4)
def _ellipsoid_problem(n: int):
    """Parametrised (DPP) SDP of :func:`_lmi_bound`: ``(problem, Q, A, b, rate)``."""
    import cvxpy as cp

    Q = cp.Variable((n, n), symmetric=True)
    Ap = cp.Parameter((n, n))
    bb = cp.Parameter((n, 1))
    rh = cp.Parameter()
    M = Ap @ Q + Q @ Ap.T + 2.0 * rh * Q
    cons = [0.5 * (M + M.T) << 0, cp.bmat([[Q, bb], [bb.T, np.ones((1, 1))]]) >> 0,
            Q >> 1e-12 * np.eye(n)]
    return cp.Problem(cp.Minimize(Q[0, 0]), cons), Q, Ap, bb, rh


def _ellipsoid_check(Qval, A, d, e3, h, lam, best):
    """numpy re-check of one ellipsoid of :func:`_lmi_bound`; the better of it and ``best``."""
    Qv = 0.5 * (Qval + Qval.T)
    Qo = Qv * d[:, None] * d[None, :]      # back to original coordinates
    try:
        P = np.linalg.inv(Qo)
        ok_rate = rate_certified_by(P, A) >= lam * (1 - 1e-6)
        ok_in = float(e3 @ P @ e3) <= 1.0 + 1e-6
    except (ValueError, np.linalg.LinAlgError):
        return best
    if ok_rate and ok_in:
        bound = math.sqrt(Qo[0, 0]) * h / lam
        if bound < best[0]:
            return (bound, lam)
    return best


def _paper_rates(params: Params, k1: float | None = None) -> dict:
    """The decay rates the paper prints, read from :mod:`hsea_analysis.symbolic.paper_eqs`.

    Evaluates the transcription of the rate printed after (17) (``pe.eq17_lambda``)
    and the per-loop rates of the quadratic form of (16) (``-1/2 d^2/dz_i^2`` of
    ``pe.eq16_line1``) at the file's gains (``k1`` overrides the file's k1).  sympy
    is imported here only, at analysis time, never in the numeric kernels.

    Returns
    -------
    dict with ``lambda`` (1/s, the stated rate), ``loop_rates`` (the printed
    coefficients of z1^2, z2^2, z3^2 in (16), units as printed) and ``cross``
    (largest |off-diagonal| of that quadratic form), and ``lambda_tex``.
    """
    import sympy as sp

    from ..symbolic import paper_eqs as pe
    from ..symbolic import symbols as S

    g = params.drc
    v = {S.k1: g.k1 if k1 is None else float(k1), S.k2: g.k2, S.k3: g.k3, S.k3s2: g.k3s2,
         S.eps3: g.eps3, S.m_cyl: params.plant.m_cyl}
    zs = (S.z1, S.z2, S.z3)
    H = [[float(pe.eq16_line1.diff(a).diff(b).subs(v)) for b in zs] for a in zs]
    loop = [-0.5 * H[i][i] for i in range(3)]
    cross = max(abs(0.5 * H[i][j]) for i in range(3) for j in range(3) if i != j)
    return {"lambda": float(pe.eq17_lambda.subs(v)), "loop_rates": loop, "cross": cross,
            "lambda_tex": sp.latex(pe.eq17_lambda)}


def ultimate_bounds(params: Params, *, with_lmi: bool = True) -> UltimateBounds:
    """Ultimate bounds on |z1| from sup|d1| of (39), with printed k3s2 and the ARC gain.

    See :class:`UltimateBounds`.  Uses the ``corrected`` law (Proposition 1's z-system).
    """
    g = params.drc
    h = disturbance_sup(params)
    ks2 = h ** 2 / (4.0 * g.eps3)
    casc_p = h / (g.k1 * g.k2 * (g.k3 + g.k3s2)) if g.k3 + g.k3s2 > 0 else math.inf
    casc_a = h / (g.k1 * g.k2 * (g.k3 + ks2))
    casc_abs = h / (g.k1 * g.k2 * (g.k3 + abs(g.k3s2)))
    lmi_p = lmi_a = float("nan")
    if with_lmi:
        if g.k3 + g.k3s2 > 0:
            A = z_dynamics_matrix(params)
            lmi_p = _lmi_bound(A, h, -spectral_abscissa(A))[0]
        A = z_dynamics_matrix(params, k3s2=ks2)
        lmi_a = _lmi_bound(A, h, -spectral_abscissa(A))[0]
    lam_paper = _paper_rates(params)["lambda"]
    return UltimateBounds(h, ks2, casc_p, casc_abs, casc_a, lmi_p, lmi_a,
                          math.sqrt(g.eps3 / lam_paper), bool(g.k3s2 >= 0))


def compare_bound_with_trajectory(t, z1, bound: float, *, t_from: float | None = None) -> dict:
    """Compare a simulated position error with an ultimate bound.

    Parameters
    ----------
    t : array_like
        Times, s.
    z1 : array_like
        ``x_cyl - x_c`` along the run, m.
    bound : float
        Ultimate bound on |z1|, m.
    t_from : float, optional
        Start of the "ultimate" part of the run, s (default: the last half).

    Returns
    -------
    dict
        ``max_abs_z1_m`` after ``t_from``, ``bound_m``, ``ratio`` and ``within``.
    """
    t = np.asarray(t, dtype=float)
    z1 = np.asarray(z1, dtype=float)
    if t.shape != z1.shape or t.ndim != 1 or t.size < 2:
        raise ValueError(f"t and z1 must be 1-D arrays of equal length >= 2; got {t.shape}, "
                         f"{z1.shape}")
    t_from = t[0] + 0.5 * (t[-1] - t[0]) if t_from is None else float(t_from)
    sel = t >= t_from
    peak = float(np.max(np.abs(z1[sel])))
    peak_all = float(np.max(np.abs(z1)))
    return {"t_from_s": float(t_from), "max_abs_z1_m": peak, "max_abs_z1_whole_run_m": peak_all,
            "bound_m": float(bound), "ratio": peak / bound if bound > 0 else math.inf,
            "ratio_whole_run": peak_all / bound if bound > 0 else math.inf,
            "within": bool(peak <= bound)}
