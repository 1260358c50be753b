"""The ideal inner loop of Theorem 1 (x_cyl = x_c): its transfer functions and static error."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..linear.systems import RationalBatch
from ..model.hydraulics import series_stiffness
from ..params import Params
from .polys import _polyadd, _polymul

__all__ = [
    "IdealLoop",
    "ideal_loop",
]


@dataclass(frozen=True)
class IdealLoop:
    """The ideal-inner-loop transfer functions for a batch of ``(K_e, B_e)`` points.

    Every attribute is a :class:`RationalBatch` in ``s`` except the raw arrays.

    Attributes
    ----------
    K_e, B_e : ndarray
        Environment stiffness [N/m] and damping [N s/m] of each row.
    G : RationalBatch
        ``F_s/X_c = Z_e K_s / (Z_e + K_s)`` (31), the load-and-spring seen from the
        commanded piston position.
    L : RationalBatch
        The loop gain ``G/Z_t`` broken at the force error ``E``.
    S, T : RationalBatch
        Sensitivity ``1/(1+L) = E/(F_r - G X_r)`` and complementary sensitivity ``L/(1+L)``.
    Fs_Fr, E_Fr : RationalBatch
        ``F_s/F_r`` and ``E/F_r`` with the feedforward ``x_r = F_r/K_es_hat`` (28).
    char : ndarray, shape (n, 5)
        Characteristic polynomial ``Z_t Z_e + K_s (Z_t + Z_e)``.
    """

    K_e: np.ndarray
    B_e: np.ndarray
    K_es_hat: np.ndarray
    G: RationalBatch
    L: RationalBatch
    S: RationalBatch
    T: RationalBatch
    Fs_Fr: RationalBatch
    E_Fr: RationalBatch
    char: np.ndarray


def ideal_loop(params: Params, K_e, B_e, K_es_hat=None) -> IdealLoop:
    """Transfer functions of Theorem 1's loop (x_cyl = x_c) for each ``(K_e, B_e)``.

    Parameters
    ----------
    params : Params
        Uses ``plant.m_load``, ``plant.K_s`` and ``impedance`` (M_t, B_t, K_t).
    K_e : array_like
        Environment stiffness, N/m (broadcast against ``B_e``).
    B_e : array_like
        Environment damping, N s/m.
    K_es_hat : array_like, optional
        Series stiffness [N/m] used in the feedforward ``x_r = F_r/K_es_hat`` (28);
        defaults to the true ``K_e K_s/(K_e + K_s)`` (29).

    Returns
    -------
    IdealLoop

    Examples
    --------
    >>> from hsea_analysis import paper_params
    >>> loop = ideal_loop(paper_params(), [1e4], [200.0])
    >>> loop.char.shape  # the quartic Z_t Z_e + K_s (Z_t + Z_e)
    (1, 5)
    >>> bool(abs(loop.E_Fr.response(np.zeros(1), rows=np.array([0]))[0]) < 1e-12)
    True

    Notes
    -----
    With Proposition 1's ``x_cyl = x_c``, (30) gives the load equation
    ``m_load s^2 X_l = K_s (X_c - X_l) - (B_e s + K_e) X_l`` (x_e = 0), hence
    ``F_s = K_s (X_c - X_l) = Z_e K_s/(Z_e + K_s) X_c`` (31).  The controller is
    ``X_c = X_r + E/Z_t`` (26)-(27) with ``E = F_r - F_s`` (25).  The only feedback
    path is ``E -> 1/Z_t -> X_c -> G -> F_s -> -E``, so the loop is broken at the
    force error ``E``: ``L = G/Z_t``; because the loop is scalar, breaking it at
    ``x_c`` instead gives the same ``L``.  ``x_r`` is a feedforward and does not
    enter ``L``.
    """
    pl, imp = params.plant, params.impedance
    return _ideal_loop_rows(pl.m_load, pl.K_s, imp.M_t, imp.B_t, imp.K_t, K_e, B_e, K_es_hat)


def _ideal_loop_rows(m, Ks, M_t, B_t, K_t, K_e, B_e, K_es_hat=None) -> IdealLoop:
    """:func:`ideal_loop` with ``plant.m_load``, ``plant.K_s`` and the impedance ``M_t, B_t,
    K_t`` given per row (arrays broadcast against ``K_e``, ``B_e``) or as numbers: the loops of
    many parameter sets in one batch, each row computed as :func:`ideal_loop` computes it alone
    (every operation is elementwise per row)."""
    K_e, B_e = np.broadcast_arrays(np.asarray(K_e, float).ravel(), np.asarray(B_e, float).ravel())
    K_e = K_e.copy()
    B_e = B_e.copy()
    if np.any(K_e <= 0) or np.any(B_e < 0):
        raise ValueError("K_e must be > 0 N/m and B_e >= 0 N*s/m; got "
                         f"min K_e = {K_e.min():.3g}, min B_e = {B_e.min():.3g}")
    n = K_e.size
    m, Ks, M_t, B_t, K_t = (np.broadcast_to(np.asarray(v, float).ravel(), (n,))
                            for v in (m, Ks, M_t, B_t, K_t))
    zero = np.zeros(n)
    K_es = series_stiffness(K_e, Ks)
    Kh = K_es if K_es_hat is None else np.broadcast_to(np.asarray(K_es_hat, float), (n,)).copy()
    Ze = np.stack([m, B_e, K_e], axis=1)
    ZeKs = Ze + np.stack([zero, zero, Ks], axis=1)
    Zt = np.stack([M_t, B_t, K_t], axis=1)
    num_G = Ks[:, None] * Ze
    char = _polyadd(_polymul(Zt, ZeKs), Ks[:, None] * Ze)
    num_S = _polymul(Zt, ZeKs)
    ZtK = Zt + np.stack([zero, zero, Kh], axis=1)
    num_F = _polymul(num_G, ZtK)
    den_F = Kh[:, None] * char
    # E/F_r = 1 - F_s/F_r = Z_t (K_h K_s + Z_e (K_h - K_s)) / (K_h char), written factored so
    # that the DC term K_h K_s + K_e (K_h - K_s) (zero when K_h = K_es, eq. (29)) is not the
    # difference of two large numbers
    bracket = (Kh - Ks)[:, None] * Ze + np.stack([zero, zero, Kh * Ks], axis=1)
    num_E = _polymul(Zt, bracket)
    return IdealLoop(
        K_e=K_e, B_e=B_e, K_es_hat=Kh,
        G=RationalBatch(num_G, ZeKs),
        L=RationalBatch(num_G, _polymul(Zt, ZeKs)),
        S=RationalBatch(num_S, char),
        T=RationalBatch(num_G, char),
        Fs_Fr=RationalBatch(num_F, den_F),
        E_Fr=RationalBatch(num_E, den_F),
        char=char,
    )


def _load_spring_ss(params: Params, K_e: np.ndarray, B_e: np.ndarray):
    """Continuous ``F_s/X_c`` of (31) as state space, states ``(x_load, xdot_load)``."""
    m, Ks = params.plant.m_load, params.plant.K_s
    n = K_e.size
    A = np.zeros((n, 2, 2))
    A[:, 0, 1] = 1.0
    A[:, 1, 0] = -(K_e + Ks) / m
    A[:, 1, 1] = -B_e / m
    B = np.zeros((n, 2, 1))
    B[:, 1, 0] = Ks / m
    C = np.zeros((n, 1, 2))
    C[:, 0, 0] = -Ks
    D = np.full((n, 1, 1), Ks)
    return A, B, C, D


def _static_force_error(params: Params, K_e: np.ndarray, F_r: float, x_e: float,
                        K_es_hat=None) -> np.ndarray:
    """Static force error [N] of the ideal loop with the environment at ``x_e`` [m].

    Solves the DC equations of the derived loop, not a closed form: load balance
    ``K_s (x_c - x_l) - K_e (x_l - x_e) = 0`` (30), ``F_s = K_s (x_c - x_l)``,
    ``x_c = x_r + E/K_t`` (26)-(27) at s = 0, ``E = F_r - F_s`` (25), with the feedforward
    ``x_r = x_e + F_r/K_es`` (28), ``K_es`` of (29) unless ``K_es_hat`` [N/m] is given.
    Unknowns ``(x_l, x_c, F_s, E)``.
    """
    Ks, Kt = params.plant.K_s, params.impedance.K_t
    K_e = np.asarray(K_e, float)
    n = K_e.size
    K_es = series_stiffness(K_e, Ks) if K_es_hat is None else np.broadcast_to(
        np.asarray(K_es_hat, float), (n,))
    x_r = x_e + F_r / K_es
    M = np.zeros((n, 4, 4))
    rhs = np.zeros((n, 4))
    M[:, 0, 0], M[:, 0, 1] = -(Ks + K_e), Ks
    rhs[:, 0] = -K_e * x_e
    M[:, 1, 0], M[:, 1, 1], M[:, 1, 2] = Ks, -Ks, 1.0
    M[:, 2, 1], M[:, 2, 3] = 1.0, -1.0 / Kt
    rhs[:, 2] = x_r
    M[:, 3, 2], M[:, 3, 3] = 1.0, 1.0
    rhs[:, 3] = F_r
    return np.linalg.solve(M, rhs[..., None])[:, 3, 0]
