"""The claims a sample can judge, each with its criterion and the continuous quantity behind it.

Each study claim is an envelope criterion (:data:`hsea_analysis.envelopes.CRITERIA`: the same
computation that decides the register's claims, run at the sample's parameters) plus the
continuous quantity that the criterion thresholds, on which the sensitivity is computed:

* ``c1-sampled``: the largest spectral radius of the full-order C1 loop sampled at run.dt over
  the full-order study's operating points (holds below 1);
* ``pid-works``: the worst of the six PID runs' mean ``|E|`` over the last second, over F_max
  (holds below ``WORKS_SS_FRACTION`` with every run complete);
* ``estimates-converge``: the larger relative error of the final ``K_e_hat``, ``B_e_hat`` of
  the sampled C1 adaptive run (holds below ``_TOL_EST`` with the run complete).

A quantity is capped at :attr:`StudyClaim.cap` (a failed run, an infinite radius or an error
beyond the cap count as the cap), so that every row has a finite value.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..envelopes.criteria import (
    CRITERIA,
    Point,
    c1_sampled_radius,
    estimate_errors,
    pid_runs,
)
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
        ``judge(list of Point) -> (holds: ndarray of bool, quantity: ndarray)``.
    """

    criterion: str
    claims: tuple
    quantity: str
    cap: float
    judge: Callable

    @property
    def text(self) -> str:
        """What holding means (the criterion's text)."""
        return next(c.text for c in CRITERIA if c.name == self.criterion)


def _c1(points):
    q = np.array([c1_sampled_radius(pt.params, pt.robust) for pt in points])
    return q < 1.0, q


def _pid(points):
    return pid_runs(points)


def _est(points):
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
    for c, claim in enumerate(claims):
        q[:, c] = claim.cap
        if not pts:
            continue
        h, v = claim.judge(pts)
        v = np.asarray(v, dtype=float)
        holds[ok, c] = np.asarray(h, dtype=bool)
        q[ok, c] = np.where(np.isfinite(v), np.minimum(v, claim.cap), claim.cap)
    return holds, q
