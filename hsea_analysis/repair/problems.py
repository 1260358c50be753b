"""The repair problems: C1's gains at 1 kHz, the PID gains of C2-C4, the robust term of (14).

Each problem states its keys, the criterion it must meet (the claim's own, from
:mod:`hsea_analysis.envelopes.criteria`) and the optimiser that searches it:

* ``c1-sampled``: ``drc.k1, k2, k3``; ``1 - rho >= 0`` for the spectral radius ``rho`` of the
  full-order C1 loop sampled at ``run.dt`` (continuous in the gains), by COBYLA from several
  starts; the envelope of unstated plant values is added point by point (cutting planes)
  until the repair holds across it;
* ``pid-works``: ``pid_position.kp, ki, kd`` on the C2 and C4 runs and ``pid_force.kp, ki, kd``
  on the C3 runs, by vectorised differential evolution, one batch-kernel call per scenario
  and generation;
* ``prop1-robust-gain``: ``drc.k3s2, drc.eps3`` under the corrected (14), ``k3s2 >= 0`` and
  ``k3s2 eps3 >= h^2 / 4`` (``h = sup |d1|``), plus ``k3s2 <= k_max``, the largest gain that
  keeps the 1 kHz C1 loop stable: linear in ``(ln k3s2, ln eps3)``, so a convex problem
  (cvxpy).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from ..envelopes.analysis import assumption_point, evaluate_criterion
from ..envelopes.bisect import bisect_batched
from ..envelopes.criteria import (
    CRITERIA,
    Point,
    batch_metrics,
    c1_sampled_radius,
    full_order_poles,
)
from ..lmi.prop1 import disturbance_sup
from ..params import ParameterError, Params
from ..sim import kernel as _k
from ..sim.study import WORKS_SS_FRACTION
from .search import boundary_on_ray, evolve, local_multistart
from .space import DESIGN_KEYS, DesignSpace

__all__ = ["C1_KEYS", "PID_KEYS", "ROBUST_KEYS", "Candidate", "c2_sampled_radius", "criterion", "envelope_of",
           "envelope_bases", "repair_c1", "repair_pid", "repair_robust", "robust_required", "works"]

C1_KEYS = ("drc.k1", "drc.k2", "drc.k3")
PID_KEYS = {"position": ("pid_position.kp", "pid_position.ki", "pid_position.kd"),
            "force": ("pid_force.kp", "pid_force.ki", "pid_force.kd")}
ROBUST_KEYS = ("drc.k3s2", "drc.eps3")
_PID_RUNS = {"position": (("C2", "rigid"), ("C2", "adaptive"), ("C4", "rigid"),
                          ("C4", "adaptive")),
             "force": (("C3", "rigid"), ("C3", "adaptive"))}
_MEAN_E = _k.METRIC_NAMES.index("mean_abs_E_last_s")


def criterion(name: str):
    """The claim criterion ``name`` of :data:`~hsea_analysis.envelopes.criteria.CRITERIA`."""
    return next(c for c in CRITERIA if c.name == name)


@dataclass
class Candidate:
    """A search's answer before verification."""

    claim: str
    keys: tuple
    params: Params | None
    changed: dict
    objective: dict
    search: dict
    why: str = ""
    extra: dict = field(default_factory=dict)


def works(params_list, runs) -> tuple[np.ndarray, np.ndarray]:
    """Whether each parameter set's runs complete with mean |E| over the last second below
    ``WORKS_SS_FRACTION`` F_max, and a graded violation (0 when it works) for a search.

    A run that fails (end-stop, divergence, RK4 outside its region) counts 10; a completed
    run with ``mean|E| >= thr`` counts ``1 + ln(mean|E| / thr)``; the violation is the sum
    over the runs (so that a search improves the others while one cannot be mended).
    """
    pts = [Point(p) for p in params_list]
    thr = np.array([WORKS_SS_FRACTION * p.reference.F_max for p in params_list])
    v = np.zeros(len(pts))
    for c, s in runs:
        M, S = batch_metrics(pts, c, s)
        e = M[:, _MEAN_E]
        bad = np.where(S != 0, 10.0,
                       np.where(e < thr, 0.0, 1.0 + np.log(np.maximum(e, thr) / thr)))
        v = v + np.nan_to_num(bad, nan=10.0)
    return v == 0.0, v


