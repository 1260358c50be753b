"""Theorem 1 (eqs. (26)-(34)): the impedance loop and its certified K_e interval.

:func:`full_order_matrix` is the generated linearisation of :mod:`hsea_analysis.linear`.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass

import numpy as np

from ..linear import full_order_loop
from ..params import Params
from .certificates import Certificate, affine_lyapunov_lmi, lyapunov_lmi, spectral_abscissa

__all__ = [
    "FULL_ORDER_LAWS",
    "FULL_STATE_NAMES",
    "IDEAL_STATE_NAMES",
    "IDEAL_STATE_UNITS",
    "RobustInterval",
    "full_order_matrix",
    "ideal_loop_A",
    "ideal_loop_energy",
    "ideal_loop_matrices",
    "robust_K_e_interval",
]

IDEAL_STATE_NAMES = ("x_p", "xdot_p", "x_load", "xdot_load")
IDEAL_STATE_UNITS = ("m", "m/s", "m", "m/s")


def ideal_loop_matrices(params: Params) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Ideal impedance loop ``xdot = (A0 + K_e A_K + B_e A_B) x + Bu u``, eqs. (26)-(30).

    State ``(x_p, xdot_p, x_load, xdot_load)`` (m, m/s, m, m/s); input
    ``u = (F_r [N], x_r [m], K_e x_e [N])``.  Proposition 1's ideal inner loop sets
    ``x_cyl = x_c = x_r + x_p`` (27); the impedance filter (26) is
    ``M_t xddot_p + B_t xdot_p + K_t x_p = E = F_r - K_s (x_c - x_load)`` (25), and the
    load (1) is ``m_load xddot_load = K_s (x_c - x_load) - K_e (x_load - x_e) - B_e xdot_load``.

    Returns
    -------
    A0, A_K, A_B : (4, 4) arrays
        ``A = A0 + K_e A_K + B_e A_B`` [1/s]; A_K is per N/m, A_B per N s/m.
    Bu : (4, 3) array
        Input matrix for ``u = (F_r, x_r, K_e x_e)``: the environment location enters
        the load as ``K_e x_e / m_load``, so its column multiplies ``K_e x_e`` [N].

    Notes
    -----
    The characteristic polynomial is ``Z_t(s) Z_e(s) + K_s (Z_t(s) + Z_e(s))`` (over
    ``M_t m_load``), the denominator of (33).
    """
    imp, pl = params.impedance, params.plant
    Mt, Bt, Kt = imp.M_t, imp.B_t, imp.K_t
    Ks, ml = pl.K_s, pl.m_load
    A0 = np.array([
        [0.0, 1.0, 0.0, 0.0],
        [-(Kt + Ks) / Mt, -Bt / Mt, Ks / Mt, 0.0],
        [0.0, 0.0, 0.0, 1.0],
        [Ks / ml, 0.0, -Ks / ml, 0.0],
    ])
    AK = np.zeros((4, 4))
    AK[3, 2] = -1.0 / ml
    AB = np.zeros((4, 4))
    AB[3, 3] = -1.0 / ml
    Bu = np.array([
        [0.0, 0.0, 0.0],
        [1.0 / Mt, -Ks / Mt, 0.0],
        [0.0, 0.0, 0.0],
        [0.0, Ks / ml, 1.0 / ml],
    ])
    return A0, AK, AB, Bu


def ideal_loop_A(params: Params, K_e: float, B_e: float) -> np.ndarray:
    """``A0 + K_e A_K + B_e A_B`` of :func:`ideal_loop_matrices` [1/s]."""
    A0, AK, AB, _ = ideal_loop_matrices(params)
    return A0 + float(K_e) * AK + float(B_e) * AB


def ideal_loop_energy(params: Params, K_e: float) -> np.ndarray:
    """Mechanical energy of the ideal loop as a quadratic form ``V = x' P x`` [J].

    ``V = 1/2 M_t xdot_p^2 + 1/2 K_t x_p^2 + 1/2 K_s (x_p - x_load)^2
    + 1/2 m_load xdot_load^2 + 1/2 K_e x_load^2``: the loop of Theorem 1 with the
    ideal inner loop is a passive network (virtual mass M_t, springs K_t, K_s, K_e,
    dampers B_t, B_e), so ``A'P + PA = -diag(0, B_t, 0, B_e)``.  P is affine in K_e,
    which is why a parameter-dependent ``P0 + K_e P1`` exists for every K_e > 0.
    """
    imp, pl = params.impedance, params.plant
    Ks = pl.K_s
    return 0.5 * np.array([
        [imp.K_t + Ks, 0.0, -Ks, 0.0],
        [0.0, imp.M_t, 0.0, 0.0],
        [-Ks, 0.0, Ks + float(K_e), 0.0],
        [0.0, 0.0, 0.0, pl.m_load],
    ])


FULL_STATE_NAMES = ("x_load", "x_cyl", "xdot_load", "xdot_cyl", "F_1", "x_p", "xdot_p")


