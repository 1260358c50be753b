"""Verifying a repair like a claim, and its margins to failure.

A repair is checked on the written parameter set with the toolkit's own analyses:
sampled-data stability at ``run.dt`` (eigenvalues of the full-order loop over the study's
points), a certificate where one applies (the LMI decay rate of Proposition 1's z-system,
:func:`~hsea_analysis.lmi.certificates.max_decay_rate`; the corrected (14) for the robust
term), the nonlinear runs of the paper's scenarios through the batch kernel, and the claim's
envelope of unstated plant values (:func:`~.problems.envelope_of`).  The margins to failure
are the factors by which each changed gain can be divided or multiplied, the others fixed,
before the claim fails again (batched bisection, :func:`~hsea_analysis.envelopes.bisect.bisect_batched`).
"""

from __future__ import annotations

import math

import numpy as np

from ..envelopes.bisect import bisect_batched, sig3
from ..envelopes.criteria import batch_metrics, c1_sampled_radius, Point
from ..lmi.certificates import max_decay_rate
from ..lmi.prop1 import z_dynamics_matrix
from ..params import ParameterError, Params
from ..sim import kernel as _k
from ..sim.study import WORKS_SS_FRACTION
from .problems import (_PID_RUNS, Candidate, c2_sampled_radius, criterion, envelope_of,
                       robust_required, works)

__all__ = ["MARGIN_FACTOR", "claim_holds", "margins_to_failure", "verify"]

MARGIN_FACTOR = 10.0
"""Margins to failure are searched up to this factor either way (``>=`` when not reached)."""

_C1_RUNS = (("C1", "rigid"), ("C1", "adaptive"), ("C1", "variable"))
_ALL_PID = _PID_RUNS["position"] + _PID_RUNS["force"]


def _corrected14(p: Params) -> dict:
    need = robust_required(p)
    k, e = p.drc.k3s2, p.drc.eps3
    return {"k3s2": k, "eps3": e, "ii_k3s2_nonneg": bool(k >= 0),
            "i_k3s2_eps3_ge_h2_over_4": bool(k * e >= need), "h2_over_4": need,
            "holds": bool(k >= 0 and k * e >= need)}


def claim_holds(claim: str, params_list) -> list[bool]:
    """The claim's criterion at each parameter set (the chosen point: no envelope).

    ``c1-sampled``: the sampled C1 loop's spectral radius < 1; ``pid-works``: the six PID
    runs work; ``prop1-robust-gain``: the corrected (14) and the sampled C1 loop stable with
    the gain as written; ``estimates-converge``: the criterion of that name (the sampled C1
    adaptive run's final estimates within 5 %).
    """
    if claim == "estimates-converge":
        return [bool(b) for b in criterion(claim).evaluate([Point(p) for p in params_list])]
    if claim == "c1-sampled":
        return [c1_sampled_radius(p, stop_above=1.0) < 1.0 for p in params_list]
    if claim == "pid-works":  # run by run, each on the sets that still work (same verdicts)
        ok = np.ones(len(params_list), dtype=bool)
        for run in _ALL_PID:
            idx = np.flatnonzero(ok)
            if idx.size:
                ok[idx] = works([params_list[i] for i in idx], (run,))[0]
        return [bool(b) for b in ok]
    if claim == "prop1-robust-gain":
        return [_corrected14(p)["holds"] and c1_sampled_radius(p, "printed", 1.0) < 1.0
                for p in params_list]
    raise ValueError(f"unknown repair claim {claim!r}")