def c2_sampled_radius(params: Params) -> float:
    """Largest spectral radius of the sampled full-order C2 loop over the study's points
    (the loop of :func:`~hsea_analysis.envelopes.criteria.c1_sampled_radius` with C2;
    :func:`~hsea_analysis.envelopes.criteria.full_order_poles`); ``inf`` without a loop."""
    return float(full_order_poles([Point(params)], "C2")[0][0])


def _replace_all(base: Params, vals: dict) -> Params | None:
    try:
        return base.replace(**vals)
    except ParameterError:
        return None


def envelope_of(params: Params, name: str) -> dict:
    """The envelope of criterion ``name`` over the unstated *plant* values only.

    Readings of the designer's choices (``drc.k3s2``, the PID signs) are left out: a
    repair keeps the file's choices and is judged across what the paper leaves open.
    """
    crit = criterion(name)
    reads = tuple(r for r in crit.reads if r not in DESIGN_KEYS and not r.endswith(".sign"))
    return evaluate_criterion(params, dataclasses.replace(crit, reads=reads))


def envelope_bases(params: Params, name: str) -> list:
    """The user's set at the points :func:`envelope_of` evaluates (one assumption at a time,
    :func:`~hsea_analysis.params.envelope_points`), for the search's cutting planes."""
    from ..params import envelope_points

    crit = criterion(name)
    declared = {a.key: a for a in params.assumptions()}
    group = tuple(declared.values())
    out = []
    for key in crit.reads:
        if key in declared and key not in DESIGN_KEYS and not key.endswith(".sign"):
            for v in envelope_points(declared[key]):
                try:
                    out.append(assumption_point(params, declared[key], v, group).params)
                except ParameterError:
                    continue
    return out


def repair_c1(params: Params, n_starts: int = 4, rounds: int = 4) -> Candidate:
    """Nearest ``k1, k2, k3`` (log distance) with the sampled C1 loop stable across the envelope.

    Cutting planes: the search starts with the user's point; after each round the envelope
    point where the candidate's radius is largest is added to the constraints (the next
    round starts from the candidate), until the candidate holds at every envelope point.
    """
    space = DesignSpace(params, C1_KEYS, span=100.0)
    bases, log, pool = [params], [], envelope_bases(params, "c1-sampled")
    found, x, t_b = None, None, 0.0

    def rho_at(b, vals):
        p = _replace_all(b, vals)
        return math.inf if p is None else c1_sampled_radius(p)

    def margin(xx):
        vals = space.values(xx)
        return min(1.0 - rho_at(b, vals) for b in bases)

    starts = n_starts
    for _ in range(rounds):
        found = local_multistart(space, margin, n_starts=starts,
                                 extra_starts=[] if x is None else [x])
        log.append({"bases": len(bases), "evaluations": found.evaluations,
                    "feasible": found.feasible, "distance": found.distance})
        if not found.feasible:
            break
        x, t_b = boundary_on_ray(space, found.x, lambda xs: [margin(v) >= 0.0 for v in xs])
        vals = space.values(x)
        rhos = [rho_at(b, vals) for b in pool]
        worst = int(np.argmax(rhos))
        if rhos[worst] < 1.0:
            break
        bases.append(pool[worst])
        starts = 1
    search = {"method": "COBYLA from %d starts (Latin hypercube), cutting planes over the "
                        "envelope" % n_starts, "rounds": log}
    if found is None or not found.feasible:
        xb = found.x if found is not None else space.x0
        return Candidate("c1-sampled", C1_KEYS, _replace_all(params, space.values(xb)),
                         _changed(space, xb), _obj(space, xb), search,
                         why="no gains within a factor 100 make the sampled loop stable "
                             f"(best 1 - rho = {margin(xb):.3g})")
    p = space.to_params(x)
    return Candidate("c1-sampled", C1_KEYS, p, _changed(space, x), _obj(space, x), search,
                     extra={"boundary_fraction": t_b})


