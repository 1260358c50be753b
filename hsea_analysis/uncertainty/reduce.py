"""Streamed reduction of the study's chunks: probability per claim, Sobol' indices, scatter data.

Memory is bounded whatever ``N``: per claim the reducer keeps integer counts over the study
points (the ``A`` rows, one per sample) and, for the sensitivity, the capped quantity of every
row of the first :data:`SENS_MAX` samples (and the parameter values of the first
:data:`SCATTER_MAX` for the scatter).  Each chunk is written at its samples' global indices
and counts are integers, so the result does not depend on the order in which chunks finish
or on how the samples were split.

Probability: ``k`` of ``n`` feasible study points hold; the 95 % interval is Wilson's score
interval (:func:`wilson`), which treats the points as independent draws: for scrambled Sobol'
points, whose estimate varies less than independent sampling's, it is conservative.

Sensitivity: first-order ``S1`` (Saltelli 2010) and total ``ST`` (Jansen) Sobol' indices of
the capped quantity, by :func:`SALib.analyze.sobol.analyze` on the Saltelli rows
(``calc_second_order=False``), with SALib's bootstrap 95 % half-widths; null where the
quantity's variance over the ``A`` and ``B`` rows is zero (every row at the same value).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

__all__ = ["SCATTER_MAX", "SENS_MAX", "Reducer", "sobol_indices", "wilson"]

SENS_MAX = 1 << 14
"""Samples (from index 0) whose rows are kept for the Sobol' indices."""
SCATTER_MAX = 2000
"""Samples (from index 0) whose parameter values and verdicts are kept for the scatter."""
_Z95 = 1.959963984540054


def wilson(k: int, n: int, z: float = _Z95) -> list:
    """Wilson score interval of a binomial proportion ``k / n`` (95 % by default).

    Returns
    -------
    list of float
        ``[lo, hi]``; ``[0, 1]`` when ``n = 0``.

    Examples
    --------
    >>> wilson(10, 10)[1], round(wilson(10, 10)[0], 6)
    (1.0, 0.722467)
    """
    if n == 0:
        return [0.0, 1.0]
    p = k / n
    d = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    lo, hi = max(0.0, c - h), min(1.0, c + h)
    if k == 0:
        lo = 0.0
    if k == n:
        hi = 1.0
    return [lo, hi]


def _num(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def sobol_indices(Y: np.ndarray, names, seed: int) -> list:
    """First-order and total Sobol' indices of ``Y`` on Saltelli rows (SALib's order).

    Parameters
    ----------
    Y : ndarray, shape (N (D + 2),)
        Outputs in the order ``A_i, AB_i^(1..D), B_i`` per sample.
    names : sequence of str
        The ``D`` parameter names.
    seed : int
        Seed of SALib's bootstrap (a positive integer: SALib reseeds only for a non-zero one).

    Returns
    -------
    list of dict
        ``{parameter, S1, ST, S1_conf, ST_conf}`` per parameter; values None when the
        variance of ``Y`` over the ``A`` and ``B`` rows is zero, or ``N < 2``.
    """
    from SALib.analyze import sobol

    D = len(names)
    Y = np.asarray(Y, dtype=float)
    N = Y.size // (D + 2)
    rows = Y.reshape(N, D + 2) if N else Y.reshape(0, D + 2)
    AB = np.r_[rows[:, 0], rows[:, -1]] if N else np.empty(0)
    if N < 2 or not np.var(AB) > 0:
        return [{"parameter": n, "S1": None, "ST": None, "S1_conf": None, "ST_conf": None}
                for n in names]
    problem = {"num_vars": D, "names": list(names), "bounds": [[0.0, 1.0]] * D}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        S = sobol.analyze(problem, Y, calc_second_order=False, num_resamples=100,
                          conf_level=0.95, print_to_console=False, seed=max(1, int(seed)))
    return [{"parameter": n, "S1": _num(S["S1"][j]), "ST": _num(S["ST"][j]),
             "S1_conf": _num(S["S1_conf"][j]), "ST_conf": _num(S["ST_conf"][j])}
            for j, n in enumerate(names)]


class Reducer:
    """Accumulates chunk results (any order, any split) into the study's result.

    Parameters
    ----------
    n : int
        Samples of the study.
    D : int
        Uncertain parameters.
    C : int
        Claims.
    """

    def __init__(self, n: int, D: int, C: int):
        self.n, self.D, self.C = n, D, C
        self.feasible = 0
        self.holds = np.zeros(C, dtype=np.int64)
        self.q_min = np.full(C, np.inf)
        self.q_max = np.full(C, -np.inf)
        self.done = np.zeros(n, dtype=bool)
        ns, nsc = min(n, SENS_MAX), min(n, SCATTER_MAX)
        self.q_sens = np.full((ns, D + 2, C), np.nan)
        self.sc_values = np.full((nsc, D), np.nan)
        self.sc_holds = np.zeros((nsc, C), dtype=bool)
        self.sc_feasible = np.zeros(nsc, dtype=bool)

    def add(self, res) -> None:
        """Add one :class:`~.study.ChunkResult`; a chunk already added is an error."""
        a, b = res.start, res.stop
        if self.done[a:b].any():
            raise ValueError(f"samples {a}..{b - 1} were already reduced (a chunk counted twice)")
        self.done[a:b] = True
        feas = res.feasible[:, 0]
        self.feasible += int(feas.sum())
        self.holds += res.holds[:, 0, :].sum(axis=0)
        if feas.any():
            qa = res.q[feas, 0, :]
            self.q_min = np.minimum(self.q_min, qa.min(axis=0))
            self.q_max = np.maximum(self.q_max, qa.max(axis=0))
        e = min(b, self.q_sens.shape[0])
        if a < e:
            self.q_sens[a:e] = res.q[:e - a]
        e = min(b, self.sc_values.shape[0])
        if a < e:
            self.sc_values[a:e] = res.values[:e - a]
            self.sc_holds[a:e] = res.holds[:e - a, 0, :]
            self.sc_feasible[a:e] = feas[:e - a]

    @property
    def complete(self) -> bool:
        """Every sample reduced once."""
        return bool(self.done.all())

    def claim(self, c: int, names, seed: int) -> dict:
        """``p_holds``, ``ci95``, counts, quantity range and ``sensitivity`` of claim ``c``."""
        k, n = int(self.holds[c]), self.feasible
        sens = sobol_indices(self.q_sens[:, :, c].reshape(-1), names, seed)
        sens.sort(key=lambda s: -(s["ST"] if s["ST"] is not None else -1.0))
        return {"p_holds": k / n if n else None, "ci95": wilson(k, n), "holds": k,
                "judged": n, "quantity_range": [_num(self.q_min[c]), _num(self.q_max[c])],
                "sensitivity_samples": int(self.q_sens.shape[0]), "sensitivity": sens}