def margins_to_failure(claim: str, params: Params, keys, factor: float = MARGIN_FACTOR
                       ) -> dict:
    """``{key: {"down": f, "up": f, "down_open": bool, "up_open": bool}}``.

    ``f`` is the factor (3 significant figures) by which the key can be divided (down) or
    multiplied (up), the others fixed, before ``claim`` fails; ``*_open`` when it still
    holds at ``factor`` or at the end of the key's plausible range (``f`` is then that end).
    """
    brackets, owners, out = [], [], {}

    def at(key, logv):
        try:
            return params.replace(**{key: math.copysign(math.exp(logv), _val(params, key))})
        except ParameterError:
            return None

    ends = []
    for key in keys:
        v = abs(_val(params, key))
        for side, s in (("down", -1.0), ("up", 1.0)):
            ends.append((key, side, math.log(v), math.log(v) + s * math.log(factor)))
    probes = [at(k, e) for k, _, _, e in ends]
    ok_end = claim_holds(claim, [p for p in probes if p is not None])
    it = iter(ok_end)
    for (key, side, lv, le), p in zip(ends, probes):
        held = next(it) if p is not None else True  # outside the range: the range's end
        out.setdefault(key, {})
        if held:
            out[key][side], out[key][side + "_open"] = factor, True
        else:
            brackets.append((lv, le, True, False, 1.0))
            owners.append((key, side, lv))

    def run(batch):
        ps = [at(owners[i][0], v) for i, v in batch]
        res = claim_holds(claim, [p for p in ps if p is not None])
        it2 = iter(res)
        return [next(it2) if p is not None else False for p in ps]

    for (key, side, lv), b in zip(owners, bisect_batched(brackets, run) if brackets else []):
        out[key][side], out[key][side + "_open"] = sig3(math.exp(abs(b - lv))), False
    return out


def _val(p: Params, key: str) -> float:
    sec, name = key.split(".")
    return float(getattr(getattr(p, sec), name))


def _runs(p: Params, runs, robust: str = "corrected") -> dict:
    out, ok = {}, True
    thr = WORKS_SS_FRACTION * p.reference.F_max
    for c, s in runs:
        M, S = batch_metrics([Point(p, robust)], c, s)
        m = M[0]
        good = bool(S[0] == 0 and m[_k.METRIC_NAMES.index("mean_abs_E_last_s")] < thr)
        ok &= good
        out[f"{c} {s}"] = {"status": _k.STATUS_MESSAGES[S[0]] if S[0] >= 0 else
                           "RK4 step outside its stability region",
                           "rms_E": _num(m[_k.METRIC_NAMES.index("rms_E")]),
                           "mean_abs_E_last_s": _num(m[_k.METRIC_NAMES.index("mean_abs_E_last_s")]),
                           "works": good}
    return {"runs": out, "all_work": ok,
            "criterion": f"completes with mean |E| over the last second < "
                         f"{100 * WORKS_SS_FRACTION:.0f} % F_max"}


def _failing_runs(nl: dict, p: Params) -> str:
    thr = WORKS_SS_FRACTION * p.reference.F_max
    parts = [f"{name}: " + (r["status"] if r["status"] != "ok" else
                            f"mean |E| over the last second {r['mean_abs_E_last_s']:.3g} N "
                            f">= {thr:.3g} N")
             for name, r in nl["runs"].items() if not r["works"]]
    return "runs that do not work: " + "; ".join(parts)


def _estimates(p: Params) -> dict:
    M, _S = batch_metrics([Point(p)], "C1", "adaptive")
    return {"criterion": criterion("estimates-converge").text,
            "K_e_hat_final": _num(M[0, _k.METRIC_NAMES.index("K_e_hat_final")]),
            "B_e_hat_final": _num(M[0, _k.METRIC_NAMES.index("B_e_hat_final")]),
            "K_e": p.environment.K_e, "B_e": p.environment.B_e,
            "holds": claim_holds("estimates-converge", [p])[0]}


def _num(x: float):
    return float(x) if math.isfinite(x) else None


