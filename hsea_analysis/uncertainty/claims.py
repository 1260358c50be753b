"""The claims a sample can judge, each with its criterion and the continuous quantity behind it.

Each study claim is an envelope criterion (:data:`hsea_analysis.envelopes.CRITERIA`: the same
computation that decides the register's claims, run at the sample's parameters) plus the
continuous quantity that the criterion thresholds, on which the sensitivity is computed:

* ``c1-sampled``: the largest spectral radius of the full-order C1 loop sampled at run.dt over
  the full-order study's operating points (holds below 1);
* ``pid-works``: the worst of the six PID runs' mean ``|E|`` over the last second, over F_max
  (holds below ``WORKS_SS_FRACTION`` with every run complete);
* ``estimates-converge``: the larger relative error of the final ``K_e_hat``, ``B_e_hat`` of
  the sampled C1 adaptive run (holds below ``_TOL_EST`` with the run complete);
* ``c1-continuous``: the largest real part of the continuous full-order C1 loop's poles over
  the same operating points (holds below 0: the computation of
  :func:`hsea_analysis.envelopes.check_criteria.c1_continuous_stable`, the continuous half of
  ``freq-prop1-inner-loop``), for ``remark3``, judged on that loop;
* ``c2-sampled``: the largest spectral radius of the full-order C2 loop sampled at run.dt over
  the same points (holds below 1), a necessary condition of the PID gains (37)-(38), judged
  on the full-order sampled model;
* ``ideal-margins``: the ideal loop's phase margin at the sample's own environment
  ``(K_e, B_e)`` (holds when the verdict of ``_check_margins``, the check
  ``freq-robust-stiffness-margins``, would confirm that one-point sweep: phase margin >=
  ``PM_LIMIT_DEG`` and gain margin >= ``GM_LIMIT_DB``), for ``remark3``.

The full-order criteria build every row's loops and sample them in one batch
(:func:`hsea_analysis.envelopes.criteria.full_order_poles`); the C1 loops are built once for
both C1 claims.

A quantity is capped at :attr:`StudyClaim.cap` (a failed run, an infinite radius or an error
beyond the cap count as the cap), so that every row has a finite value.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..envelopes.check_criteria import CHECK_CRITERIA
from ..envelopes.criteria import (
    CRITERIA,
    Point,
    estimate_errors,
    full_order_poles,
    pid_runs,
)
from ..frequency.claims import _margins_hold
from ..frequency.study import GM_LIMIT_DB, PM_LIMIT_DEG
from ..frequency.sweeps import ideal_margin_rows
from ..sim.claims import _TOL_EST

__all__ = ["STUDY_CLAIMS", "StudyClaim", "judge_rows", "study_claims"]


@dataclass(frozen=True)
class StudyClaim:
    """A criterion the study judges at every sample, with its continuous quantity.

    Attributes
    ----------
    criterion : str
        Name of the envelope criterion (:data:`hsea_analysis.envelopes.CRITERIA`).
    claims : tuple of str
        The register's claims it decides.
    quantity : str
        What the continuous quantity is (for the report).
    cap : float
        Upper cap of the quantity.
    judge : callable
        ``judge(list of Point, memo: dict) -> (holds: ndarray of bool, quantity: ndarray)``;
        ``memo`` is shared by the claims judged on the same rows.
    description : str
        What holding means, for a claim that is not an envelope criterion of its own.
    """

    criterion: str
    claims: tuple
    quantity: str
    cap: float
    judge: Callable
    description: str = ""

    @property
    def text(self) -> str:
        """What holding means (the criterion's text)."""
        return self.description or next(c.text for c in CRITERIA + CHECK_CRITERIA
                                         if c.name == self.criterion)


def _poles(points, memo, controller):
    if controller not in memo:
        memo[controller] = full_order_poles(points, controller)
    return memo[controller]


def _c1(points, memo):
    q = _poles(points, memo, "C1")[0]
    return q < 1.0, q


def _c1_continuous(points, memo):
    q = _poles(points, memo, "C1")[1]
    # no linearisable point: holds, as c1_continuous_stable (nan, the quantity at its cap)
    return ~(q >= 0.0), q


def _c2(points, memo):
    q = _poles(points, memo, "C2")[0]
    return q < 1.0, q


def _ideal_inputs(p) -> tuple:
    """What the ideal loop at the sample's environment depends on: ``plant.m_load``,
    ``plant.K_s``, ``impedance`` (:func:`hsea_analysis.frequency.ideal.ideal_loop`) and
    ``(K_e, B_e)``; rows equal in these share one sweep (in Saltelli's design, the rows that
    move another parameter)."""
    pl, imp, env = p.plant, p.impedance, p.environment
    return (pl.m_load, pl.K_s, imp.M_t, imp.B_t, imp.K_t, env.K_e, env.B_e)


def _margins(points, memo):
    # one one-point sweep per distinct ideal input, all in one batch (ideal_margin_rows)
    index: dict = {}
    for pt in points:
        index.setdefault(_ideal_inputs(pt.params), pt.params)
    sweeps = [(p, np.array([p.environment.K_e]), np.array([p.environment.B_e]))
              for p in index.values()]
    seen = {}
    for key, rows in zip(index, ideal_margin_rows(sweeps)):
        pm = rows[0]["phase_margin_deg"]
        # no gain crossover: no phase limit (the quantity's cap)
        seen[key] = (_margins_hold(rows), np.inf if pm is None else pm)
    holds, q = np.zeros(len(points), dtype=bool), np.empty(len(points))
    for j, pt in enumerate(points):
        holds[j], q[j] = seen[_ideal_inputs(pt.params)]
    return holds, q


def _pid(points, memo):
    return pid_runs(points)


def _est(points, memo):
    S, dK, dB = estimate_errors(points)
    q = np.where(S == 0, np.maximum(dK, dB), np.inf)
    return (S == 0) & (dK < _TOL_EST) & (dB < _TOL_EST), q


def _claims_of(name: str) -> tuple:
    return next(c.claims for c in CRITERIA if c.name == name)


STUDY_CLAIMS = (
    StudyClaim("c1-sampled", _claims_of("c1-sampled"),
               "largest spectral radius of the sampled full-order C1 loop (holds < 1)", 10.0,
               _c1),
    StudyClaim("pid-works", _claims_of("pid-works"),
               "worst mean |E| over the last second / F_max of the six PID runs (holds < 0.05)",
               1.0, _pid),
    StudyClaim("estimates-converge", _claims_of("estimates-converge"),
               f"larger relative error of the final K_e_hat, B_e_hat (holds < {_TOL_EST:g})",
               1.0, _est),
    StudyClaim("c1-continuous", ("remark3",),
               "largest real part of the continuous full-order C1 loop's poles [1/s] "
               "(holds < 0)", 1e3, _c1_continuous,
               "the continuous full-order C1 loop is stable (every pole in the left half "
               "plane) at every operating point of the full-order study"),
    StudyClaim("c2-sampled", ("eq37-pid-gains", "eq38-pid-gains"),
               "largest spectral radius of the sampled full-order C2 loop (holds < 1)", 10.0,
               _c2, "the full-order C2 loop sampled at run.dt is stable (spectral radius < 1) "
               "at every operating point of the full-order study (necessary for the PID "
               "gains to work)"),
    StudyClaim("ideal-margins", ("remark3",),
               f"phase margin of the ideal loop at the sample's K_e, B_e [deg] (holds >= "
               f"{PM_LIMIT_DEG:g} deg with gain margin >= {GM_LIMIT_DB:g} dB)", 180.0,
               _margins, "the check freq-robust-stiffness-margins on the ideal loop at the "
               "sample's own environment: phase and gain margins at or above the limits"),
)
"""Every claim the study can judge."""


def study_claims(names=None) -> tuple:
    """The study claims named (all by default), in :data:`STUDY_CLAIMS` order.

    Raises
    ------
    ValueError
        For an unknown name.
    """
    if names is None:
        return STUDY_CLAIMS
    known = {c.criterion for c in STUDY_CLAIMS}
    bad = [n for n in names if n not in known]
    if bad:
        raise ValueError(f"unknown study claim {bad[0]!r}; expected one of {sorted(known)}")
    return tuple(c for c in STUDY_CLAIMS if c.criterion in names)


def judge_rows(claims, params_rows) -> tuple[np.ndarray, np.ndarray]:
    """Holds and capped quantity of each claim at each row (None rows: infeasible).

    Returns
    -------
    holds : ndarray of bool, shape (rows, claims)
        False at an infeasible row.
    q : ndarray, shape (rows, claims)
        Capped at each claim's cap; the cap at an infeasible row.
    """
    m = len(params_rows)
    holds = np.zeros((m, len(claims)), dtype=bool)
    q = np.empty((m, len(claims)))
    ok = [j for j, p in enumerate(params_rows) if p is not None]
    pts = [Point(params_rows[j]) for j in ok]
    memo: dict = {}
    for c, claim in enumerate(claims):
        q[:, c] = claim.cap
        if not pts:
            continue
        h, v = claim.judge(pts, memo)
        v = np.asarray(v, dtype=float)
        holds[ok, c] = np.asarray(h, dtype=bool)
        q[ok, c] = np.where(np.isfinite(v), np.minimum(v, claim.cap), claim.cap)
    return holds, q
