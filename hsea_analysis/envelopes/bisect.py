"""Boundaries of a criterion inside a range, by bisection rounds batched across intervals."""

from __future__ import annotations

import math
from collections.abc import Callable

__all__ = ["REL_TOL", "bisect_batched", "sig3"]

REL_TOL = 2e-4
"""Bisection stops when the bracket is narrower than this fraction of its midpoint (or of the
range's span for a bracket around 0), well inside 3 significant figures."""


def sig3(x: float) -> float:
    """``x`` rounded to 3 significant figures."""
    return float(f"{x:.3g}")


def bisect_batched(brackets, evaluate: Callable, max_rounds: int = 60) -> list[float]:
    """Bisect every bracket at once: one ``evaluate`` call per round for all of them.

    Parameters
    ----------
    brackets : list of (lo, hi, holds_lo, log, span)
        ``holds_lo`` is the criterion at ``lo`` (it differs at ``hi``); ``log`` bisects on a
        log scale; ``span`` scales the tolerance of a bracket around 0.
    evaluate : callable
        ``evaluate(list of (index, value)) -> list of bool``: the criterion of bracket
        ``index`` at ``value``.

    Returns
    -------
    list of float
        The boundary of each bracket (midpoint of its final bracket), unrounded.
    """
    state = [[lo, hi, h, log, span] for lo, hi, h, log, span in brackets]

    def done(s):
        lo, hi, _, _, span = s
        scale = max(abs(0.5 * (lo + hi)), 1e-6 * span)
        return abs(hi - lo) <= REL_TOL * scale

    for _ in range(max_rounds):
        live = [i for i, s in enumerate(state) if not done(s)]
        if not live:
            break
        mids = []
        for i in live:
            lo, hi, _, log, _ = state[i]
            mids.append(math.sqrt(lo * hi) if log else 0.5 * (lo + hi))
        res = evaluate(list(zip(live, mids)))
        for i, m, r in zip(live, mids, res):
            if bool(r) == state[i][2]:
                state[i][0] = m
            else:
                state[i][1] = m
    return [math.sqrt(s[0] * s[1]) if s[3] else 0.5 * (s[0] + s[1]) for s in state]
