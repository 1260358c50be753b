"""Evaluation of each envelope criterion across the declared assumptions it reads."""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass

from ..params import ParameterError, Params, envelope_points
from .bisect import bisect_batched, sig3
from .check_criteria import CHECK_CRITERIA, shared_runs
from .criteria import CRITERIA, Criterion, Point

__all__ = ["ALL_CRITERIA", "EnvelopeAnalysis", "analyse", "enveloped_claims", "assumption_point", "evaluate_criterion"]

#: every envelope criterion: those of :mod:`.criteria` and of :mod:`.check_criteria`
ALL_CRITERIA = CRITERIA + CHECK_CRITERIA



def enveloped_claims() -> frozenset:
    """The claims whose verdict an envelope criterion can change (its ``decides`` is set):
    ``hsea-report check`` does not evaluate the envelopes, the full report does."""
    return frozenset(k for c in ALL_CRITERIA if c.decides for k in c.claims)


#: points of a range (ends, the chosen value and interior points; envelope_points)
N_POINTS = 5


def assumption_point(params: Params, a, value, group: tuple = ()) -> Point:
    """``params`` with assumption ``a`` at ``value`` (its group's members at the same reading).

    ``drc.k3s2`` readings are read literally (``robust = "printed"``, see :class:`Point`).
    """
    changes = {a.key: value}
    if a.readings is not None and a.group:
        k = a.readings.index(value)
        for b in group:
            if b.group == a.group:
                changes[b.key] = b.readings[k]
    robust = "printed" if a.key == "drc.k3s2" else "corrected"
    return Point(params.replace(**changes), robust)


def _intervals(pts, bounds, lo, hi):
    """``holds_for`` intervals of a range from sorted ``(value, holds)`` and the boundaries
    between neighbours that differ (``bounds[i]`` between ``pts[i]`` and ``pts[i + 1]``)."""
    out, start = [], (lo if pts[0][1] else None)
    for i in range(len(pts) - 1):
        if pts[i][1] != pts[i + 1][1]:
            b = bounds[i]
            if pts[i][1]:
                out.append([start, b])
                start = None
            else:
                start = b
    if start is not None:
        out.append([start, hi])
    return out


def evaluate_criterion(params: Params, crit: Criterion, n: int = N_POINTS) -> dict:
    """The envelope of one criterion: every declared assumption it reads, one at a time,
    plus the corners of its first two ranges; boundaries by batched bisection.

    Returns
    -------
    dict
        ``criterion, check, claims, text, decides, holds_chosen, envelope, corners,
        infeasible, all_hold, none_hold, evaluated``; ``envelope`` is a list of
        ``{assumption, unit, range | readings, points: [[value, holds]], holds_for,
        boundary}``.

    The check criteria's sampled runs are shared within the call (and across the calls of
    an enclosing :func:`~.check_criteria.shared_runs` block), and released when it ends.
    """
    with shared_runs():
        return _evaluate_criterion(params, crit, n)


def _evaluate_criterion(params: Params, crit: Criterion, n: int) -> dict:
    declared = {a.key: a for a in params.assumptions()}
    group = tuple(declared.values())
    used = [declared[k] for k in crit.reads if k in declared]
    jobs, where, infeasible = [Point(params)], [("chosen", None, None)], []
    for a in used:
        for v in envelope_points(a, n):
            try:
                jobs.append(assumption_point(params, a, v, group))
            except ParameterError as exc:
                infeasible.append({"assumption": a.key, "value": v, "reason": str(exc)})
                continue
            where.append(("one", a.key, v))
    ranges = [a for a in used if a.range is not None][:2]
    if len(ranges) == 2:
        (a, b) = ranges
        for va, vb in itertools.product(a.range, b.range):
            try:
                jobs.append(Point(params.replace(**{a.key: va, b.key: vb})))
            except ParameterError as exc:
                infeasible.append({"assumption": f"{a.key}, {b.key}", "value": [va, vb],
                                   "reason": str(exc)})
                continue
            where.append(("corner", (a.key, b.key), (va, vb)))
    res = [bool(r) for r in crit.evaluate(jobs)]
    holds_chosen = res[0]
    env, brackets, owners = [], [], []
    for a in used:
        pts = sorted(((w[2], r) for w, r in zip(where, res) if w[0] == "one" and w[1] == a.key),
                     key=(lambda q: q[0]) if a.range is not None else (lambda q: 0))
        e = {"assumption": a.key, "unit": a.unit, "points": [[v, r] for v, r in pts]}
        if a.range is not None:
            e["range"] = list(a.range)
            e["scale"] = a.scale
            for i in range(len(pts) - 1):
                if pts[i][1] != pts[i + 1][1]:
                    brackets.append((pts[i][0], pts[i + 1][0], pts[i][1], a.scale == "log",
                                     a.range[1] - a.range[0]))
                    owners.append((len(env), i, a))
        else:
            e["readings"] = list(a.readings)
            e["holds_for"] = [v for v, r in pts if r]
            e["boundary"] = []
        env.append(e)

    def run(batch):
        return crit.evaluate([assumption_point(params, owners[i][2], v, group)
                              for i, v in batch])

    found = bisect_batched(brackets, run) if brackets else []
    for e_i, e in enumerate(env):
        if "range" not in e:
            continue
        mine = {i: b for (k, i, _), b in zip(owners, found) if k == e_i}
        pts = e["points"]
        bounds = {i: sig3(b) for i, b in mine.items()}
        e["boundary"] = [bounds[i] for i in sorted(bounds)]
        e["holds_for"] = ([] if not pts else
                          _intervals(pts, bounds, e["range"][0], e["range"][1]))
    corners = [{"assumptions": list(w[1]), "values": list(w[2]), "holds": r}
               for w, r in zip(where, res) if w[0] == "corner"]
    return {"criterion": crit.name, "check": crit.check, "claims": list(crit.claims),
            "text": crit.text, "decides": crit.decides, "holds_chosen": holds_chosen,
            "envelope": env, "corners": corners, "infeasible": infeasible,
            "all_hold": all(res), "none_hold": not any(res),
            "evaluated": len(jobs)}


@dataclass
class EnvelopeAnalysis:
    """The envelopes of every criterion of :data:`ALL_CRITERIA`."""

    params: Params
    results: list
    seconds: float

    def summary(self) -> dict:
        """summary.json ``envelopes``: one entry per criterion.

        The stage's wall time (``seconds``) stays out of it: summary.json is byte-identical
        from build to build."""
        return {"criteria": self.results}

    def checks(self) -> list:
        """No check of its own: the envelopes change claim verdicts (ledger.verdicts)."""
        return []


def analyse(params: Params) -> EnvelopeAnalysis:
    """Evaluate every criterion of :data:`ALL_CRITERIA` across its envelopes (the report's
    ``envelopes`` stage)."""
    t0 = time.perf_counter()
    with shared_runs():  # the check criteria's runs, shared (about 0.7 GB on the paper's set)
        res = [evaluate_criterion(params, c) for c in ALL_CRITERIA]
    return EnvelopeAnalysis(params, res, time.perf_counter() - t0)
