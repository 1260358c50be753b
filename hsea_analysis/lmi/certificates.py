"""Generic Lyapunov LMI certificates (cvxpy), each re-verified independently with numpy.

Every certificate is computed on a diagonally scaled, time-normalised copy of the
system (parameters span 1e-11 to 1e9), solved with Clarabel (again without its own
equilibration, then SCS, see :data:`_ATTEMPTS`), its solver status checked, and then
re-verified independently with numpy eigenvalues.  Each problem shape is one
parametrised (DPP) cvxpy problem, compiled once per process and re-used with new data.
A result tells "infeasible" (the solver proved no certificate of that form exists)
apart from "solver_failed" (no answer, or only cvxpy's ``infeasible_inaccurate``, which
is no proof) and "not_reverified" (the solver claimed a certificate that numpy rejects).

:func:`lyapunov_lmi` (common quadratic P over vertex matrices, with a decay rate),
:func:`max_decay_rate` (bisection), :func:`affine_lyapunov_lmi` (parameter-dependent
``P(k) = P0 + k P1`` with multi-convexity), :func:`rate_certified_by`.
"""

from __future__ import annotations

import functools
import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

__all__ = [
    "STATUSES",
    "Certificate",
    "DecayRate",
    "Scaling",
    "affine_lyapunov_lmi",
    "diagonal_scaling",
    "lyapunov_lmi",
    "max_decay_rate",
    "rate_certified_by",
    "spectral_abscissa",
]

STATUSES = ("certified", "infeasible", "solver_failed", "not_reverified")
#: solver attempts in order, ``(cvxpy solver name, options)``.  The later Clarabel attempts
#: switch off Clarabel's own Ruiz equilibration (the data are already balanced by
#: :func:`diagonal_scaling`) and then also shorten the step.  Why they are needed: in the
#: 7-state loop of Theorem 1 three DRC-placed modes (-100, -335, -3737 1/s on the paper's
#: set) are, to about 1e-6, independent of K_e and B_e, so every vertex shares their left
#: eigenvectors w (``A_i' w = mu w``); ``P = w w'`` then satisfies the homogeneous LMI with
#: equality and the certificates of infeasibility lie on a degenerate face.  Interior-point
#: iterations on such problems end in NumericalError / infeasible_inaccurate, differently
#: for each of these (equivalent) settings; each attempt's answer is still re-checked
_SOLVERS = ("CLARABEL", "SCS")
_ATTEMPTS = {"CLARABEL": ({}, {"equilibrate_enable": False},
                          {"equilibrate_enable": False, "max_step_fraction": 0.95}),
             "SCS": ({"max_iters": 20000, "eps_abs": 1e-9, "eps_rel": 1e-9},)}
#: one lock for the cached parametrised problems (a report may run analyses in threads)
_LOCK = threading.RLock()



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
    """Solve with each solver (and each of its :data:`_ATTEMPTS`) until one is definite."""
    import warnings

    import cvxpy as cp

    last = ""
    uncertain = None
    for name in solvers:
        for opts in _ATTEMPTS.get(name, ({},)):
            try:
                with warnings.catch_warnings():
                    # inaccurate answers are re-verified with numpy; the status is recorded
                    warnings.simplefilter("ignore", UserWarning)
                    problem.solve(solver=name, **opts)
            except cp.error.SolverError as exc:
                last = f"{name}: SolverError {exc}"
                continue
            st = problem.status
            if st in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE, cp.INFEASIBLE):
                return name, st
            if st == cp.INFEASIBLE_INACCURATE:
                # not a proof of infeasibility: try the next attempt, keep it as a last answer
                uncertain = uncertain or (name, st)
            last = f"{name}: {st}"
    if uncertain is not None:
        return uncertain
    return "", last or "no solver ran"


@functools.lru_cache(maxsize=16)
def _common_problem(n: int, m: int):
    """Parametrised (DPP) problem of :func:`lyapunov_lmi` for m vertices of size n.

    Compiled once by cvxpy and re-used with new parameter values across a bisection.
    Returns ``(problem, P, [A_1..A_m], rate, margin)`` (the last three are Parameters).
    """
    import cvxpy as cp

    P = cp.Variable((n, n), symmetric=True)
    As = [cp.Parameter((n, n)) for _ in range(m)]
    rh = cp.Parameter()
    mg = cp.Parameter(nonneg=True)
    I = np.eye(n)
    cons = [P >> I]
    for A in As:
        M = A.T @ P + P @ A + 2.0 * rh * P
        cons.append(0.5 * (M + M.T) << -mg * I)
    # minimising trace(P) keeps the homogeneous problem bounded and P well conditioned;
    # an explicit upper bound on P made Clarabel fail instead of reporting infeasibility
    return cp.Problem(cp.Minimize(cp.trace(P)), cons), P, As, rh, mg


@functools.lru_cache(maxsize=16)
def _affine_problem(n: int, nb: int):
    """Parametrised (DPP) problem of :func:`affine_lyapunov_lmi` for nb damping vertices.

    Returns ``(problem, P0, P1, [A_base_1..A_base_nb], A_delta, rate, margin)``.
    """
    import cvxpy as cp

    P0 = cp.Variable((n, n), symmetric=True)
    P1 = cp.Variable((n, n), symmetric=True)
    Abase = [cp.Parameter((n, n)) for _ in range(nb)]
    Ad = cp.Parameter((n, n))
    rh = cp.Parameter()
    mg = cp.Parameter(nonneg=True)
    I = np.eye(n)
    cons = [P0 >> I, P0 + P1 >> I]
    Q = Ad.T @ P1 + P1 @ Ad
    cons.append(0.5 * (Q + Q.T) >> 0)
    for Ab in Abase:
        for Aa, Pt in ((Ab, P0), (Ab + Ad, P0 + P1)):  # theta = 0 and theta = 1
            M = Aa.T @ Pt + Pt @ Aa + 2.0 * rh * Pt
            cons.append(0.5 * (M + M.T) << -mg * I)
    prob = cp.Problem(cp.Minimize(cp.trace(P0) + cp.trace(P0 + P1)), cons)
    return prob, P0, P1, Abase, Ad, rh, mg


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
    with _LOCK:
        prob, P, Ap, rp, mp = _common_problem(n, len(Ah))
        for p, A in zip(Ap, Ah):
            p.value = A
        rp.value, mp.value = rh, margin
        solver, st = _solve(prob, solvers)
        Pl = None if P.value is None else [np.array(P.value)]
    return _finish(solver, st, Pl, Ah, As, rate, rh, margin, sc, lambda Pl: Pl * len(As))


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
    with _LOCK:
        prob, P0, P1, Bp, Dp, rp, mp = _affine_problem(n, len(Abase))
        for p, A in zip(Bp, Abase):
            p.value = A
        Dp.value, rp.value, mp.value = Ad, rh, margin
        solver, st = _solve(prob, solvers)
        Pl = None if P0.value is None else [np.array(P0.value), np.array(P1.value)]
    thetas = np.linspace(0.0, 1.0, n_check)
    Ah_chk = [Ab + th * Ad for Ab in Abase for th in thetas]
    As_chk = [np.asarray(sc.d)[:, None] * Ah * sc.omega / np.asarray(sc.d)[None, :]
              for Ah in Ah_chk]

    def expand(Pl):
        p0, p1 = Pl
        return [p0 + th * p1 for _ in Abase for th in thetas]

    return _finish(solver, st, Pl, Ah_chk, As_chk, rate, rh, margin, sc, expand)