def _changed(space: DesignSpace, x) -> dict:
    new = space.values(x)
    return {k: (space.value(k), new[k]) for k in space.keys
            if not math.isclose(new[k], abs(space.value(k)), rel_tol=1e-12)}


def _obj(space: DesignSpace, x) -> dict:
    return {"distance": space.distance(x),
            "kind": "log distance sqrt(sum ln(new/old)^2) over the changed gains"}


def repair_pid(params: Params, popsize: int = 5, maxiter: int = 12, joint: tuple = (),
               reuse: Candidate | None = None) -> Candidate:
    """Nearest PID gains of C2/C4 (position) and C3 (force) for which the six runs work.

    ``joint``: further keys searched with the position gains (the adaptation gains: the
    C4 adaptive run's x_r (28) uses K_e_hat), so the answer is the nearest joint change.
    ``reuse``: an earlier answer of this function for the same ``params``, ``popsize`` and
    ``maxiter``; the parts whose keys ``joint`` does not extend (the force gains) are taken
    from it instead of searched again (the searches are seeded: they would find the same).
    """
    x_all, search, feasible, parts = {}, {}, True, {}
    for part, keys in PID_KEYS.items():
        if reuse is not None and not (joint and part == "position"):
            values, entry, ok = reuse.extra["parts"][part]
            search[part] = dict(entry)
            x_all.update(values)
            parts[part] = (values, entry, ok)
            feasible &= ok
            continue
        keys = keys + (joint if part == "position" else ())
        space = DesignSpace(params, keys, span=1e3)
        runs = _PID_RUNS[part]

        def violation(xs, space=space, runs=runs):
            ps = [_replace_all(params, space.values(x)) for x in xs]
            ok = [q for q in ps if q is not None]
            v = np.full(len(ps), 10.0)
            if ok:
                _, vv = works(ok, runs)
                if space.keys[0] == PID_KEYS["position"][0]:  # the sampled C2 loop at 1 kHz
                    vv = vv + 10.0 * (full_order_poles([Point(q) for q in ok], "C2")[0] >= 1.0)
                v[[i for i, q in enumerate(ps) if q is not None]] = vv
            return v

        f = evolve(space, violation, popsize=popsize, maxiter=maxiter)
        search[part] = {"method": f.method, "evaluations": f.evaluations,
                        "feasible": f.feasible, "distance": f.distance,
                        "runs": [f"{c} {s}" for c, s in runs]}
        if f.feasible:
            x, t_b = boundary_on_ray(space, f.x,
                                     lambda xs, vf=violation: list(vf(xs) == 0.0))
            search[part]["boundary_fraction"] = t_b
        else:
            x, feasible = f.x, False
        x_all.update(space.values(x))
        parts[part] = (space.values(x), search[part], bool(f.feasible))
    keys = PID_KEYS["position"] + PID_KEYS["force"] + joint
    space = DesignSpace(params, keys)
    x = np.array([math.log(x_all[k]) for k in keys])
    p = _replace_all(params, space.values(x))
    return Candidate("pid-works", keys, p, _changed(space, x), {
        **_obj(space, x), "performance": "mean |E| over the last second of each run < "
        f"{100 * WORKS_SS_FRACTION:.0f} % F_max (the claim's criterion), as a penalty"},
        search, why="" if feasible else "differential evolution found no gains that work",
        extra={"parts": parts})


def robust_required(params: Params) -> float:
    """``h^2 / 4``: the least ``k3s2 * eps3`` that meets (14)(i) for ``h = sup |d1|`` of (39)."""
    return disturbance_sup(params) ** 2 / 4.0