#: lmi's DRC law names -> the generated loop's ``(variant, robust)``: lmi "corrected" is the
#: consistent step-2 law with the printed sign of ``k3s2`` (robust term ``- k3s2 z3``)
FULL_ORDER_LAWS = {"corrected": ("consistent", "printed"),
                   "backstepping": ("backstepping", "printed")}


def full_order_matrix(params: Params, K_e: float, B_e: float, law: str = "corrected", *,
                      matched: bool = False) -> np.ndarray:
    """Jacobian of the full-order C1 impedance loop at rest (x = x_e, F_r = 0).

    States :data:`FULL_STATE_NAMES`: the plant (8) under DRC (13) tracking
    ``x_c = x_r + x_p`` (27) with the impedance filter (26) driven by
    ``E = F_r - K_s (x_cyl - x_load)``; the DRC uses the exact derivatives of ``x_c``.
    This is ``A`` of :func:`hsea_analysis.linear.full_order_loop` (analytic, generated
    Jacobians) at ``F_op = 0`` with the DRC variant of :data:`FULL_ORDER_LAWS`.  The matrix is
    affine in ``K_e`` and ``B_e`` (they enter only the load row of the plant).

    Parameters
    ----------
    law : {"corrected", "backstepping"}
        lmi's name of the DRC step-2 law (see :data:`FULL_ORDER_LAWS`).
    matched : bool
        False (default): controller bulk modulus ``controller.beta_e``, plant
        ``plant.beta_e`` (section 4.1.2); True: both the plant's.
    """
    if law not in FULL_ORDER_LAWS:
        raise ValueError(f"law must be one of {sorted(FULL_ORDER_LAWS)} for the full-order loop; "
                         f"got {law!r}")
    variant, robust = FULL_ORDER_LAWS[law]
    # K_e -> 0 (the affine split) overflows the feed-forward x_r = x_e + F_r/K_es of the F_r
    # realisation; A does not contain it
    with np.errstate(over="ignore", invalid="ignore"):
        return full_order_loop(params, "C1", F_op=0.0, K_e=K_e, B_e=B_e,
                               x_e=params.environment.x_e,
                               variant=variant, robust=robust,
                               beta_c=params.plant.beta_e if matched else None).A


def _full_order_affine(params: Params, law: str, matched: bool):
    """``(A0, A_K, A_B)`` with ``J(K_e, B_e) = A0 + K_e A_K + B_e A_B`` (affine, exact)."""
    K1, B1 = 1e4, 100.0
    J00 = full_order_matrix(params, 0.0 + 1e-300, 0.0, law, matched=matched)
    AK = (full_order_matrix(params, K1, 0.0, law, matched=matched) - J00) / K1
    AB = (full_order_matrix(params, 0.0 + 1e-300, B1, law, matched=matched) - J00) / B1
    # K_e and B_e enter only the load acceleration row of the plant
    AK = np.where(np.abs(AK) > 1e-12 * np.abs(AK).max(), AK, 0.0)
    AB = np.where(np.abs(AB) > 1e-12 * np.abs(AB).max(), AB, 0.0)
    return J00, AK, AB


@dataclass(frozen=True)
class RobustInterval:
    """Largest certified K_e interval, found by expanding in log K_e.

    Attributes
    ----------
    method : str
        ``common`` (one P over the vertex systems) or ``affine`` (``P(K_e) = P0 + K_e P1``).
    interval : tuple of float
        ``(K_lo, K_hi)`` certified, N/m (``None`` if nothing was).
    tried_max : tuple of float
        The widest interval tried (the search range).
    feasible : bool
        Whether the widest interval tried was certified.
    first_infeasible : tuple or None
        The narrowest tried interval that failed, and its status.
    B_e_range : tuple of float
        The damping range certified simultaneously, N s/m.
    certificate : Certificate
        The certificate of ``interval``.
    history : tuple
        ``(K_lo, K_hi, status)`` of every LMI solved.
    pointwise_stable : bool
        Whether every system on a dense grid of ``tried_max`` (both B_e ends) has all
        eigenvalues in the open left half plane (numpy).
    """

    method: str
    interval: tuple | None
    tried_max: tuple
    feasible: bool
    first_infeasible: tuple | None
    B_e_range: tuple
    certificate: Certificate | None
    history: tuple = ()
    pointwise_stable: bool = True
    rate: float = 0.0


def _interval_lmi(mats, method, k_lo, k_hi, b_range, rate, decades_per_piece=1.0):
    A0, AK, AB = mats
    if method == "common":
        verts = [A0 + k * AK + b * AB for k in (k_lo, k_hi) for b in b_range]
        return lyapunov_lmi(verts, rate)
    if method != "affine":
        raise ValueError(f"method must be 'common' or 'affine'; got {method!r}")
    # piecewise: one affine P(K_e) per sub-interval of <= decades_per_piece decades, each
    # with its own scaling.  Sound for a constant (unknown) K_e: every frozen K_e in the
    # union has a certificate.  It says nothing about a K_e that varies in time.
    n = max(1, math.ceil(math.log10(k_hi / k_lo) / decades_per_piece - 1e-9))
    edges = np.geomspace(k_lo, k_hi, n + 1)
    certs = []
    for a, b in itertools.pairwise(edges):
        c = affine_lyapunov_lmi(A0, AK, (float(a), float(b)), others=[(AB, b_range)],
                                rate=rate, n_check=41)
        certs.append(c)
        if not c.feasible:
            break
    if len(certs) == 1:
        return certs[0]
    bad = [c for c in certs if not c.feasible]
    worst = bad[0] if bad else certs[0]
    return dataclasses.replace(
        worst,
        min_eig_P=min(c.min_eig_P for c in certs),
        max_eig_lmi=max(c.max_eig_lmi for c in certs),
        certified_rate=min(c.certified_rate for c in certs),
        message=f"{len(certs)} of {n} affine pieces solved ({n} pieces of <= "
                f"{decades_per_piece} decade); " + worst.message)


