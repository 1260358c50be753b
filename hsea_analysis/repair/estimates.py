"""The estimates' repair (Fig. 8, section 4.3): adaptation gains and the ramp's duration.

``estimates-converge`` (the criterion of ``sim-estimates-converge-sampled``, which decides
``s43-estimates-follow`` and, with other checks, ``fig8-converge`` and ``remark2``): the
sampled C1 adaptive run ends with ``K_e_hat`` and ``B_e_hat`` within ``_TOL_EST`` of the
actual values.  The designer's choices are the adaptation gains ``adaptation.gain_K``,
``adaptation.gain_B`` (Gamma^-1 of (22)) and the reference's excitation: the file's
reference is a ramp to ``F_max`` held constant, so its one excitation knob is the ramp's
duration ``reference.t_rise`` (``phi_2 = xdot_load`` is non-zero only during the ramp;
``t_start`` shifts the ramp and adds no excitation, ``F_max`` is the claim's subject and an
envelope assumption).  The ramp must end by ``environment.t_switch`` (the paper's scenario:
the reference settles before the stiffness change).  The initial estimates are not
changed: starting at the answer is not convergence.

The search is vectorised differential evolution (:func:`~.search.evolve`), one batch-kernel
call per generation over candidates x envelope points, with cutting planes over the
envelope of unstated plant values (the worst envelope point added per round), as
:func:`~.problems.repair_c1` does.  The sampled C1 run needs stable C1 gains at 1 kHz: the
search starts from the C1 repair when the user's gains are unstable.
"""

from __future__ import annotations

import math

import numpy as np

from ..envelopes.criteria import Point, batch_metrics
from ..params import Params
from ..sim import kernel as _k
from ..sim.claims import _TOL_EST
from .problems import C1_KEYS, Candidate, _changed, _replace_all, envelope_bases
from .search import boundary_on_ray, evolve
from .space import DesignSpace

__all__ = ["ADAPT_KEYS", "EST_KEYS", "estimate_violation", "repair_estimates"]

ADAPT_KEYS = ("adaptation.gain_K", "adaptation.gain_B")
EST_KEYS = ADAPT_KEYS + ("reference.t_rise",)
_KF = _k.METRIC_NAMES.index("K_e_hat_final")
_BF = _k.METRIC_NAMES.index("B_e_hat_final")


def estimate_violation(params_list) -> np.ndarray:
    """Graded violation of ``estimates-converge`` per set: 0 where it holds.

    The relative errors are those of the criterion (``|K_e_hat - K_e| / K_e``,
    ``|B_e_hat - B_e| / |B_e|``, or ``/ |B_e_hat0|`` when ``B_e = 0``); a set whose ramp
    ends after ``t_switch`` or whose run fails counts 10, one whose larger error ``r`` is
    ``>= _TOL_EST`` counts ``1 + ln(r / _TOL_EST)`` (the claim's verdict is re-checked by the
    criterion itself in :func:`~.verify.claim_holds`).
    """
    v = np.full(len(params_list), 10.0)
    idx = [i for i, p in enumerate(params_list) if p is not None
           and p.reference.t_start + p.reference.t_rise <= p.environment.t_switch]
    if not idx:
        return v
    pts = [Point(params_list[i]) for i in idx]
    M, S = batch_metrics(pts, "C1", "adaptive")
    for i, pt, m, s in zip(idx, pts, M, S):
        env, ad = pt.params.environment, pt.params.adaptation
        B_ref = abs(env.B_e) if env.B_e != 0.0 else abs(ad.B_e_hat0)
        dK = abs(m[_KF] - env.K_e) / env.K_e
        dB = abs(m[_BF] - env.B_e) / B_ref if B_ref > 0 else (
            0.0 if m[_BF] == env.B_e else math.inf)
        r = max(dK, dB)
        if s == 0 and math.isfinite(r):
            v[i] = 0.0 if r < _TOL_EST else 1.0 + math.log(r / _TOL_EST)
    return v


def _label(base: Params, b: Params) -> dict:
    """The assumptions on which envelope point ``b`` differs from ``base``."""
    bd, d = base.as_dict(), b.as_dict()
    return {f"{sec}.{k}": v for sec, vals in d.items() for k, v in vals.items()
            if bd[sec][k] != v}


def repair_estimates(params: Params, base: Params | None = None, popsize: int = 5,
                     maxiter: int = 12, rounds: int = 3) -> Candidate:
    """Nearest ``gain_K, gain_B, t_rise`` (log distance) for which the estimates converge
    at the chosen point and at every envelope point of :func:`~.problems.envelope_bases`.

    Parameters
    ----------
    params : Params
        The user's set (the origin of the distance).
    base : Params, optional
        The set whose C1 gains the runs use (the C1 repair when the user's are unstable at
        ``run.dt``); its changed C1 gains are reported among the changed keys.
    popsize, maxiter : int
        Of each round's differential evolution.
    rounds : int
        Cutting-plane rounds (an envelope point added per round).
    """
    base = base or params
    space = DesignSpace(base, EST_KEYS, span=1e3)
    pool = envelope_bases(base, "estimates-converge")
    bases, log, x, t_b, f, held = [base], [], None, 0.0, None, 0

    def violation(xs):
        vals = [space.values(x) for x in xs]
        sets = [_replace_all(b, v) for v in vals for b in bases]
        return estimate_violation(sets).reshape(len(xs), len(bases)).sum(axis=1)

    for _ in range(rounds):
        f = evolve(space, violation, popsize=popsize, maxiter=maxiter)
        log.append({"bases": len(bases), "evaluations": f.evaluations, "feasible": f.feasible,
                    "distance": f.distance})
        if not f.feasible:
            break
        x, t_b = boundary_on_ray(space, f.x, lambda xs: list(violation(xs) == 0.0))
        held, vals = len(bases), space.values(x)
        worst = estimate_violation([_replace_all(b, vals) for b in pool])
        if not pool or worst.max() == 0.0:
            break
        bases.append(pool[int(np.argmax(worst))])
        log[-1]["added"] = _label(base, bases[-1])
    c1 = {k: (getattr(params.drc, k[4:]), getattr(base.drc, k[4:])) for k in C1_KEYS
          if getattr(base.drc, k[4:]) != getattr(params.drc, k[4:])}
    search = {"method": f"{f.method} (popsize {popsize}, {maxiter} generations per round), "
                        "cutting planes over the envelope", "rounds": log}
    xb = x if x is not None else f.x
    p = _replace_all(base, space.values(xb))
    obj = {"distance": space.distance(xb),
           "kind": "log distance sqrt(sum ln(new/old)^2) over gain_K, gain_B, t_rise, "
                   f"holding at the chosen point and the {max(held - 1, 0)} envelope point(s) the "
                   "cutting planes added" + ("; C1's gains from the C1 repair" if c1 else "")}
    why = "" if x is not None else (
        "differential evolution found no adaptation gains and ramp duration for which the "
        f"estimates end within {100 * _TOL_EST:.0f} % (best summed violation "
        f"{float(violation([f.x])[0]):.3g} over {len(bases)} point(s))")
    return Candidate("estimates-converge", EST_KEYS, p, {**c1, **_changed(space, xb)}, obj,
                     search, why=why, extra={"boundary_fraction": t_b})
