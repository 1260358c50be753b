"""Lyapunov certificates (cvxpy LMIs) for Proposition 1, Theorem 1 and Proposition 2.

Every certificate is computed on a diagonally scaled, time-normalised copy of the
system (parameters span 1e-11 to 1e9), solved with Clarabel (SCS as fallback), its
solver status checked, and then re-verified independently with numpy eigenvalues.
A result tells "infeasible" (the solver proved no certificate of that form exists)
apart from "solver_failed" (no answer, or only cvxpy's ``infeasible_inaccurate``, which
is no proof) and "not_reverified" (the solver claimed a certificate that numpy rejects).

The rates the paper states are read from :mod:`hsea_analysis.paper_eqs` (``eq16_line1``,
``eq17_lambda``) at analysis time; the numeric kernels never import sympy.

Contents
--------
* Generic LMIs: :func:`lyapunov_lmi` (common quadratic P over vertex matrices, with a
  decay rate), :func:`max_decay_rate` (bisection), :func:`affine_lyapunov_lmi`
  (parameter-dependent ``P(k) = P0 + k P1`` with multi-convexity), :func:`rate_certified_by`.
* Proposition 1 (eqs. (9)-(17)): :func:`z_dynamics_matrix`, :func:`drc_pump_speed`,
  :func:`closed_loop_jacobian`, :func:`disturbance_sup`, :func:`ultimate_bounds`,
  :func:`compare_bound_with_trajectory`.
* Theorem 1 (eqs. (26)-(34)): :func:`ideal_loop_matrices`, :func:`ideal_loop_energy`,
  :func:`full_order_matrix` (C1 + impedance + plant, 7 states), :func:`robust_K_e_interval`.
* Proposition 2 (eqs. (21)-(24)): :func:`excitation`, :func:`adaptation_rates`,
  :func:`ideal_adaptation_trajectory`.
* :func:`analyse` -> :class:`LMIAnalysis` with ``.summary()`` and ``.checks()``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import scipy.linalg as sla

from .checks import Check
from .params import Params
from .model.plant_python import PlantModel, hydraulic_coefficients, plant_model, rhs

__all__ = [
    "STATUSES",
    "Scaling",
    "Certificate",
    "DecayRate",
    "diagonal_scaling",
    "lyapunov_lmi",
    "max_decay_rate",
    "affine_lyapunov_lmi",
    "rate_certified_by",
    "spectral_abscissa",
    "Z_NAMES",
    "DRC_LAWS",
    "z_dynamics_matrix",
    "drc_pump_speed",
    "drc_errors",
    "closed_loop_jacobian",
    "disturbance_sup",
    "UltimateBounds",
    "ultimate_bounds",
    "compare_bound_with_trajectory",
    "IDEAL_STATE_NAMES",
    "ideal_loop_matrices",
    "ideal_loop_A",
    "ideal_loop_energy",
    "FULL_STATE_NAMES",
    "full_order_matrix",
    "RobustInterval",
    "robust_K_e_interval",
    "Excitation",
    "excitation",
    "AdaptationRates",
    "adaptation_rates",
    "ideal_adaptation_trajectory",
    "LMIAnalysis",
    "PE_RATIO_THRESHOLD",
    "analyse",
]

STATUSES = ("certified", "infeasible", "solver_failed", "not_reverified")
#: Persistent excitation is taken to hold on a window when the smallest eigenvalue of the
#: Gamma^-1-weighted Gramian is at least this fraction of the largest (condition number 1e3).
PE_RATIO_THRESHOLD = 1e-3
_SOLVERS = ("CLARABEL", "SCS")
_SOLVER_OPTS = {"SCS": {"max_iters": 20000, "eps_abs": 1e-9, "eps_rel": 1e-9}}


# ============================================================================ generic LMIs


@dataclass(frozen=True)
class Scaling:
    """Diagonal similarity and time scaling applied before an LMI.

    The LMI is solved for ``A_hat = T^-1 A T / omega`` with ``T = diag(d)``; a
    certificate ``P_hat`` maps back as ``P = T^-T P_hat T^-1`` and a rate as
    ``lambda = omega * lambda_hat``.

    Attributes
    ----------
    d : tuple of float
        Diagonal of T, in the units of each state (state = d * scaled state).
    omega : float
        Time scale, 1/s (the largest spectral radius over the vertex matrices).
    method : str
        How ``d`` was chosen.
    """

    d: tuple[float, ...]
    omega: float
    method: str = "scipy.linalg.matrix_balance (LAPACK xGEBAL) on the sum of |A_i|"

    def to_json(self) -> dict:
        return {"d": list(self.d), "omega_per_s": self.omega, "method": self.method}


@dataclass(frozen=True)
class Certificate:
    """Outcome of one Lyapunov LMI.

    Attributes
    ----------
    status : str
        One of :data:`STATUSES`.  ``certified`` means the solver returned a P and
        numpy confirmed ``P > 0`` and every vertex inequality with its margin.
    rate : float
        Decay rate lambda the LMI was asked to certify, 1/s.
    solver : str
        The solver that produced the answer ("" when none did).
    solver_status : str
        cvxpy's status string (or the exception text).
    scaling : Scaling
        The transform used.
    P : numpy.ndarray or None
        Certificate in original coordinates (for parameter-dependent problems the
        value at the lower end of the interval).
    P_scaled : tuple of numpy.ndarray
        The certificate(s) in scaled coordinates (``(P,)`` or ``(P0, P1)``).
    min_eig_P : float
        Smallest eigenvalue of the (normalised, scaled) P over the checked points.
    max_eig_lmi : float
        Largest eigenvalue of ``A'P + PA + 2 lambda P`` (scaled, normalised by
        lambda_max(P)) over the checked points; must be < 0.
    certified_rate : float
        Decay rate the returned P certifies, recomputed with numpy in the original
        coordinates (:func:`rate_certified_by`; minimum over the checked points), 1/s.
    message : str
        Plain-language explanation.
    """

    status: str
    rate: float
    solver: str
    solver_status: str
    scaling: Scaling
    P: np.ndarray | None = field(default=None, compare=False, repr=False)
    P_scaled: tuple = field(default=(), compare=False, repr=False)
    min_eig_P: float = float("nan")
    max_eig_lmi: float = float("nan")
    certified_rate: float = float("nan")
    message: str = ""

    @property
    def feasible(self) -> bool:
        return self.status == "certified"

    @property
    def reverified(self) -> bool:
        return self.status == "certified"


def spectral_abscissa(A) -> float:
    """``max Re eig(A)`` [1/s]."""
    return float(np.max(np.linalg.eigvals(np.asarray(A, dtype=float)).real))


def _check_square(A, name: str) -> np.ndarray:
    A = np.asarray(A, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"{name} must be a square matrix; got shape {A.shape}")
    if not np.all(np.isfinite(A)):
        raise ValueError(f"{name} must be finite; got {A!r}")
    return A


def diagonal_scaling(As: Sequence[np.ndarray]) -> Scaling:
    """Choose a diagonal similarity ``T`` and a time scale for a family of matrices.

    Parameters
    ----------
    As : sequence of (n, n) arrays
        Vertex matrices (1/s).

    Returns
    -------
    Scaling
        ``d`` from balancing ``sum_i |A_i|`` (powers of two, so exact in floating
        point), ``omega`` the largest spectral radius of the balanced matrices.
    """
    As = [_check_square(A, "A") for A in As]
    S = sum(np.abs(A) for A in As)
    _, (d, _perm) = sla.matrix_balance(S, permute=False, separate=True)
    d = np.asarray(d, dtype=float)
    rho = max(float(np.max(np.abs(np.linalg.eigvals(A)))) for A in As)
    nrm = max(float(np.linalg.norm((A * d[None, :]) / d[:, None], 2)) for A in As)
    omega = rho if rho > 0 else (nrm if nrm > 0 else 1.0)
    return Scaling(tuple(float(v) for v in d), float(omega))


def _scaled(A: np.ndarray, sc: Scaling) -> np.ndarray:
    d = np.asarray(sc.d)
    return (A * d[None, :]) / d[:, None] / sc.omega


def _unscale_P(Ph: np.ndarray, sc: Scaling) -> np.ndarray:
    dinv = 1.0 / np.asarray(sc.d)
    return Ph * dinv[:, None] * dinv[None, :]


def rate_certified_by(P, A) -> float:
    """Largest lambda with ``A'P + PA + 2 lambda P <= 0`` for a given P > 0 [1/s].

    ``lambda(P) = -1/2 lambda_max(L^-1 (A'P + PA) L^-T)`` with ``P = L L'``, which is
    invariant under similarity transforms of the state.  For ``P = I/2`` this is
    ``-lambda_max((A + A')/2)``, the rate the paper's V3 of eq. (15) certifies.

    Raises
    ------
    ValueError
        If P is not symmetric positive definite.
    """
    P = _check_square(P, "P")
    A = _check_square(A, "A")
    Ps = 0.5 * (P + P.T)
    try:
        L = np.linalg.cholesky(Ps)
    except np.linalg.LinAlgError:
        raise ValueError("P must be symmetric positive definite; its Cholesky factorisation "
                         f"failed (eigenvalues {np.linalg.eigvalsh(Ps)})") from None
    M = A.T @ Ps + Ps @ A
    Li = np.linalg.inv(L)
    G = Li @ M @ Li.T
    return float(-0.5 * np.max(np.linalg.eigvalsh(0.5 * (G + G.T))))


def _solve(problem, solvers: Sequence[str]) -> tuple[str, str]:
    """Solve with each solver in turn until one returns a definite status."""
    import cvxpy as cp

    import warnings

    last = ""
    uncertain = None
    for name in solvers:
        try:
            with warnings.catch_warnings():
                # inaccurate answers are re-verified with numpy; the status is recorded
                warnings.simplefilter("ignore", UserWarning)
                problem.solve(solver=name, **_SOLVER_OPTS.get(name, {}))
        except cp.error.SolverError as exc:
            last = f"{name}: SolverError {exc}"
            continue
        st = problem.status
        if st in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE, cp.INFEASIBLE):
            return name, st
        if st == cp.INFEASIBLE_INACCURATE:
            # not a proof of infeasibility: try the next solver, keep it as a last answer
            uncertain = uncertain or (name, st)
        last = f"{name}: {st}"
    if uncertain is not None:
        return uncertain
    return "", last or "no solver ran"


def _verify(Ph_list, Ah_list, rate_h, margin):
    """numpy re-check in scaled coordinates: returns (min eig P, max eig LMI/|P|)."""
    min_p = math.inf
    max_l = -math.inf
    for Ph, Ah in zip(Ph_list, Ah_list):
        Ps = 0.5 * (Ph + Ph.T)
        ev = np.linalg.eigvalsh(Ps)
        scale = float(ev[-1])
        min_p = min(min_p, float(ev[0]) / scale)
        Lm = Ah.T @ Ps + Ps @ Ah + 2.0 * rate_h * Ps
        max_l = max(max_l, float(np.max(np.linalg.eigvalsh(0.5 * (Lm + Lm.T)))) / scale)
    return min_p, max_l


def lyapunov_lmi(
    As: Sequence[np.ndarray] | np.ndarray,
    rate: float = 0.0,
    *,
    margin: float = 1e-5,
    solvers: Sequence[str] = _SOLVERS,
    scaling: Scaling | None = None,
) -> Certificate:
    """Common quadratic Lyapunov function for vertex systems with a decay rate.

    Find ``P = P'`` with ``P >= I`` (minimising trace P) and, for every vertex ``A_i``,
    ``A_i'P + P A_i + 2 rate P <= -margin I`` (in scaled coordinates).  If the set
    ``{A_i}`` are the vertices of a polytope of matrices, P certifies every system
    in it (convexity).

    Parameters
    ----------
    As : (n, n) array or sequence of them
        System matrices (1/s).
    rate : float
        Decay rate to certify, 1/s (``rate = 0`` is plain stability).
    margin : float
        Strictness margin, in units of the time-normalised problem (cvxpy has no
        strict inequalities).
    solvers : sequence of str
        cvxpy solver names tried in order (default Clarabel, then SCS).
    scaling : Scaling, optional
        Override the automatic :func:`diagonal_scaling`.

    Returns
    -------
    Certificate
    """
    import cvxpy as cp

    if isinstance(As, np.ndarray) and As.ndim == 2:
        As = [As]
    As = [_check_square(A, "A") for A in As]
    n = As[0].shape[0]
    if any(A.shape != (n, n) for A in As):
        raise ValueError(f"all vertex matrices must be {n}x{n}; got {[A.shape for A in As]}")
    if not math.isfinite(rate):
        raise ValueError(f"rate must be finite 1/s; got {rate!r}")
    sc = scaling or diagonal_scaling(As)
    Ah = [_scaled(A, sc) for A in As]
    rh = rate / sc.omega
    P = cp.Variable((n, n), symmetric=True)
    I = np.eye(n)
    cons = [P >> I]
    for A in Ah:
        M = A.T @ P + P @ A + 2.0 * rh * P
        cons.append(0.5 * (M + M.T) << -margin * I)
    # minimising trace(P) keeps the homogeneous problem bounded and P well conditioned;
    # an explicit upper bound on P made Clarabel fail instead of reporting infeasibility
    prob = cp.Problem(cp.Minimize(cp.trace(P)), cons)
    solver, st = _solve(prob, solvers)
    return _finish(solver, st, [P.value] if P.value is not None else None, Ah, As, rate, rh,
                   margin, sc, lambda Pl: Pl * len(As))


def _finish(solver, st, Ph_list, Ah, As, rate, rh, margin, sc, expand) -> Certificate:
    """Turn a solver answer into a Certificate after the numpy re-check."""
    import cvxpy as cp

    if not solver:
        return Certificate("solver_failed", rate, "", st, sc,
                           message=f"no solver returned a definite status ({st})")
    if st == cp.INFEASIBLE_INACCURATE:
        return Certificate("solver_failed", rate, solver, st, sc,
                           message=("the solver reported infeasible_inaccurate: no certificate, "
                                    "but no proof that none exists either"))
    if st == cp.INFEASIBLE:
        return Certificate("infeasible", rate, solver, st, sc,
                           message=("the solver proved that no Lyapunov function of this form "
                                    "certifies the requested rate (with the margin); it does "
                                    "NOT prove instability"))
    if Ph_list is None:
        return Certificate("solver_failed", rate, solver, st, sc, message="no P returned")
    Pv = expand(Ph_list)
    min_p, max_l = _verify(Pv, Ah, rh, margin)
    rates = []
    for Ph, A in zip(Pv, As):
        try:
            rates.append(rate_certified_by(_unscale_P(Ph, sc), A))
        except ValueError:
            rates.append(-math.inf)
    cert_rate = float(min(rates))
    ok = (min_p > 0 and max_l < 0
          and cert_rate >= rate - 1e-9 * max(abs(rate), sc.omega))
    P0 = _unscale_P(Pv[0], sc)
    status = "certified" if ok else "not_reverified"
    msg = ("numpy confirms P > 0 and the Lyapunov inequality at every checked point"
           if ok else "the solver reported a P but numpy finds it violates P > 0 or the "
           "Lyapunov inequality; treat as no certificate")
    return Certificate(status, rate, solver, st, sc, P=P0, P_scaled=tuple(Ph_list),
                       min_eig_P=min_p, max_eig_lmi=max_l, certified_rate=cert_rate, message=msg)


@dataclass(frozen=True)
class DecayRate:
    """Largest decay rate certified by a quadratic Lyapunov function (bisection).

    Attributes
    ----------
    rate : float
        lambda*, the largest tested rate with a re-verified certificate, 1/s.
    upper : float
        Smallest tested rate found infeasible (or the bracket's top), 1/s.
    certificate : Certificate
        The certificate at ``rate``.
    iterations : int
    statuses : tuple of (float, str)
        Every tested rate and its status.
    """

    rate: float
    upper: float
    certificate: Certificate
    iterations: int
    statuses: tuple = ()


def max_decay_rate(A, *, rtol: float = 1e-4, max_iter: int = 60, margin: float = 1e-5,
                   solvers: Sequence[str] = _SOLVERS) -> DecayRate:
    """Bisect for the largest lambda with a P > 0, ``A'P + PA + 2 lambda P <= 0``.

    The bracket is ``[0, ||A||_2]`` (no certified rate exceeds ``||A||_2``), bisected
    geometrically until ``upper/lower - 1 < rtol``.  For any A the supremum equals
    ``-max Re eig(A)``; the bisection does not use that fact, so it can be tested
    against it.

    Raises
    ------
    ValueError
        If A is not certified stable at rate 0 (then no decay rate exists).
    """
    A = _check_square(A, "A")
    sc = diagonal_scaling([A])
    c0 = lyapunov_lmi(A, 0.0, margin=margin, solvers=solvers, scaling=sc)
    log = [(0.0, c0.status)]
    if not c0.feasible:
        raise ValueError(f"A is not certified stable (status {c0.status}: {c0.message}); "
                         "no decay rate to bisect")
    hi = float(np.linalg.norm(A, 2))
    lo, best = hi * 1e-12, c0
    c = lyapunov_lmi(A, lo, margin=margin, solvers=solvers, scaling=sc)
    log.append((lo, c.status))
    if c.feasible:
        best = c
    else:
        lo = 0.0
    it = 0
    while it < max_iter and (lo <= 0 or hi / lo - 1.0 > rtol):
        mid = math.sqrt(lo * hi) if lo > 0 else 0.5 * hi
        c = lyapunov_lmi(A, mid, margin=margin, solvers=solvers, scaling=sc)
        log.append((mid, c.status))
        if c.status == "solver_failed":
            break
        if c.feasible:
            lo, best = mid, c
        else:
            hi = mid
        it += 1
    return DecayRate(lo, hi, best, it, tuple(log))


def affine_lyapunov_lmi(
    A0: np.ndarray,
    Ak: np.ndarray,
    k_range: tuple[float, float],
    *,
    others: Sequence[tuple[np.ndarray, tuple[float, float]]] = (),
    rate: float = 0.0,
    margin: float = 1e-5,
    solvers: Sequence[str] = _SOLVERS,
    n_check: int = 201,
) -> Certificate:
    """Parameter-dependent Lyapunov function ``P(k) = P0 + theta(k) P1`` for ``A(k)``.

    ``A(k, b) = A0 + k Ak + sum_j b_j Bj`` with ``k`` in ``k_range`` and each ``b_j``
    in its own range (``others = [(Bj, (b_lo, b_hi)), ...]``; P does not depend on
    ``b``).  With ``theta = (k - k_lo)/(k_hi - k_lo)`` in [0, 1] the Lyapunov matrix
    ``F = A'P + PA + 2 rate P`` is quadratic in theta with leading coefficient
    ``sym(Ak' P1 + P1 Ak) (k_hi - k_lo)``; imposing that coefficient ``>= 0``
    (multi-convexity) makes F convex in theta, so ``F <= -margin I`` at the vertices
    implies it on the whole box.  ``P > 0`` at both ends implies it in between
    (affine).  The re-verification checks ``n_check`` points in k at every b-vertex,
    independently of the convexity argument.
    """
    import cvxpy as cp

    A0 = _check_square(A0, "A0")
    Ak = _check_square(Ak, "Ak")
    k_lo, k_hi = map(float, k_range)
    if not (k_hi > k_lo):
        raise ValueError(f"k_range must be (lo, hi) with hi > lo; got {k_range!r}")
    n = A0.shape[0]
    b_vertices = [np.zeros((n, n))]
    for Bj, (b_lo, b_hi) in others:
        Bj = _check_square(Bj, "B_j")
        b_vertices = [V + b * Bj for V in b_vertices for b in (float(b_lo), float(b_hi))]
    vert = [A0 + k * Ak + V for k in (k_lo, k_hi) for V in b_vertices]
    sc = diagonal_scaling(vert)
    Abase = [_scaled(A0 + k_lo * Ak + V, sc) for V in b_vertices]
    Ad = _scaled((k_hi - k_lo) * Ak, sc)
    rh = rate / sc.omega
    P0 = cp.Variable((n, n), symmetric=True)
    P1 = cp.Variable((n, n), symmetric=True)
    I = np.eye(n)
    cons = [P0 >> I, P0 + P1 >> I]
    Q = Ad.T @ P1 + P1 @ Ad
    cons.append(0.5 * (Q + Q.T) >> 0)
    for Ab in Abase:
        for th in (0.0, 1.0):
            Aa = Ab + th * Ad
            Pt = P0 + th * P1
            M = Aa.T @ Pt + Pt @ Aa + 2.0 * rh * Pt
            cons.append(0.5 * (M + M.T) << -margin * I)
    prob = cp.Problem(cp.Minimize(cp.trace(P0) + cp.trace(P0 + P1)), cons)
    solver, st = _solve(prob, solvers)
    thetas = np.linspace(0.0, 1.0, n_check)
    Ah_chk = [Ab + th * Ad for Ab in Abase for th in thetas]
    As_chk = [np.asarray(sc.d)[:, None] * Ah * sc.omega / np.asarray(sc.d)[None, :]
              for Ah in Ah_chk]

    def expand(Pl):
        p0, p1 = Pl
        return [p0 + th * p1 for _ in Abase for th in thetas]

    Pl = None if P0.value is None else [P0.value, P1.value]
    return _finish(solver, st, Pl, Ah_chk, As_chk, rate, rh, margin, sc, expand)


# ============================================================================ Proposition 1

Z_NAMES = ("z1", "z2", "z3")
Z_UNITS = ("m", "m/s", "N")

# (c_m, c_a, c_z1, c_z2): x5eq = c_m (B_cyl x4 + K_s (x2 - x1)) + c_a xdot_4eq - k2 z2
#                                - c_z1 m_cyl z1;   w_p numerator gets - c_z2 z2 / m_cyl.
_LAWS = {
    "corrected": ("1", "m", 0.0, 0.0),
    "backstepping": ("1", "m", 1.0, 1.0),
    "printed": ("m", "1", 0.0, 0.0),
}
DRC_LAWS = tuple(_LAWS)


def _law(law: str, m_cyl: float):
    if law not in _LAWS:
        raise ValueError(f"law must be one of {DRC_LAWS}; got {law!r}")
    cm, ca, cz1, cz2 = _LAWS[law]
    val = {"1": 1.0, "m": m_cyl}
    return val[cm], val[ca], cz1, cz2


def z_dynamics_matrix(params: Params, law: str = "corrected", *, k3s2: float | None = None,
                      k2: float | None = None, k1: float | None = None) -> np.ndarray:
    """Matrix A of the closed-loop DRC error dynamics ``zdot = A z + (0, 0, d1)``.

    Parameters
    ----------
    params : Params
        Gains ``drc.k1 [1/s], k2 [N s/m], k3 [1/s], k3s2 [1/s]`` and ``plant.m_cyl [kg]``.
    law : {"corrected", "backstepping"}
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
    m = params.plant.m_cyl
    _, _, cz1, cz2 = _law(law, m)
    g = params.drc
    k1 = g.k1 if k1 is None else float(k1)
    k2 = g.k2 if k2 is None else float(k2)
    k3s2 = g.k3s2 if k3s2 is None else float(k3s2)
    return np.array([
        [-k1, 1.0, 0.0],
        [-cz1, -k2 / m, 1.0 / m],
        [0.0, -cz2 / m, -(g.k3 + k3s2)],
    ])


def drc_errors(t: float, x, xc, params: Params, law: str = "corrected") -> np.ndarray:
    """Backstepping errors ``(z1, z2, z3)`` of eqs. (9)-(11) at state x.

    ``xc`` holds ``(x_c, xdot_c, xddot_c, xdddot_c)`` at time t (m, m/s, m/s^2, m/s^3).
    """
    return _drc(t, x, xc, params, law, None)[0]


def drc_pump_speed(t: float, x, xc, params: Params, law: str = "corrected",
                   model: PlantModel | None = None) -> float:
    """Pump speed w_p [rad/s] of the DRC law (13) with x5eq of (11) in the chosen form.

    Parameters
    ----------
    t : float
        Time, s.
    x : array_like, shape (5,)
        Plant state (eq. (8) layout).
    xc : sequence of 4 floats
        ``x_c`` and its first three derivatives at t.
    params : Params
    law : {"corrected", "backstepping", "printed"}
        See :func:`z_dynamics_matrix`; ``printed`` uses
        ``x5eqa = m_cyl (B_cyl x4 + K_s (x2 - x1)) + xdot_4eq`` verbatim.
    model : PlantModel, optional
        Hydraulic model the controller believes; default the plant model with the
        controller's bulk modulus (section 4.1.2).

    Notes
    -----
    ``xdot_5eq`` is the exact time derivative of x5eq along the mechanical
    equations (8), which the controller knows; it contains neither w_p nor d1.
    """
    return _drc(t, x, xc, params, law, model)[1]


def _drc(t, x, xc, params: Params, law: str, model: PlantModel | None):
    pl, g = params.plant, params.drc
    m, B, Ks = pl.m_cyl, pl.B_cyl, pl.K_s
    c_m, c_a, cz1, cz2 = _law(law, m)
    x1, x2, x3, x4, x5 = (float(v) for v in x)
    c0, c1, c2, c3 = (float(v) for v in xc)
    z1 = x2 - c0
    zd1 = x4 - c1
    x4eq = c1 - g.k1 * z1
    z2 = x4 - x4eq
    xdot4 = (-B * x4 - Ks * (x2 - x1) + x5) / m
    xdot4eq = c2 - g.k1 * zd1
    xddot4eq = c3 - g.k1 * (xdot4 - c2)
    zd2 = xdot4 - xdot4eq
    x5eq = c_m * (B * x4 + Ks * (x2 - x1)) + c_a * xdot4eq - g.k2 * z2 - cz1 * m * z1
    xdot5eq = (c_m * (B * xdot4 + Ks * (x4 - x3)) + c_a * xddot4eq - g.k2 * zd2
               - cz1 * m * zd1)
    z3 = x5 - x5eq
    if model is None:
        model = plant_model(params, beta_e=params.controller.beta_e)
    alpha, beta, phi = hydraulic_coefficients(x2, model)
    wa = -beta * x4 - phi * x5 + xdot5eq
    wp = (wa - g.k3 * z3 - g.k3s2 * z3 - cz2 * z2 / m) / alpha
    return np.array([z1, z2, z3]), wp


def closed_loop_jacobian(params: Params, law: str = "corrected", *, matched: bool = True,
                         x_c: float = 0.0, rel_step: float = 1e-6) -> np.ndarray:
    """Jacobian of the 5-state plant (8) under DRC, at its equilibrium for constant x_c.

    Central finite differences of ``plant.rhs(t, x, drc_pump_speed(x), m)`` with d1 off.

    Parameters
    ----------
    matched : bool
        True: the controller's bulk modulus equals the plant's (the setting of
        Proposition 1).  False: the controller uses ``controller.beta_e`` and the plant
        ``plant.beta_e`` (section 4.1.2).
    x_c : float
        Constant commanded piston position, m.

    Returns
    -------
    numpy.ndarray, shape (5, 5), in the state layout of :mod:`hsea_analysis.plant`.
    """
    pm = plant_model(params, d1_on=False)
    cm = pm if matched else plant_model(params, beta_e=params.controller.beta_e, d1_on=False)
    env, pl = params.environment, params.plant
    # equilibrium: x_cyl = x_c, load at rest, F1 = K_s (x_c - x_load)
    x_load = (pl.K_s * x_c + env.K_e * env.x_e) / (pl.K_s + env.K_e)
    xs = np.array([x_load, x_c, 0.0, 0.0, pl.K_s * (x_c - x_load)])
    xc = (x_c, 0.0, 0.0, 0.0)

    def f(x):
        return rhs(0.0, x, drc_pump_speed(0.0, x, xc, params, law, cm), pm)

    scale = np.array([1e-3, 1e-3, 1e-2, 1e-2, 1e2])
    J = np.empty((5, 5))
    for j in range(5):
        h = rel_step * scale[j]
        e = np.zeros(5)
        e[j] = h
        J[:, j] = (f(xs + e) - f(xs - e)) / (2 * h)
    return J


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
    for frac in np.geomspace(0.02, 0.98, n_rates):
        lam = frac * lam_max
        Q = cp.Variable(A.shape, symmetric=True)
        bb = b.reshape(-1, 1)
        M = Ah @ Q + Q @ Ah.T + 2.0 * lam / sc.omega * Q
        cons = [0.5 * (M + M.T) << 0, cp.bmat([[Q, bb], [bb.T, np.ones((1, 1))]]) >> 0,
                Q >> 1e-12 * np.eye(A.shape[0])]
        prob = cp.Problem(cp.Minimize(Q[0, 0]), cons)
        solver, st = _solve(prob, solvers)
        if not solver or Q.value is None or st not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            continue
        Qv = 0.5 * (Q.value + Q.value.T)
        Qo = Qv * d[:, None] * d[None, :]      # back to original coordinates
        try:
            P = np.linalg.inv(Qo)
            ok_rate = rate_certified_by(P, A) >= lam * (1 - 1e-6)
            ok_in = float(e3 @ P @ e3) <= 1.0 + 1e-6
        except (ValueError, np.linalg.LinAlgError):
            continue
        if ok_rate and ok_in:
            bound = math.sqrt(Qo[0, 0]) * h / lam
            if bound < best[0]:
                best = (bound, lam)
    return best


def _paper_rates(params: Params, k1: float | None = None) -> dict:
    """The decay rates the paper prints, read from :mod:`hsea_analysis.paper_eqs`.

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

    from . import paper_eqs as pe
    from . import symbols as S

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


# ============================================================================ Theorem 1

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


def full_order_matrix(params: Params, K_e: float, B_e: float, law: str = "corrected", *,
                      matched: bool = False, rel_step: float = 1e-6) -> np.ndarray:
    """Jacobian of the full-order C1 impedance loop at rest (x = 0, F_r = 0, x_e = 0).

    States :data:`FULL_STATE_NAMES`: the plant (8) under DRC (13) tracking
    ``x_c = x_r + x_p`` (27) with the impedance filter (26) driven by
    ``E = F_r - K_s (x_cyl - x_load)``; the DRC uses the exact derivatives
    ``xdot_c = xdot_p``, ``xddot_c = (E - B_t xdot_p - K_t x_p)/M_t`` and
    ``xdddot_c = (Edot - B_t xddot_c - K_t xdot_p)/M_t`` with ``Edot = -K_s (x4 - x3)``.
    Central finite differences of :func:`hsea_analysis.plant.rhs` and
    :func:`drc_pump_speed`, d1 off.  The matrix is affine in ``K_e`` and ``B_e``
    (they enter only the load row of the plant).

    Parameters
    ----------
    matched : bool
        False (default): controller bulk modulus ``controller.beta_e``, plant
        ``plant.beta_e`` (section 4.1.2); True: both the plant's.
    """
    imp, pl = params.impedance, params.plant
    pm = plant_model(params, K_e=K_e, B_e=B_e, d1_on=False)
    cm = (plant_model(params, K_e=K_e, B_e=B_e, d1_on=False) if matched
          else plant_model(params, K_e=K_e, B_e=B_e, beta_e=params.controller.beta_e,
                           d1_on=False))
    x_r = params.environment.x_e

    def f(y):
        x, xp, vp = y[:5], y[5], y[6]
        E = -pl.K_s * (x[1] - x[0])
        Ed = -pl.K_s * (x[3] - x[2])
        ap = (E - imp.B_t * vp - imp.K_t * xp) / imp.M_t
        jp = (Ed - imp.B_t * ap - imp.K_t * vp) / imp.M_t
        w = drc_pump_speed(0.0, x, (x_r + xp, vp, ap, jp), params, law, cm)
        return np.concatenate([rhs(0.0, x, w, pm), [vp, ap]])

    y0 = np.zeros(7)
    y0[0] = y0[1] = params.environment.x_e
    scale = np.array([1e-3, 1e-3, 1e-2, 1e-2, 1e2, 1e-3, 1e-2])
    J = np.empty((7, 7))
    for j in range(7):
        h = rel_step * scale[j]
        e = np.zeros(7)
        e[j] = h
        J[:, j] = (f(y0 + e) - f(y0 - e)) / (2 * h)
    return J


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
    for a, b in zip(edges[:-1], edges[1:]):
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


# ============================================================================ Proposition 2


@dataclass(frozen=True)
class Excitation:
    """Excitation of a regressor over sliding windows: eigenvalues of ``int phi phi' dt``.

    Attributes
    ----------
    t_start : numpy.ndarray
        Window start times, s.
    window : float
        Window length T, s.
    lam_min, lam_max : numpy.ndarray
        Smallest / largest eigenvalue of ``int_{t}^{t+T} phi phi' dt`` per window (units
        of phi squared times s; for ``phi = (x_load - x_e, xdot_load)`` the matrix has
        entries in m^2 s, m^2 and m^2/s, so eigenvalues of the raw matrix mix units;
        :func:`adaptation_rates` uses the gain-weighted, unit-consistent form).
    """

    t_start: np.ndarray = field(repr=False)
    window: float
    lam_min: np.ndarray = field(repr=False)
    lam_max: np.ndarray = field(repr=False)
    matrices: np.ndarray = field(repr=False, default=None)

    def levels(self) -> dict:
        return {"window_s": self.window,
                "lam_min_min": float(np.min(self.lam_min)),
                "lam_min_max": float(np.max(self.lam_min)),
                "lam_min_last": float(self.lam_min[-1]),
                "lam_max_last": float(self.lam_max[-1])}


def _cumulative_outer(t, phi):
    """``C[k] = int_{t0}^{t_k} phi phi' dt`` by the trapezoidal rule, shape (N, n, n)."""
    outer = phi[:, :, None] * phi[:, None, :]
    dt = np.diff(t)[:, None, None]
    C = np.zeros_like(outer)
    C[1:] = np.cumsum(0.5 * (outer[1:] + outer[:-1]) * dt, axis=0)
    return C


def _check_traj(t, phi):
    t = np.asarray(t, dtype=float)
    phi = np.asarray(phi, dtype=float)
    if t.ndim != 1 or t.size < 3:
        raise ValueError(f"t must be a 1-D array of >= 3 times; got shape {t.shape}")
    if np.any(np.diff(t) <= 0):
        raise ValueError("t must be strictly increasing")
    if phi.ndim == 1:
        phi = phi[:, None]
    if phi.shape[0] != t.size:
        raise ValueError(f"phi must have shape (len(t), n) = ({t.size}, n); got {phi.shape}")
    return t, phi


def excitation(t, phi, window: float, step: float | None = None) -> Excitation:
    """Smallest eigenvalue of ``int_{s}^{s+T} phi phi' dt`` over sliding windows.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times, s.
    phi : array_like, shape (N, n)
        Regressor samples; for (21) ``phi = (x_load - x_e [m], xdot_load [m/s])``.
    window : float
        Window length T, s.
    step : float, optional
        Spacing of window starts, s (default T/4).

    Returns
    -------
    Excitation

    Notes
    -----
    Proposition 2 needs phi persistently exciting: ``int_t^{t+T} phi phi' >= a I``
    for some ``a, T > 0`` and all t (eq. (24) is only ``Vdot <= 0``).  The integral is
    the trapezoidal rule on the samples, linearly interpolated at window ends.
    """
    t, phi = _check_traj(t, phi)
    if not (0 < window <= t[-1] - t[0]):
        raise ValueError(f"window must be in (0, {t[-1] - t[0]}] s; got {window!r}")
    step = window / 4 if step is None else float(step)
    if step <= 0:
        raise ValueError(f"step must be > 0 s; got {step!r}")
    C = _cumulative_outer(t, phi)
    starts = np.arange(t[0], t[-1] - window + 1e-12 * window, step)
    n = phi.shape[1]
    Cf = C.reshape(len(t), -1)

    def at(s):
        return np.stack([np.interp(s, t, Cf[:, j]) for j in range(n * n)], axis=-1).reshape(
            len(s), n, n)

    M = at(starts + window) - at(starts)
    M = 0.5 * (M + np.swapaxes(M, 1, 2))
    ev = np.linalg.eigvalsh(M)
    return Excitation(starts, float(window), ev[:, 0], ev[:, -1], M)


@dataclass(frozen=True)
class AdaptationRates:
    """Predicted against observed convergence of the estimator (22).

    Attributes
    ----------
    t_start : numpy.ndarray
        Window starts, s.
    predicted_min, predicted_max : numpy.ndarray
        ``lambda_min / lambda_max`` of ``G^1/2 R G^1/2`` with ``R = (1/T) int phi phi' dt``
        over the window and ``G = Gamma^-1`` [1/s]: by averaging, ``eta = G^-1/2 theta~``
        decays no slower than predicted_min and no faster than predicted_max.
    observed : numpy.ndarray
        ``-(ln|eta(t+T)| - ln|eta(t)|) / T`` from the trajectory [1/s].
    observed_K, observed_B : numpy.ndarray
        The same for |K_e_hat - K_e| and |B_e_hat - B_e| separately.
    """

    t_start: np.ndarray = field(repr=False)
    window: float
    predicted_min: np.ndarray = field(repr=False)
    predicted_max: np.ndarray = field(repr=False)
    observed: np.ndarray = field(repr=False)
    observed_K: np.ndarray = field(repr=False)
    observed_B: np.ndarray = field(repr=False)

    def summary(self) -> dict:
        return {"window_s": self.window,
                "predicted_rate_min_mean_per_s": float(np.mean(self.predicted_min)),
                "predicted_rate_max_mean_per_s": float(np.mean(self.predicted_max)),
                "observed_rate_mean_per_s": float(np.mean(self.observed)),
                "observed_rate_K_mean_per_s": float(np.mean(self.observed_K)),
                "observed_rate_B_mean_per_s": float(np.mean(self.observed_B))}


def adaptation_rates(t, phi, theta_tilde, gain, window: float,
                     step: float | None = None) -> AdaptationRates:
    """Relate the excitation of phi to the convergence of ``theta~ = theta_hat - theta``.

    Parameters
    ----------
    t : array_like, shape (N,)
        Times, s.
    phi : array_like, shape (N, 2)
        ``(x_load - x_e, xdot_load)`` (m, m/s).
    theta_tilde : array_like, shape (N, 2)
        ``(K_e_hat - K_e, B_e_hat - B_e)`` (N/m, N s/m).
    gain : array_like, shape (2,) or (2, 2)
        ``Gamma^-1`` of (22) (diagonal ``(gain_K, gain_B)`` in 1/(m^2 s), s/m^2).
    window : float
        Window length, s.

    Notes
    -----
    Eq. (22), ``theta~' = -G phi phi' theta~``; with ``eta = G^-1/2 theta~``,
    ``eta' = -G^1/2 phi phi' G^1/2 eta`` and ``|eta|^2 = theta~' Gamma theta~`` is V of (23).
    """
    t, phi = _check_traj(t, phi)
    th = np.asarray(theta_tilde, dtype=float)
    if th.shape != phi.shape:
        raise ValueError(f"theta_tilde must have the shape of phi {phi.shape}; got {th.shape}")
    G = np.asarray(gain, dtype=float)
    G = np.diag(G) if G.ndim == 1 else G
    if G.shape != (phi.shape[1],) * 2 or np.any(np.linalg.eigvalsh(0.5 * (G + G.T)) <= 0):
        raise ValueError(f"gain must be a positive definite {phi.shape[1]}x{phi.shape[1]} "
                         f"matrix (Gamma^-1); got {G!r}")
    w, V = np.linalg.eigh(0.5 * (G + G.T))
    Gh = V @ np.diag(np.sqrt(w)) @ V.T
    Ghi = V @ np.diag(1.0 / np.sqrt(w)) @ V.T
    ex = excitation(t, phi, window, step)
    Ms = Gh[None] @ (ex.matrices / window) @ Gh[None]
    ev = np.linalg.eigvalsh(0.5 * (Ms + np.swapaxes(Ms, 1, 2)))
    eta = th @ Ghi.T
    norm = np.linalg.norm(eta, axis=1)

    def rate(y):
        a = np.interp(ex.t_start, t, y)
        b = np.interp(ex.t_start + window, t, y)
        with np.errstate(divide="ignore", invalid="ignore"):
            return -(np.log(b) - np.log(a)) / window

    return AdaptationRates(ex.t_start, window, ev[:, 0], ev[:, -1], rate(norm),
                           rate(np.abs(th[:, 0])), rate(np.abs(th[:, 1])))


def ideal_adaptation_trajectory(params: Params, *, t_final: float | None = None,
                                n: int = 4001) -> dict:
    """The adaptive case of section 4.3 with Proposition 1's ideal inner loop.

    Integrates the ideal loop of :func:`ideal_loop_matrices` (``x_cyl = x_c =
    x_r + x_p``) together with the estimator (22), with
    ``x_r = x_e + F_r / K_es_hat`` and ``K_es_hat = K_e_hat K_s / (K_e_hat + K_s)``
    (eqs. (28)-(29)), the force reference of Fig. 3 and the measured contact force
    ``F_e = K_e (x_load - x_e) + B_e xdot_load``.  This is a reduced model (no
    hydraulics), not the simulator; it gives phi(t) and theta~(t) for
    :func:`excitation` and :func:`adaptation_rates` until a simulation is supplied.

    Returns
    -------
    dict with ``t`` [s], ``phi`` (N, 2), ``theta_tilde`` (N, 2), ``K_e_hat``, ``B_e_hat``.
    """
    from scipy.integrate import solve_ivp

    from .model.reference import force_reference

    env, ad, pl = params.environment, params.adaptation, params.plant
    A = ideal_loop_A(params, env.K_e, env.B_e)
    _, _, _, Bu = ideal_loop_matrices(params)
    G = np.array([ad.gain_K, ad.gain_B])
    tf = params.run.t_final if t_final is None else float(t_final)

    def f(t, y):
        x, th = y[:4], y[4:]
        Kh = max(th[0], 1e-9 * pl.K_s)
        Kes = Kh * pl.K_s / (Kh + pl.K_s)
        Fr = float(force_reference(t, params.reference, order=0)[0])
        xr = env.x_e + Fr / Kes
        dx = A @ x + Bu @ np.array([Fr, xr, env.K_e * env.x_e])
        phi = np.array([x[2] - env.x_e, x[3]])
        Fe = env.K_e * phi[0] + env.B_e * phi[1]
        Fe_hat = th @ phi
        dth = -G * phi * (Fe_hat - Fe)
        return np.concatenate([dx, dth])

    y0 = np.concatenate([np.zeros(4), [ad.K_e_hat0, ad.B_e_hat0]])
    y0[2] = env.x_e
    t = np.linspace(0.0, tf, n)
    sol = solve_ivp(f, (0.0, tf), y0, t_eval=t, method="LSODA", rtol=1e-9, atol=1e-12,
                    max_step=params.reference.t_rise / 200)
    if not sol.success:
        raise RuntimeError(f"ideal adaptive loop integration failed: {sol.message}")
    Y = sol.y.T
    phi = np.column_stack([Y[:, 2] - env.x_e, Y[:, 3]])
    th = np.column_stack([Y[:, 4] - env.K_e, Y[:, 5] - env.B_e])
    return {"t": t, "phi": phi, "theta_tilde": th, "K_e_hat": Y[:, 4], "B_e_hat": Y[:, 5],
            "source": "ideal inner loop (x_cyl = x_c) with adaptive x_r; no hydraulics"}


# ============================================================================ analysis


def _get(sim, *names):
    for n in names:
        if isinstance(sim, dict) and n in sim:
            return sim[n]
        if hasattr(sim, n):
            return getattr(sim, n)
    return None


def _iter_runs(obj, depth=0):
    if depth > 3 or obj is None:
        return
    if _get(obj, "t") is not None and _get(obj, "x") is not None:
        yield obj
        return
    if isinstance(obj, dict):
        vals = list(obj.values())
    elif isinstance(obj, (list, tuple)):
        vals = list(obj)
    else:
        vals = [getattr(obj, n) for n in ("runs", "results", "scenarios", "traces")
                if hasattr(obj, n)]
    for v in vals:
        yield from _iter_runs(v, depth + 1)


def _find_run(obj, scenarios: tuple[str, ...]):
    """First non-failed C1 run of the preferred scenario inside a simulation analysis."""
    runs = [r for r in _iter_runs(obj) if not bool(_get(r, "failed"))
            and _get(r, "controller") in (None, "C1")]
    for sc in scenarios:
        for r in runs:
            if _get(r, "scenario") == sc:
                return r
    return None


def _from_simulation(sim, params: Params) -> dict:
    """Pull t, z1, phi and theta~ out of a simulation result (mapping or object).

    Accepts :class:`hsea_analysis.simulate.SimulationResult` (z1 = x_cyl - x_c with
    ``x_c = x_e + F_r / K_es_hat + x_p``, eqs. (27)-(29)) or any mapping/object with
    ``t`` and ``z1`` (or ``x_cyl`` and ``x_c``), and ``x_load``, ``xdot_load``,
    ``K_e_hat``, ``B_e_hat``.
    """
    out = {}
    t = _get(sim, "t", "time")
    if t is None:
        raise ValueError("simulation must provide 't' (times, s)")
    t = np.asarray(t, dtype=float)
    out["t"] = t
    env, pl = params.environment, params.plant
    x = _get(sim, "x")
    xl, vl, x_cyl = _get(sim, "x_load"), _get(sim, "xdot_load"), _get(sim, "x_cyl")
    if x is not None and np.ndim(x) == 2 and np.shape(x)[1] == 5:
        x = np.asarray(x, dtype=float)
        xl, x_cyl, vl = x[:, 0], x[:, 1], x[:, 2]
    Kh, Bh = _get(sim, "K_e_hat"), _get(sim, "B_e_hat")
    z1 = _get(sim, "z1")
    if z1 is None:
        x_c = _get(sim, "x_c")
        if x_c is None:
            x_p, F_r = _get(sim, "x_p"), _get(sim, "F_r")
            if x_p is not None and F_r is not None and Kh is not None:
                Kh_a = np.asarray(Kh, dtype=float)
                Kes = Kh_a * pl.K_s / (Kh_a + pl.K_s)
                x_c = env.x_e + np.asarray(F_r) / Kes + np.asarray(x_p)
        if x_cyl is not None and x_c is not None:
            z1 = np.asarray(x_cyl) - np.asarray(x_c)
    out["z1"] = None if z1 is None else np.asarray(z1, dtype=float)
    opts = _get(sim, "options")
    out["options"] = opts if isinstance(opts, dict) else {}
    if xl is not None and vl is not None and Kh is not None and Bh is not None:
        out["phi"] = np.column_stack([np.asarray(xl) - env.x_e, np.asarray(vl)])
        K_true = _get(sim, "K_e_true", "K_e")
        K_true = env.K_e if K_true is None else np.asarray(K_true, dtype=float)
        out["theta_tilde"] = np.column_stack([np.asarray(Kh) - K_true, np.asarray(Bh) - env.B_e])
        out["K_e_hat"], out["B_e_hat"] = np.asarray(Kh), np.asarray(Bh)
        name = " ".join(str(v) for v in (_get(sim, "controller"), _get(sim, "scenario")) if v)
        out["source"] = f"simulation {name}".strip()
    return out


@dataclass(frozen=True)
class LMIAnalysis:
    """Lyapunov certificates for Proposition 1, Theorem 1 and Proposition 2.

    Build with :func:`analyse`; ``summary()`` is the ``lmi`` section of summary.json,
    ``checks()`` the ledger verdicts.  Arrays are kept for the figures.
    """

    paper_rate: float
    paper_rate_k2_over_m: float
    exact_rate: float
    decay: DecayRate
    identity_rate: float
    identity_rate_closed_form: float
    identity_rate_backstepping: float
    identity_rate_mm_kN: float
    decay_backstepping: DecayRate
    A_z: np.ndarray = field(repr=False)
    A_z_backstepping: np.ndarray = field(repr=False)
    full_order: dict = field(repr=False, default_factory=dict)
    bounds: UltimateBounds | None = None
    bound_vs_simulation: dict | None = None
    k1_sweep: dict = field(repr=False, default_factory=dict)
    robust_common: RobustInterval | None = None
    robust_affine: RobustInterval | None = None
    robust_full_common: RobustInterval | None = None
    robust_full_affine: RobustInterval | None = None
    energy_residual: float = float("nan")
    K_e_grid: np.ndarray = field(repr=False, default=None)
    abscissa_grid: np.ndarray = field(repr=False, default=None)
    K_e_marks: dict = field(default_factory=dict)
    excitation: Excitation | None = field(repr=False, default=None)
    rates: AdaptationRates | None = field(repr=False, default=None)
    adaptation_source: str = ""
    adaptation_traj: dict = field(repr=False, default_factory=dict)
    gains: dict = field(default_factory=dict)
    paper_forms: dict = field(default_factory=dict)
    K_range: tuple = ()

    # ------------------------------------------------------------------ summary
    def summary(self) -> dict:
        d = self.decay
        rc, ra = self.robust_common, self.robust_affine
        b = self.bounds
        ex = self.excitation
        out = {
            "prop1": {
                "certified_decay_rate": d.rate,
                "certified_decay_rate_upper": d.upper,
                "exact_decay_rate": self.exact_rate,
                "paper_decay_rate": self.paper_rate,
                "paper_decay_rate_reading_k2_over_m_cyl": self.paper_rate_k2_over_m,
                "identity_P_decay_rate": self.identity_rate,
                "identity_P_decay_rate_closed_form": self.identity_rate_closed_form,
                "identity_P_decay_rate_backstepping_law": self.identity_rate_backstepping,
                "identity_P_decay_rate_in_mm_mm_per_s_kN": self.identity_rate_mm_kN,
                "certified_decay_rate_backstepping_law": self.decay_backstepping.rate,
                "reverified": bool(d.certificate.reverified),
                "solver": d.certificate.solver,
                "solver_status": d.certificate.solver_status,
                "scaling": d.certificate.scaling.to_json(),
                "A_z": self.A_z.tolist(),
                "z_units": list(Z_UNITS),
                "exact_decay_rate_abs_k3s2": self.gains.get("exact_rate_abs_k3s2"),
                "full_order_spectral_abscissa": {k: v["abscissa"] for k, v in
                                                 self.full_order.items()},
                "full_order_eigenvalues": {k: v["eigenvalues"] for k, v in
                                           self.full_order.items()},
            },
        }
        if b is not None:
            out["prop1"]["ultimate_bound"] = {
                "sup_abs_d1_N_per_s": b.h, "k_s2_arc_per_s": b.k_s2_arc,
                "z1_bound_printed_k3s2_m": b.cascade_printed,
                "z1_bound_abs_k3s2_m": b.cascade_abs, "z1_bound_arc_m": b.cascade_arc,
                "z1_bound_lmi_ellipsoid_printed_m": _num(b.lmi_printed),
                "z1_bound_lmi_ellipsoid_arc_m": _num(b.lmi_arc),
                "z1_bound_paper_route_mixed_units": b.paper_route_arc,
                "printed_k3s2_satisfies_condition_ii": b.condition_ii_printed,
                "method": "cascade: exact peak-to-peak gain h/(k1 k2 (k3 + k_s2)) of the "
                          "triangular z-system (its impulse response is non-negative)",
                "vs_simulation": self.bound_vs_simulation,
            }
        if rc is not None and ra is not None:
            out["robust_K_e"] = {
                "interval": list(ra.interval) if ra.interval else None,
                "feasible": bool(ra.feasible),
                "reverified": bool(ra.certificate is not None and ra.certificate.reverified),
                "method": "piecewise parameter-dependent P(K_e) = P0 + K_e P1 (one per decade), "
                          "multi-convexity + vertex conditions, B_e at both ends",
                "tried": list(ra.tried_max),
                "B_e_range": list(ra.B_e_range),
                "K_range": list(self.K_range),
                "common_P_interval": list(rc.interval) if rc.interval else None,
                "common_P_feasible_on_tried": bool(rc.feasible),
                "common_P_first_infeasible": (list(rc.first_infeasible[0]) + [
                    rc.first_infeasible[1]]) if rc.first_infeasible else None,
                "common_P_reverified": bool(rc.certificate is not None
                                            and rc.certificate.reverified),
                "pointwise_stable_on_tried": bool(ra.pointwise_stable),
                "variable_stiffness_step_inside_common_interval": self.K_e_marks.get(
                    "step_inside_common"),
                "energy_lyapunov_residual": self.energy_residual,
                "full_order": _full_summary(self.robust_full_affine, self.robust_full_common),
                "scaling": ra.certificate.scaling.to_json() if ra.certificate else None,
            }
        if ex is not None:
            r = self.rates
            K = self.adaptation_traj.get("K_e_hat")
            B = self.adaptation_traj.get("B_e_hat")
            out["adaptation"] = {
                "source": self.adaptation_source,
                "excitation_levels": ex.levels(),
                "rates": r.summary() if r is not None else None,
                "gain_weighted_lam_min_last_per_s": float(r.predicted_min[-1]) if r else None,
                "gain_weighted_lam_max_last_per_s": float(r.predicted_max[-1]) if r else None,
                "K_e_hat_final": float(K[-1]) if K is not None else None,
                "B_e_hat_final": float(B[-1]) if B is not None else None,
            }
        return out

    # ------------------------------------------------------------------ checks
    def checks(self) -> list[Check]:
        out = []
        g = self.gains
        pf = self.paper_forms
        A = self.A_z
        S = 0.5 * (A + A.T)
        lp = self.paper_rate
        # -- the paper's V3 = |z|^2/2 against the stated rate (both read from pe.eq16/eq17)
        printed_diag = -np.asarray(pf["loop_rates"])
        off = float(np.max(np.abs(S - np.diag(np.diag(S)))))
        diag_rel = np.abs(np.diag(S) - printed_diag) / np.maximum(np.abs(printed_diag), 1e-300)
        wrong_diag = [Z_NAMES[i] for i in range(3) if diag_rel[i] > 1e-9]
        v3_ok = self.identity_rate >= lp * (1 - 1e-9)
        reasons = []
        if off > pf["cross"] * (1 + 1e-9) + 1e-300:
            reasons.append(f"cross terms the printed (16) drops (largest |sym A_z| off-diagonal "
                           f"{off:.4g}, printed {pf['cross']:.3g})")
        if wrong_diag:
            reasons.append("z^2 coefficients that differ from the printed (16) for "
                           + ", ".join(wrong_diag))
        out.append(Check(
            id="prop1-v3-rate", equations=(15, 16, 17), section="lmi",
            claim="The paper's V3 = |z|^2/2 certifies, for the DRC loop at the file's gains "
                  "(d1 = 0), the decay rate lambda that (17) states",
            verdict="confirmed" if v3_ok else "erratum",
            printed=r"\dot V_3 \le -2\lambda V_3 + \epsilon_3,\ V_3 = \tfrac12|z|^2",
            derived=r"\lambda_{V_3} = -\lambda_{\max}\big(\tfrac12(A_z + A_z^\top)\big)",
            evidence=(f"P = I/2 certifies {self.identity_rate:.8g} 1/s (closed form "
                      f"-lambda_max(sym A_z) = {self.identity_rate_closed_form:.8g}); (17) states "
                      f"{lp:.6g} 1/s; diagonal of sym A_z {np.diag(S).tolist()} against the "
                      f"printed (16) {printed_diag.tolist()}, largest off-diagonal {off:.4g}; "
                      f"V3 adds m^2, (m/s)^2 and N^2, so its rate depends on units: in mm, mm/s "
                      f"and kN the same P = I/2 gives {self.identity_rate_mm_kN:.4g} 1/s"),
            consequence=(("the paper's V3 does certify the stated rate at these gains"
                          if v3_ok else
                          f"the paper's V3 certifies only {self.identity_rate:.10g} 1/s, "
                          f"{(lp - self.identity_rate) / lp:.2e} below the stated {lp:.10g} "
                          f"1/s (in SI units), because of " + "; ".join(reasons or ["its units"]))
                         + f"; with the backstepping cancellation terms (-m_cyl z1 in x5eq, "
                         f"-z2/m_cyl in w_p) P = I/2 certifies "
                         f"{self.identity_rate_backstepping:.6g} 1/s"),
        ))
        # -- the stated rate against the LMI-certified rate
        lam = self.decay.rate
        rel = abs(lam - lp) / lp
        reproduced = self.decay.certificate.reverified
        same = rel <= 1e-3
        own = -np.diag(A)                       # A_z is triangular: its loop rates
        i_bind = int(np.argmin(np.abs(own - self.exact_rate)))
        zb = Z_NAMES[i_bind]
        sw = self.k1_sweep
        departs = [float(k) for k, a, b in zip(sw["k1"], sw["exact"], sw["paper"])
                   if abs(a - b) > 1e-3 * b]
        if not reproduced:
            cons = ("no re-verified LMI certificate: " + self.decay.certificate.message)
        elif same:
            cons = (f"the stated rate is right at these gains because the slowest loop is {zb} "
                    f"(own rate {own[i_bind]:.6g} 1/s), whose coefficient in the printed (16) is "
                    f"{pf['loop_rates'][i_bind]:.6g}")
        else:
            cons = (f"the stated rate {lp:.6g} 1/s {'overstates' if lp > lam else 'understates'}"
                    f" the certified {lam:.6g} 1/s: the slowest loop is {zb} with own rate "
                    f"{own[i_bind]:.6g} 1/s where the printed (16) has "
                    f"{pf['loop_rates'][i_bind]:.6g}")
        if departs:
            cons += (f"; over the k1 sweep the stated rate departs from the exact one for k1 in "
                     f"{[round(k, 4) for k in departs]} 1/s")
        out.append(Check(
            id="prop1-decay-rate", equations=(16, 17), section="lmi",
            claim="The decay rate the paper states ((17) at the file's gains) equals the decay "
                  "rate an LMI certifies for the DRC error loop",
            verdict=("untestable" if not reproduced else "confirmed" if same else "erratum"),
            printed=r"\lambda = " + pf["lambda_tex"],
            derived=r"\lambda^\ast = \max\{\lambda : \exists P \succ 0,\ A_z^\top P + P A_z + "
                    r"2\lambda P \preceq 0\} = -\max\operatorname{Re}\operatorname{eig}(A_z)",
            evidence=(f"LMI bisection certifies lambda* = {lam:.6g} 1/s (infeasible at "
                      f"{self.decay.upper:.6g}, {self.decay.certificate.solver}, reverified "
                      f"{reproduced}); exact -alpha(A_z) = {self.exact_rate:.6g}; loop rates "
                      f"-diag(A_z) = {own.tolist()}; (17) at the file's gains {lp:.6g} 1/s; "
                      f"relative gap {rel:.2e}"),
            consequence=cons,
        ))
        b = self.bounds
        if b is not None:
            k = g["k3s2"]
            ii = k >= 0
            i_ = k >= b.k_s2_arc
            ok = ii and i_
            fails = [c for c, f in (("(i)", not i_), ("(ii)", not ii)) if f]
            z3_rate = g["k3"] + k
            if ok:
                cons = (f"(14) holds, so V3 -> eps3/(2 lambda) in (17) applies; the continuous "
                        f"matched loop keeps |z1| <= {b.cascade_printed:.3g} m")
            else:
                cons = (f"(14){' and '.join(fails)} fail for the file's gain, so the eps3 bound of "
                        f"(16)-(17) is not established; ")
                cons += (f"the z3 loop still has rate k3 + k3s2 = {z3_rate:.4g} 1/s > 0 and d1 "
                         f"alone leaves |z1| <= {b.cascade_printed:.3g} m (with k_s2 = "
                         f"{b.k_s2_arc:.4g} 1/s: {b.cascade_arc:.3g} m)"
                         if z3_rate > 0 else
                         f"k3 + k3s2 = {z3_rate:.4g} 1/s <= 0: the z3 loop is not stable")
            out.append(Check(
                id="prop1-robust-gain", equations=(14, 17, 39), section="lmi",
                claim="The parameter file's robust gain k3s2 meets the ARC conditions (14)(i) "
                      "z3 (w_s2 + d1) <= eps3 and (ii) z3 w_s2 <= 0 for the disturbance (39)",
                verdict="confirmed" if ok else "erratum",
                printed=r"k_{3s2} = -\frac{1}{4\epsilon_3}",
                derived=r"w_{s2} = -k_{s2} z_3:\ \text{(ii)} \iff k_{s2} \ge 0,\ \text{(i)} "
                        r"\Leftarrow k_{s2} \ge \frac{h^2}{4\epsilon_3},\ h = \sup_t |d_1(t)|",
                evidence=(f"file k3s2 = {k:.6g} 1/s; (ii) needs k3s2 >= 0: "
                          f"{'holds' if ii else 'fails'}; sup|d1| = {b.h:.6g} N/s from the "
                          f"disturbance parameters of (39), so (i) needs k3s2 >= h^2/(4 eps3) = "
                          f"{b.k_s2_arc:.6g} 1/s (eps3 = {g['eps3']:g}): "
                          f"{'holds' if i_ else 'fails'}; ultimate |z1| <= "
                          f"{b.cascade_printed:.3g} m with the file's gain (k3 + k3s2 = "
                          f"{z3_rate:.4g} 1/s), {b.cascade_arc:.3g} m with k_s2 = h^2/(4 eps3)"),
                consequence=cons,
                extra={"vs_simulation": self.bound_vs_simulation, "k3s2_file": k,
                       "k3s2_required_min": b.k_s2_arc, "sup_d1": b.h},
            ))
        ra, rc = self.robust_affine, self.robust_common
        if ra is not None and rc is not None:
            whole = ra.feasible and ra.certificate is not None and ra.certificate.reverified
            kin = [n for n in ("K_e", "K_e_final", "K_e_rigid")
                   if ra.interval is not None
                   and ra.interval[0] <= self.K_e_marks[n] <= ra.interval[1]]
            out.append(Check(
                id="thm1-robust-stability", equations=(31, 33, 34), section="lmi",
                claim="The force error of the impedance loop converges (e_ss -> 0) for an "
                      "unknown environment stiffness",
                verdict="confirmed" if whole else ("gap" if ra.interval else "not-reproduced"),
                derived=r"P(K_e) = P_0 + K_e P_1,\ A(K_e)^\top P + P A(K_e) \prec 0\ "
                        r"\forall K_e \in [K_{lo}, K_{hi}]",
                evidence=(f"parameter-dependent P certifies the ideal loop for K_e in "
                          f"{_fmt_iv(ra.interval)} N/m with B_e in {list(ra.B_e_range)} (tried "
                          f"{_fmt_iv(ra.tried_max)}); a common quadratic P only for "
                          f"{_fmt_iv(rc.interval)} N/m (first infeasible "
                          f"{_fmt_iv(rc.first_infeasible[0]) if rc.first_infeasible else '-'}); "
                          f"energy function residual {self.energy_residual:.2e}; full-order C1 "
                          f"loop (7 states, bulk-modulus mismatch): parameter-dependent P on "
                          f"{_fmt_iv(self.robust_full_affine.interval if self.robust_full_affine else None)}"
                          f", common P on "
                          f"{_fmt_iv(self.robust_full_common.interval if self.robust_full_common else None)}"
                          f"; pointwise stable on the tried range: {ra.pointwise_stable}"),
                consequence=((f"the paper takes the final value of (33) without showing "
                              f"stability; a parameter-dependent Lyapunov function shows the "
                              f"ideal loop stable for every constant K_e on "
                              f"{_fmt_iv(ra.interval)} N/m (covering {', '.join(kin) or 'none'} "
                              f"of the file's stiffnesses), so the final-value argument is valid "
                              f"there" if whole else
                              f"stability is certified only on {_fmt_iv(ra.interval)} N/m of the "
                              f"tried {_fmt_iv(ra.tried_max)} N/m (covering "
                              f"{', '.join(kin) or 'none'} of the file's stiffnesses); outside it "
                              f"the final-value argument of (33) is not backed")
                             + (f". A common P (stability under arbitrary time-variation of K_e) "
                                f"exists only on {_fmt_iv(rc.interval)} N/m"
                                if not (rc.feasible and rc.certificate is not None
                                        and rc.certificate.reverified) else
                                ". A common P covers the whole tried range as well")),
            ))
        if self.excitation is not None and self.rates is not None:
            r = self.rates
            K = self.adaptation_traj.get("K_e_hat")
            B = self.adaptation_traj.get("B_e_hat")
            th = np.asarray(self.adaptation_traj["theta_tilde"])
            lmin, lmax = float(r.predicted_min[-1]), float(r.predicted_max[-1])
            ratio = lmin / lmax if lmax > 0 else 0.0
            pe_ok = ratio >= PE_RATIO_THRESHOLD
            # weakest direction of the last window's Gamma^-1-weighted Gramian, in eta = G^-1/2 theta~
            Gh = np.diag(np.sqrt(self.gains["adaptation_gain"]))
            Mw = Gh @ (self.excitation.matrices[-1] / r.window) @ Gh
            w_, V_ = np.linalg.eigh(0.5 * (Mw + Mw.T))
            u = V_[:, 0]
            frac_B = float(u[1] ** 2 / (u @ u))
            weak = "B_e" if frac_B >= 0.5 else "K_e"
            K_true = float(K[-1] - th[-1, 0]) if K is not None else float("nan")
            B_true = float(B[-1] - th[-1, 1]) if B is not None else float("nan")
            err_K = float(abs(th[-1, 0]) / abs(K_true)) if K_true else float("nan")
            err_B = float(abs(th[-1, 1]) / abs(B_true)) if B_true else float("nan")
            t_end = float(self.excitation.t_start[-1] + r.window)
            if pe_ok:
                cons = (f"phi is exciting in the last window: the estimator contracts "
                        f"|Gamma^1/2 theta~| at between {lmin:.3g} and {lmax:.3g} 1/s there "
                        f"(observed {r.observed[-1]:.3g} 1/s); final relative errors K_e "
                        f"{err_K:.2e}, B_e {err_B:.2e}")
            else:
                cons = (f"Proposition 2's PE condition fails on this run: the weakly excited "
                        f"direction is mostly {weak} ({max(frac_B, 1 - frac_B):.0%} of V), so "
                        f"{weak}_hat need not converge; at t = {t_end:.3g} s the relative errors "
                        f"are K_e {err_K:.2e}, B_e {err_B:.2e}")
            out.append(Check(
                id="prop2-pe-on-run", equations=(21, 22, 24), section="lmi",
                claim="On the paper's adaptive run the regressor phi = (x_load - x_e, xdot_load) "
                      "is persistently exciting over the last window, as Proposition 2 needs for "
                      "K_e_hat -> K_e and B_e_hat -> B_e",
                verdict="confirmed" if pe_ok else "not-reproduced",
                derived=(r"\lambda_{\min}/\lambda_{\max}\Big(\Gamma^{-1/2}\tfrac1T\int_{t}^{t+T}"
                         r"\phi\phi^\top d\tau\,\Gamma^{-1/2}\Big) \ge "
                         + f"{PE_RATIO_THRESHOLD:g}"),
                evidence=(f"along {self.adaptation_source}, last window [{t_end - r.window:.3g}, "
                          f"{t_end:.3g}] s (T = {r.window} s): Gamma^-1-weighted Gramian "
                          f"eigenvalues {lmin:.3e} and {lmax:.3e} 1/s, ratio {ratio:.2e} "
                          f"(threshold {PE_RATIO_THRESHOLD:g}); weakest direction (K_e, B_e) = "
                          f"({abs(u[0]):.3g}, {abs(u[1]):.3g}) of eta = Gamma^1/2 theta~; observed rate of "
                          f"|Gamma^1/2 theta~| {r.observed[-1]:.3g} 1/s; estimates at the end "
                          f"K_e_hat = {float(K[-1]):.6g} (true {K_true:.6g}), B_e_hat = "
                          f"{float(B[-1]):.6g} (true {B_true:.6g})"),
                consequence=cons,
                extra={"gramian_ratio_last_window": ratio, "threshold": PE_RATIO_THRESHOLD,
                       "weak_direction": u.tolist()},
            ))
        return out


def _full_summary(fa, fc):
    if fa is None or fc is None:
        return None
    return {"loop": "C1 corrected DRC + impedance filter + 5-state plant, controller bulk "
                    "modulus != plant's, linearised at rest (7 states)",
            "interval": list(fa.interval) if fa.interval else None,
            "feasible": bool(fa.feasible),
            "reverified": bool(fa.certificate is not None and fa.certificate.reverified),
            "common_P_interval": list(fc.interval) if fc.interval else None,
            "pointwise_stable_on_tried": bool(fa.pointwise_stable)}


def _num(v):
    return None if v is None or not math.isfinite(v) else float(v)


def _fmt_iv(iv):
    if iv is None:
        return "none"
    return f"[{iv[0]:.4g}, {iv[1]:.4g}]"


def analyse(params: Params, simulation=None, *, k1_values: Sequence[float] | None = None,
            K_range: tuple[float, float] | None = None, window: float = 1.0) -> LMIAnalysis:
    """Run every certificate of this module for ``params``.

    Parameters
    ----------
    params : Params
    simulation : SimulationResult, mapping or object, optional
        A simulated run (see ``_from_simulation``) used both for the ultimate bound and
        for the excitation, or ``{"position": run1, "adaptation": run2}`` to use
        different runs (e.g. the ``known`` scenario for the bound, since with adaptation
        the x_c derivatives the DRC uses ignore K_e_hat'), either may be omitted.
        Without it the excitation uses :func:`ideal_adaptation_trajectory`.
    k1_values : sequence of float, optional
        k1 values (1/s) for the decay-rate sweep figure.
    K_range : (float, float), optional
        K_e range to certify, N/m.  Default: ``[1e2, 1e9]`` widened to cover the
        file's K_e, K_e_final and K_e_rigid by a factor 10 either side.  A given
        range is widened only as far as ``[K_e/10, 10 K_e]`` (the expansion centre).
    window : float
        Excitation window, s.
    """
    g, pl, env = params.drc, params.plant, params.environment
    K_range = _K_range_for(params, K_range)
    forms = _paper_rates(params)
    A = z_dynamics_matrix(params)
    Ab = z_dynamics_matrix(params, "backstepping")
    dec = max_decay_rate(A)
    dec_b = max_decay_rate(Ab)
    id_rate = rate_certified_by(0.5 * np.eye(3), A)
    id_cf = float(-np.max(np.linalg.eigvalsh(0.5 * (A + A.T))))
    id_b = rate_certified_by(0.5 * np.eye(3), Ab)
    # the paper's V3 adds m^2, (m/s)^2 and N^2: in mm, mm/s and kN the same P = I/2 gives
    T = np.diag([1e3, 1e3, 1e-3])
    id_mm_kN = rate_certified_by(0.5 * np.eye(3), T @ A @ np.linalg.inv(T))
    full = {}
    for law in ("corrected", "backstepping", "printed"):
        for matched in (True, False):
            J = closed_loop_jacobian(params, law, matched=matched)
            ev = np.linalg.eigvals(J)
            full[f"{law}_{'matched' if matched else 'beta_mismatch'}"] = {
                "abscissa": float(np.max(ev.real)),
                "eigenvalues": [[float(e.real), float(e.imag)] for e in ev]}
    bounds = ultimate_bounds(params)
    if isinstance(simulation, dict) and ("position" in simulation or "adaptation" in simulation):
        sim_pos, sim_ad = simulation.get("position"), simulation.get("adaptation")
    elif simulation is not None and _get(simulation, "t") is None:
        # an analysis object holding several runs (e.g. the report's simulation stage)
        sim_pos = _find_run(simulation, ("known", "rigid"))
        sim_ad = _find_run(simulation, ("adaptive",))
    else:
        sim_pos = sim_ad = simulation
    sim = _from_simulation(sim_pos, params) if sim_pos is not None else {}
    sim_a = _from_simulation(sim_ad, params) if sim_ad is not None else {}
    bvs = None
    if sim.get("z1") is not None:
        P = sim["options"].get("P", {}) if sim.get("options") else {}
        printed = P.get("drc_robust", 1.0) == 1.0
        bound = bounds.cascade_printed if printed else bounds.cascade_abs
        bvs = compare_bound_with_trajectory(sim["t"], sim["z1"], bound)
        bvs.update({"robust_term": "printed k3s2" if printed else "|k3s2|",
                    "continuous": sim["options"].get("continuous"),
                    "beta_matched": (P.get("beta_c") == P.get("beta_p")) if P else None})
    k1s = (np.geomspace(10.0, 3000.0, 10) if k1_values is None
           else np.asarray(k1_values, dtype=float))
    lam_lmi, lam_id, lam_ex = [], [], []
    for k1 in k1s:
        Ak = z_dynamics_matrix(params, k1=k1)
        lam_lmi.append(max_decay_rate(Ak, rtol=1e-3).rate)
        lam_id.append(rate_certified_by(0.5 * np.eye(3), Ak))
        lam_ex.append(-spectral_abscissa(Ak))
    sweep = {"k1": k1s, "lmi": np.array(lam_lmi), "identity": np.array(lam_id),
             "exact": np.array(lam_ex),
             "paper": np.array([_paper_rates(params, k1=k)["lambda"] for k in k1s])}
    rc = robust_K_e_interval(params, "common", K_range=K_range)
    ra = robust_K_e_interval(params, "affine", K_range=K_range)
    rfc = robust_K_e_interval(params, "common", K_range=K_range, loop="full")
    rfa = robust_K_e_interval(params, "affine", K_range=K_range, loop="full")
    Pe = ideal_loop_energy(params, env.K_e)
    Ai = ideal_loop_A(params, env.K_e, env.B_e)
    Lres = Ai.T @ Pe + Pe @ Ai + np.diag([0, params.impedance.B_t, 0, env.B_e])
    e_res = float(np.max(np.abs(Lres)) / np.max(np.abs(Ai.T @ Pe)))
    A0, AK, AB, _ = ideal_loop_matrices(params)
    Kg = np.geomspace(K_range[0], K_range[1], 200)
    absc = np.array([spectral_abscissa(A0 + k * AK + env.B_e * AB) for k in Kg])
    marks = {"K_e": env.K_e, "K_e_final": env.K_e_final, "K_e_rigid": env.K_e_rigid}
    if rc.interval is not None:
        marks["step_inside_common"] = bool(rc.interval[0] <= min(env.K_e, env.K_e_final)
                                           and max(env.K_e, env.K_e_final) <= rc.interval[1])
    else:
        marks["step_inside_common"] = False
    if "phi" in sim_a:
        traj = sim_a
    else:
        traj = ideal_adaptation_trajectory(params)
    ex = excitation(traj["t"], traj["phi"], window)
    rates = adaptation_rates(traj["t"], traj["phi"], traj["theta_tilde"],
                             [params.adaptation.gain_K, params.adaptation.gain_B], window)
    gains = {"k1": g.k1, "k2": g.k2, "k3": g.k3, "k3s2": g.k3s2, "eps3": g.eps3,
             "m_cyl": pl.m_cyl,
             "adaptation_gain": [params.adaptation.gain_K, params.adaptation.gain_B],
             "exact_rate_abs_k3s2": -spectral_abscissa(z_dynamics_matrix(params,
                                                                         k3s2=abs(g.k3s2)))}
    return LMIAnalysis(
        paper_rate=forms["lambda"], paper_rate_k2_over_m=min(g.k1, g.k2 / pl.m_cyl, g.k3),
        exact_rate=-spectral_abscissa(A), decay=dec, identity_rate=id_rate,
        identity_rate_closed_form=id_cf, identity_rate_backstepping=id_b,
        identity_rate_mm_kN=id_mm_kN,
        decay_backstepping=dec_b, A_z=A, A_z_backstepping=Ab, full_order=full, bounds=bounds,
        bound_vs_simulation=bvs, k1_sweep=sweep, robust_common=rc, robust_affine=ra,
        robust_full_common=rfc, robust_full_affine=rfa,
        energy_residual=e_res, K_e_grid=Kg, abscissa_grid=absc, K_e_marks=marks,
        excitation=ex, rates=rates, adaptation_source=traj.get("source", "simulation"),
        adaptation_traj=traj, gains=gains, paper_forms=forms, K_range=tuple(K_range))


def _K_range_for(params: Params, K_range) -> tuple[float, float]:
    """K_e range for the robust certificates, N/m (see :func:`analyse`)."""
    env = params.environment
    if K_range is None:
        Ks = [env.K_e, env.K_e_final, env.K_e_rigid]
        return (min(1e2, min(Ks) / 10.0), max(1e9, max(Ks) * 10.0))
    lo, hi = (float(K_range[0]), float(K_range[1]))
    if not (0 < lo < hi):
        raise ValueError(f"K_range must be (lo, hi) with 0 < lo < hi N/m; got {K_range!r}")
    return (min(lo, env.K_e / 10.0), max(hi, env.K_e * 10.0))