def robust_K_e_interval(params: Params, method: str = "common", *,
                        K_range: tuple[float, float] = (1e2, 1e9),
                        K_center: float | None = None,
                        B_e_range: tuple[float, float] | None = None,
                        rate: float = 0.0, n_bisect: int = 12, loop: str = "ideal",
                        law: str = "corrected", matched: bool = False) -> RobustInterval:
    """Largest interval ``[K_c / r, K_c r]`` (clipped to ``K_range``) with a certificate.

    Parameters
    ----------
    params : Params
    method : {"common", "affine"}
    loop : {"ideal", "full"}
        ``ideal``: :func:`ideal_loop_matrices` (x_cyl = x_c); ``full``:
        :func:`full_order_matrix` (7 states, DRC ``law``, bulk modulus ``matched`` or not).
    K_range : (float, float)
        The widest K_e interval of interest, N/m.
    K_center : float, optional
        Geometric centre of the expansion, N/m (default ``environment.K_e``).
    B_e_range : (float, float), optional
        Environment damping range, N s/m (default ``(0.5 B_e, 2 B_e)``).
    rate : float
        Decay rate required over the interval, 1/s (0: stability).
    n_bisect : int
        Bisection steps on ``log r``.

    Notes
    -----
    Theorem 1 (eqs. (31)-(34)) takes the steady state of (33) by the final-value
    theorem, which presumes the loop is stable; it never shows that.  An infeasible
    LMI means no Lyapunov function *of that form* exists for the whole interval; the
    systems may still all be stable pointwise (see ``pointwise_stable``).
    """
    env = params.environment
    Kc = env.K_e if K_center is None else float(K_center)
    b_range = (0.5 * env.B_e, 2.0 * env.B_e) if B_e_range is None else tuple(map(float, B_e_range))
    if not (K_range[0] > 0 and K_range[1] > K_range[0]):
        raise ValueError(f"K_range must be (lo, hi) with 0 < lo < hi N/m; got {K_range!r}")
    if not (K_range[0] <= Kc <= K_range[1]):
        raise ValueError(f"K_center = {Kc} N/m must lie inside K_range {K_range}")
    if b_range[0] < 0 or b_range[1] < b_range[0]:
        raise ValueError(f"B_e_range must be 0 <= lo <= hi N s/m; got {b_range!r}")
    if loop == "ideal":
        A0, AK, AB, _ = ideal_loop_matrices(params)
    elif loop == "full":
        A0, AK, AB = _full_order_affine(params, law, matched)
    else:
        raise ValueError(f"loop must be 'ideal' or 'full'; got {loop!r}")
    mats = (A0, AK, AB)
    r_max = max(K_range[1] / Kc, Kc / K_range[0])
    hist = []

    def iv(r):
        return (max(Kc / r, K_range[0]), min(Kc * r, K_range[1]))

    def solve(r):
        lo, hi = iv(r)
        if hi <= lo * (1 + 1e-9):
            hi = lo * (1 + 1e-6)
        c = _interval_lmi(mats, method, lo, hi, b_range, rate)
        hist.append((lo, hi, c.status))
        return c

    # pointwise stability on the widest interval
    ks = np.geomspace(K_range[0], K_range[1], 400)
    pw = all(spectral_abscissa(A0 + k * AK + b * AB) < -rate for k in ks for b in b_range)

    cmax = solve(r_max)
    if cmax.feasible:
        return RobustInterval(method, iv(r_max), iv(r_max), True, None, b_range, cmax,
                              tuple(hist), pw, rate)
    first_bad = (iv(r_max), cmax.status)
    c1 = solve(1.0)
    if not c1.feasible:
        return RobustInterval(method, None, iv(r_max), False, ((Kc, Kc), c1.status), b_range,
                              None, tuple(hist), pw, rate)
    lo_r, hi_r, best = 1.0, r_max, c1
    for _ in range(n_bisect):
        mid = math.sqrt(lo_r * hi_r)
        c = solve(mid)
        if c.status == "solver_failed":
            break
        if c.feasible:
            lo_r, best = mid, c
        else:
            hi_r, first_bad = mid, (iv(mid), c.status)
    return RobustInterval(method, iv(lo_r), iv(r_max), False, first_bad, b_range, best,
                          tuple(hist), pw, rate)
