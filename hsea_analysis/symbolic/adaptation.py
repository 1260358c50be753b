"""The environment estimation (19)-(24), derived: estimation error, gradient law and V'."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp

from . import symbols as S

__all__ = [
    "Adaptation",
    "derive_adaptation",
    "quadratic_form_matrix",
]


@dataclass(frozen=True)
class Adaptation:
    """Derived estimation error, adaptive law and Lyapunov derivative of (19)-(24)."""

    F_e_true: sp.Expr
    F_e_tilde: sp.Expr
    theta_tilde: sp.Matrix
    phi: sp.Matrix
    theta_tilde_dot: sp.Matrix
    Vdot: sp.Expr
    Vdot_matrix: sp.Matrix


@lru_cache(maxsize=1)
def derive_adaptation() -> Adaptation:
    """Derive (20)-(24): the contact force of the spring-damper environment and the gradient law.

    Notes
    -----
    The environment force is ``F_e = K_e (x_load - x_e) + B_e xdot_load`` (the spring-damper of
    Fig. 1).  ``theta = (K_e, B_e)`` is constant, so ``theta_tilde' = theta_hat'``; the law is the
    gradient ``-Gamma^{-1} d(F_e_tilde^2/2)/d theta_hat``.  ``V = theta_tilde^T Gamma theta_tilde``
    with symmetric ``Gamma`` gives ``V' = 2 theta_tilde^T Gamma theta_tilde'``.
    """
    Gk, Gb = S.Gamma_K, S.Gamma_B
    Gamma = sp.diag(Gk, Gb)
    F_true = S.K_e * (S.x_load - S.x_e) + S.B_e * S.xdot_load
    F_hat = S.K_e_hat * (S.x_load - S.x_e) + S.B_e_hat * S.xdot_load
    Ft = sp.expand(F_hat - F_true)
    th_hat = sp.Matrix([S.K_e_hat, S.B_e_hat])
    phi = sp.Matrix([sp.diff(F_hat, v) for v in th_hat])
    theta_t = th_hat - sp.Matrix([S.K_e, S.B_e])
    grad = sp.Matrix([sp.diff(Ft**2 / 2, v) for v in th_hat])
    tdot = sp.expand(-Gamma.inv() * grad)
    Vfun = (theta_t.T * Gamma * theta_t)[0, 0]
    Vdot = sp.factor(sum(sp.diff(Vfun, v) * tdot[i] for i, v in enumerate(th_hat)))
    return Adaptation(F_e_true=F_true, F_e_tilde=Ft, theta_tilde=theta_t, phi=phi,
                      theta_tilde_dot=tdot, Vdot=Vdot, Vdot_matrix=quadratic_form_matrix(Vdot))


def quadratic_form_matrix(q: sp.Expr) -> sp.Matrix:
    """Symmetric matrix ``Q`` with ``q = theta_tilde^T Q theta_tilde`` (Hessian / 2 in K_e_hat, B_e_hat)."""
    v = (S.K_e_hat, S.B_e_hat)
    return sp.Matrix(2, 2, lambda i, j: sp.simplify(sp.diff(q, v[i], v[j]) / 2))