def _k3s2_max(params: Params, span: float = 1e4) -> tuple[float, bool]:
    """Largest ``k3s2 >= |file's|`` keeping the sampled C1 loop stable at the chosen point and
    at every envelope point of :func:`envelope_bases` (bisection), and whether the bracket's
    top is still stable."""
    k0 = abs(params.drc.k3s2)
    sets = [params, *envelope_bases(params, "c1-sampled")]

    def ok(k):
        return all(c1_sampled_radius(b.replace(**{"drc.k3s2": k}), "printed", 1.0) < 1.0
                   for b in sets)

    if not ok(k0):
        return 0.0, False
    if ok(k0 * span):
        return k0 * span, True
    b = bisect_batched([(math.log(k0), math.log(k0 * span), True, False, 1.0)],
                       lambda batch: [ok(math.exp(v)) for _, v in batch])[0]
    return math.exp(b) * (1.0 - 1e-3), False


def repair_robust(params: Params, base: Params | None = None, margin: float = 0.1
                  ) -> Candidate:
    """Nearest ``(k3s2, eps3)`` meeting the corrected (14) with the 1 kHz loop stable (cvxpy).

    Minimises ``||(ln k3s2 - ln|k3s2_0|, ln eps3 - ln eps3_0)||_2`` subject to
    ``ln k3s2 + ln eps3 >= ln(h^2/4) + ln(1 + margin)`` and ``ln k3s2 <= ln k_max - ln(1 + margin)``; the
    sign is the one (14)(ii) requires (``k3s2 >= 0``).  ``base`` is the set whose C1 gains
    decide ``k_max`` (the C1 repair, when the user's gains are unstable at 1 kHz).
    """
    import cvxpy as cp

    base = base or params
    k0, e0 = abs(params.drc.k3s2), params.drc.eps3
    need = robust_required(params)
    kmax, open_top = _k3s2_max(base)
    u, v = cp.Variable(), cp.Variable()
    cons = [u + v >= math.log(need) + math.log(1.0 + margin)]
    if kmax > 0:
        cons.append(u <= math.log(kmax) - math.log(1.0 + margin))
    prob = cp.Problem(cp.Minimize(cp.norm(cp.hstack([u - math.log(k0), v - math.log(e0)]))),
                      cons)
    prob.solve(solver="CLARABEL")
    search = {"method": f"cvxpy ({prob.solver_stats.solver_name}) in (ln k3s2, ln eps3)",
              "status": prob.status, "k3s2_max": kmax, "k3s2_max_open": open_top,
              "required_product": need}
    keys = ROBUST_KEYS
    if kmax <= 0 or prob.status not in ("optimal", "optimal_inaccurate"):
        return Candidate("prop1-robust-gain", keys, None, {}, {}, search,
                         why="the 1 kHz loop is unstable at the file's C1 gains for any "
                             "robust gain" if kmax <= 0 else f"cvxpy: {prob.status}")
    k, e = math.exp(float(u.value)), math.exp(float(v.value))
    vals = {"drc.k3s2": k, "drc.eps3": e}
    c1 = {key: getattr(base.drc, key.split(".")[1]) for key in C1_KEYS
          if getattr(base.drc, key.split(".")[1]) != getattr(params.drc, key.split(".")[1])}
    p = _replace_all(params, {**c1, **vals})
    changed = {kk: (getattr(params.drc, kk.split(".")[1]), vv) for kk, vv in {**c1, **vals}.items()}
    dist = math.hypot(math.log(k / k0), math.log(e / e0))
    return Candidate("prop1-robust-gain", keys, p, changed, {
        "distance": dist, "kind": "log distance over (|k3s2|, eps3); the sign of k3s2 is set "
        "to the one (14)(ii) needs" + ("; C1's gains from the C1 repair" if c1 else "")},
        search, why="" if p is not None else "outside the plausible ranges")
