"""The searches: bounded local (COBYLA) from several starts, differential evolution, the boundary ray.

Every search minimises the log distance of :class:`~.space.DesignSpace` subject to a
claim's criterion, with scipy's optimisers; the boundary along the ray from the user's
design to the optimum is then located by :func:`~hsea_analysis.envelopes.bisect.bisect_batched`
and the repair placed :data:`~.space.OVERSHOOT` beyond it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import differential_evolution, minimize
from scipy.stats import qmc

from ..envelopes.bisect import bisect_batched
from .space import OVERSHOOT, DesignSpace

__all__ = ["Found", "boundary_on_ray", "local_multistart", "evolve"]


@dataclass(frozen=True)
class Found:
    """An optimiser's answer: the point (log space), its distance, whether it is feasible."""

    x: np.ndarray
    distance: float
    feasible: bool
    evaluations: int
    method: str


def local_multistart(space: DesignSpace, margin: Callable, n_starts: int = 4,
                     seed: int = 0, maxiter: int = 120, tol: float = 1e-6,
                     extra_starts=()) -> Found:
    """Nearest point with ``margin(x) >= 0`` by COBYLA from several starts.

    Parameters
    ----------
    space : DesignSpace
    margin : callable
        ``margin(x) -> float``, continuous, ``>= 0`` where the claim holds (e.g. ``1 - rho``).
    n_starts : int
        The user's design plus ``n_starts - 1`` Latin-hypercube points inside the bounds
        (reduced to a factor 10 around the design).
    extra_starts : sequence of ndarray
        Further starts (e.g. the previous round's answer).
    tol : float
        A COBYLA answer with ``margin >= -tol`` is on the boundary and counts as feasible
        (:func:`boundary_on_ray` then steps past the boundary).
    seed : int
        Of the Latin hypercube (the search is deterministic).

    Returns
    -------
    Found
        The feasible answer of least distance, else the least infeasible one.
    """
    x0 = space.x0
    lo = np.array([max(b[0], x - math.log(10.0)) for b, x in zip(space.bounds, x0)])
    hi = np.array([min(b[1], x + math.log(10.0)) for b, x in zip(space.bounds, x0)])
    starts = [x0, *extra_starts]
    if n_starts > 1:
        s = qmc.LatinHypercube(len(x0), seed=seed).random(n_starts - 1)
        starts += list(qmc.scale(s, lo, hi))
    n_ev = [0]
    cache: dict = {}

    def g(x):
        key = tuple(np.round(x, 12))
        if key not in cache:
            n_ev[0] += 1
            cache[key] = float(margin(np.asarray(x)))
        return cache[key]

    best = None
    for s in starts:
        r = minimize(lambda x: float(np.sum((x - x0) ** 2)), s, method="COBYLA",
                     constraints=[{"type": "ineq", "fun": g}], bounds=space.bounds,
                     options={"maxiter": maxiter, "rhobeg": 0.5, "tol": 1e-4})
        x = np.clip(r.x, [b[0] for b in space.bounds], [b[1] for b in space.bounds])
        cand = Found(x, space.distance(x), g(x) >= -tol, n_ev[0], "COBYLA multistart")
        if best is None or (cand.feasible, -cand.distance) > (best.feasible, -best.distance):
            best = cand
    return Found(best.x, best.distance, best.feasible, n_ev[0], best.method)


def evolve(space: DesignSpace, violation: Callable, seed: int = 0, popsize: int = 5,
           maxiter: int = 12, span: float = 300.0) -> Found:
    """Nearest point with ``violation(X) == 0`` by vectorised differential evolution.

    The objective is ``distance + 100 violation`` (a penalty: any feasible point beats any
    infeasible one for ``violation >= 1`` when infeasible). ``violation`` takes the whole
    population ``X`` of shape ``(n, S)`` at once, so one generation is one batch of runs.

    Parameters
    ----------
    space : DesignSpace
    violation : callable
        ``violation(list of x) -> ndarray`` of ``>= 0`` values, 0 where the claim holds.
    span : float
        Search box ``x0 +- ln(span)`` (inside the space's bounds).
    """
    x0 = space.x0
    bounds = [(max(b[0], x - math.log(span)), min(b[1], x + math.log(span)))
              for b, x in zip(space.bounds, x0)]
    n_ev = [0]

    def f(X):
        X = np.atleast_2d(np.asarray(X).T if np.ndim(X) == 2 else X)
        n_ev[0] += len(X)
        v = np.asarray(violation(list(X)), float)
        d = np.linalg.norm(X - x0, axis=1)
        return d + 100.0 * v

    r = differential_evolution(f, bounds, seed=seed, popsize=popsize, maxiter=maxiter,
                               polish=False, vectorized=True, updating="deferred", x0=x0,
                               init="sobol", tol=1e-3)
    x = np.asarray(r.x)
    feas = float(violation([x])[0]) == 0.0
    return Found(x, space.distance(x), feas, n_ev[0], "differential evolution")


def boundary_on_ray(space: DesignSpace, x_ok, holds: Callable, overshoot: float = OVERSHOOT
                    ) -> tuple[np.ndarray, float]:
    """The claim's boundary on the segment from the user's design to ``x_ok``, and the repair.

    Bisects ``t`` in ``x0 + t (x_ok - x0)`` (``holds`` false at 0, true at 1) with
    :func:`bisect_batched`, then returns ``x0 + t_b (1 + overshoot) (x_ok - x0)`` if the
    criterion holds there, else ``x_ok``, with ``t_b``.

    Parameters
    ----------
    holds : callable
        ``holds(list of x) -> list of bool``.
    """
    x0 = space.x0
    dx = np.asarray(x_ok) - x0
    if holds([x0])[0]:
        return x0, 0.0
    t_b = bisect_batched([(0.0, 1.0, False, False, 1.0)],
                         lambda batch: holds([x0 + v * dx for _, v in batch]))[0]
    t_r = min(t_b * (1.0 + overshoot), 1.0 + overshoot)
    x = x0 + t_r * dx
    if all(np.isfinite(x)) and all(b[0] <= xi <= b[1] for xi, b in zip(x, space.bounds)) \
            and holds([x])[0]:
        return x, t_b
    return np.asarray(x_ok), t_b