def _certificate(p: Params) -> dict:
    A = z_dynamics_matrix(p, k3s2=abs(p.drc.k3s2))
    try:
        d = max_decay_rate(A)
    except ValueError as exc:
        return {"kind": "LMI decay rate of the z-system (Proposition 1)", "holds": False,
                "why": str(exc)}
    return {"kind": "LMI decay rate of the z-system (Proposition 1)",
            "rate": d.rate, "solver": d.certificate.solver,
            "reverified": bool(d.certificate.reverified),
            "holds": bool(d.rate > 0 and d.certificate.reverified)}


def verify(cand: Candidate) -> tuple[dict, bool, str, str]:
    """``(verified, ok, holds_where, why)`` of a candidate on its parameter set.

    ``holds_where`` is ``"across the envelope"`` when the claim's criterion holds at every
    point of its envelope of unstated plant values, else ``"at the chosen point only"``.
    """
    p = cand.params
    if p is None:
        return {}, False, "", cand.why or "no candidate"
    v: dict = {}
    why = []
    if cand.claim in ("c1-sampled", "prop1-robust-gain"):
        robust = "corrected" if cand.claim == "c1-sampled" else "printed"
        rho = c1_sampled_radius(p, robust)
        v["sampled_1kHz"] = {"loop": "C1 full order", "dt": p.run.dt, "spectral_radius": rho,
                             "stable": bool(rho < 1.0)}
        v["certificate"] = _certificate(p)
        v["nonlinear"] = _runs(p, _C1_RUNS, robust)
        if cand.claim == "prop1-robust-gain":
            v["condition_14"] = _corrected14(p)
            if not v["condition_14"]["holds"]:
                why.append("the corrected (14) does not hold")
        if not rho < 1.0:
            why.append(f"the sampled C1 loop has spectral radius {rho:.6g} >= 1")
        if not v["certificate"]["holds"]:
            why.append("no decay-rate certificate")
        if not v["nonlinear"]["all_work"]:
            why.append(_failing_runs(v["nonlinear"], p))
    elif cand.claim == "estimates-converge":
        rho = c1_sampled_radius(p)
        v["sampled_1kHz"] = {"loop": "C1 full order", "dt": p.run.dt, "spectral_radius": rho,
                             "stable": bool(rho < 1.0)}
        v["nonlinear"] = _runs(p, (("C1", "adaptive"),))
        v["estimates"] = _estimates(p)
        if not rho < 1.0:
            why.append(f"the sampled C1 loop has spectral radius {rho:.6g} >= 1")
        if not v["estimates"]["holds"]:
            why.append("the estimates do not end within 5 % (K_e_hat "
                       f"{v['estimates']['K_e_hat_final']:.6g}, B_e_hat "
                       f"{v['estimates']['B_e_hat_final']:.6g})")
    elif cand.claim == "pid-works":
        rho = c2_sampled_radius(p)
        v["sampled_1kHz"] = {"loop": "C2 full order (C3, C4 have no linear loop here: their "
                             "runs decide)", "dt": p.run.dt, "spectral_radius": rho,
                             "stable": bool(rho < 1.0)}
        v["nonlinear"] = _runs(p, _ALL_PID)
        if not rho < 1.0:
            why.append(f"the sampled C2 loop has spectral radius {rho:.6g} >= 1")
        if not v["nonlinear"]["all_work"]:
            why.append(_failing_runs(v["nonlinear"], p))
    env_name = cand.claim if cand.claim in ("pid-works", "estimates-converge") else "c1-sampled"
    env = envelope_of(p, env_name) if not why else None
    if env is not None:
        v["envelope"] = {"criterion": env_name, "all_hold": env["all_hold"],
                         "evaluated": env["evaluated"],
                         "fails_at": [{"assumption": e["assumption"], "value": val}
                                      for e in env["envelope"] for val, ok in e["points"]
                                      if not ok],
                         "holds_for": {e["assumption"]: e["holds_for"] for e in env["envelope"]}}
    where = ("" if why else "across the envelope" if env["all_hold"] else
             "at the chosen point only")
    return v, not why, where, "; ".join(why)
