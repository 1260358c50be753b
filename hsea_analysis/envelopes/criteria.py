"""Each envelope claim's own criterion, ``holds(params) -> bool``, on the model it is judged on.

A criterion is the computation of the claim's deciding check, run at other values of the
assumptions the paper leaves open:

* ``c1-sampled`` (claims about C1 at the paper's 1 kHz): the full-order C1 loop sampled at
  ``run.dt`` (:meth:`hsea_analysis.linear.LinearLoop.sampled`) has spectral radius < 1 at every
  operating point of the frequency analysis's full-order study (the points of
  ``freq-c1-sampled-1khz``);
* ``pid-works`` (the PID gains (37)-(38)): the six sampled runs C2, C3, C4 x rigid, adaptive
  complete with mean ``|E|`` over the last second below ``WORKS_SS_FRACTION`` F_max (the
  criterion of ``sim-pid-gains-displacement``), one batch-kernel call per run length;
* ``estimates-converge`` (Fig. 8, section 4.3): the sampled C1 adaptive run ends with
  ``K_e_hat`` and ``B_e_hat`` within ``_TOL_EST`` of the actual values (the criterion of
  ``sim-estimates-converge-sampled``);
* ``K_e_hat-converges-continuous``: ``K_e_hat`` alone within ``_TOL_EST`` at the end of the
  continuous-control run (supporting: shown, it does not decide the claim).

Every criterion takes a list of parameter sets and returns one bool per set, so that the
simulated ones run all their points in one batch (:func:`batch_metrics`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..frequency.full_order import study_batch, study_points
from ..model.layout import NC
from ..params import Environment, Params
from ..sim import kernel as _k
from ..sim.claims import _TOL_EST
from ..sim.scenarios import _ctrl_id, scenario_setup
from ..sim.stability import rk4_stability
from ..sim.study import WORKS_SS_FRACTION

__all__ = ["CRITERIA", "Criterion", "Point", "batch_metrics", "c1_sampled_radius", "c1_study_loops",
           "estimate_errors", "full_order_poles", "pid_runs"]


def c1_sampled_radius(params: Params, robust: str = "corrected", stop_above: float = math.inf
                      ) -> float:
    """Largest spectral radius of the sampled full-order C1 loop over the study's points.

    The points are those of the frequency analysis (``K_e`` grid x ``(F_op, x_cyl)``);
    a point without an equilibrium is skipped, as there.  ``inf`` when no point is left.
    With ``stop_above``, returns the first radius above it (the criterion needs no more);
    without, the loops are sampled in one batch (:func:`_sampled_radii`, the same numbers).
    """
    if stop_above == math.inf:
        batch, _ = _study_loops([Point(params, robust)], "C1")
        rows = np.flatnonzero(batch.ok)
        return float(np.max(_sampled_radii(batch, params.run.dt, rows))) if rows.size else \
            math.inf
    rho = []
    for fo in c1_study_loops(params, robust):
        M, _ = fo.sampled(params.run.dt)
        rho.append(float(np.max(np.abs(np.linalg.eigvals(M)))))
        if rho[-1] > stop_above:
            return rho[-1]
    return max(rho) if rho else math.inf


def c1_study_loops(params: Params, robust: str = "corrected"):
    """The full-order C1 loops of the study's points (``K_e`` grid x ``(F_op, x_cyl)``), in
    order; a point without an equilibrium is skipped."""
    batch, _ = _study_loops([Point(params, robust)], "C1")
    for i in np.flatnonzero(batch.ok):
        yield batch.loop(int(i))


def _study_loops(points, controller: str):
    """The full-order loops of every point at the study's points (one
    :func:`~hsea_analysis.frequency.full_order.study_batch`), and the index of their point.

    As :func:`c1_sampled_radius`: a study point without an equilibrium is skipped (its loop
    is not ``batch.ok``); C1 reads ``Point.robust`` (C2 has no robust term).
    """
    params = [pt.params for pt in points]
    owner, K, F, x = study_points(params)
    B = np.array([p.environment.B_e for p in params])[owner]
    robust = [pt.robust if controller == "C1" else "corrected" for pt in points]
    return study_batch(params, controller, owner, K, B, F, x, robust), owner


def full_order_poles(points, controller: str = "C1") -> tuple[np.ndarray, np.ndarray]:
    """Per point, the largest sampled spectral radius and continuous real part of the loops.

    The full-order ``controller`` loops of every point at every point of the frequency
    analysis's full-order study (as :func:`c1_sampled_radius`) are built, sampled at each
    point's ``run.dt`` (:meth:`hsea_analysis.linear.LinearLoop.sampled`) in one batched
    :func:`~hsea_analysis.linear.sample_with_reference` call per ``dt``, and their eigenvalues
    taken in one batched call.

    Returns
    -------
    rho : ndarray
        Largest ``|z|`` of the sampled loops (``inf`` for a point without a loop); for C1 the
        numbers of :func:`c1_sampled_radius`.
    re : ndarray
        Largest real part [1/s] of the continuous loops' poles (``nan`` without a loop).
    """
    # points equal in what the loops read are computed once (in Saltelli's design, the rows
    # that move an estimator's initial value, the disturbance or environment.K_e)
    slot: dict = {}
    of = np.array([slot.setdefault(_loop_key(pt), len(slot)) for pt in points], dtype=np.int64)
    firsts = {j: pt for pt, j in zip(points, of)}
    points = [firsts[j] for j in range(len(slot))]
    m = len(points)
    rho, re = np.full(m, -np.inf), np.full(m, -np.inf)
    batch, owner = _study_loops(points, controller)
    ok = batch.ok
    owner = owner[ok]
    if owner.size:
        dts = np.array([points[j].params.run.dt for j in owner])
        r = np.empty(owner.size)
        for dt in np.unique(dts):
            g = np.flatnonzero(ok)[dts == dt]
            r[dts == dt] = _sampled_radii(batch, dt, g)
        np.maximum.at(rho, owner, r)
        np.maximum.at(re, owner, np.linalg.eigvals(batch.A[ok]).real.max(1))
    none = np.bincount(owner, minlength=m) == 0
    rho[none], re[none] = np.inf, np.nan
    return rho[of], re[of]


#: what the full-order loops do not read: the estimator (the loops know the environment), the
#: disturbance (linearised without it) and ``environment.K_e`` (the study's ``K_e`` grid
#: replaces it); tests/test_envelopes.py checks that changing these leaves the loops equal
_LOOP_FREE_SECTIONS = ("adaptation", "disturbance")
_KEY_FIELDS = tuple(f.name for f in dataclasses.fields(Params)
                    if f.compare and f.name not in (*_LOOP_FREE_SECTIONS, "environment"))
_ENV_KEY_FIELDS = tuple(f.name for f in dataclasses.fields(Environment) if f.name != "K_e")


def _loop_key(pt) -> tuple:
    """Everything of a :class:`Point` its full-order loops read (equal keys, equal loops)."""
    p, env = pt.params, pt.params.environment
    return (pt.robust, *(getattr(p, n) for n in _KEY_FIELDS),
            *(getattr(env, n) for n in _ENV_KEY_FIELDS))


def _sampled_radii(batch, dt: float, rows) -> np.ndarray:
    """Spectral radius of the loops ``rows`` of ``batch`` sampled at ``dt``, in one batched
    :func:`~hsea_analysis.linear.sample_with_reference` and eigenvalue call (each loop's
    number is the one of the loop alone)."""
    from ..linear import sample_with_reference

    M, _ = sample_with_reference(*(getattr(batch, a)[rows]
                                   for a in ("J_X", "J_w", "J_r", "L_X", "L_r")), dt)
    return np.max(np.abs(np.linalg.eigvals(M)), axis=1)


@dataclass(frozen=True)
class Point:
    """A parameter set and the law's reading of ``drc.k3s2``.

    ``robust = "corrected"`` is the analyses' law ``w_s2 = -|k3s2| z3``; ``"printed"`` reads
    the value literally, ``w_s2 = -k3s2 z3`` (the ``drc.k3s2`` readings are evaluated so:
    +250 is then the analyses' law, -250 the printed one).
    """

    params: Params
    robust: str = "corrected"


def batch_metrics(points, controller: str, scenario: str, continuous: bool = False
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Metrics and statuses of one run per point (sampled, or ``continuous`` control), through the batch kernel.

    Each point packs its own parameters (reference, disturbance, plant, estimates); the runs
    of equal ``(dt, n, substeps)`` go to one :func:`hsea_analysis.sim.kernel.batch` call. A run
    whose RK4 step is outside the stability region is failed (status -1), as in
    :func:`hsea_analysis.sim.simulate`.

    Returns
    -------
    M : ndarray, shape (len(points), N_METRICS)
    S : ndarray of int, shape (len(points),)
    """
    ctrl = _ctrl_id(controller)
    groups: dict = {}
    Ps, X0s = [], []
    for j, pt in enumerate(points):
        p = pt.params
        P, X0 = scenario_setup(p, scenario, drc_robust=pt.robust)
        Ps.append(P)
        X0s.append(X0)
        key = (p.run.dt, round(p.run.t_final / p.run.dt), p.run.substeps)
        groups.setdefault(key, []).append(j)
    m = len(points)
    M = np.full((m, _k.N_METRICS), np.nan)
    S = np.zeros(m, dtype=np.int64)
    for (dt, n, sub), js in groups.items():
        Pg = np.array([Ps[j] for j in js])
        Xg = np.array([X0s[j] for j in js])
        Mg = np.empty((len(js), _k.N_METRICS))
        Sg = np.zeros(len(js), dtype=np.int64)
        Fg = np.full((len(js), 1 + 5 + NC), np.nan)
        _k.batch(ctrl, Pg, Xg, dt, n, sub, bool(continuous), Mg, Sg, Fg)
        for i, j in enumerate(js):
            ok = rk4_stability(Pg[i], Xg[i], dt, sub, n * dt)["ok"]
            M[j], S[j] = Mg[i], (Sg[i] if ok else -1)
    return M, S


def _c1_sampled(points) -> list[bool]:
    return [c1_sampled_radius(pt.params, pt.robust, stop_above=1.0) < 1.0 for pt in points]


_PID = tuple((c, s) for c in ("C2", "C3", "C4") for s in ("rigid", "adaptive"))


def pid_runs(points) -> tuple[np.ndarray, np.ndarray]:
    """The ``pid-works`` runs of each point: whether all six work, and the worst error.

    Returns
    -------
    ok : ndarray of bool
        All six runs complete with mean ``|E|`` over the last second below
        ``WORKS_SS_FRACTION`` F_max (the criterion).
    worst : ndarray
        The largest of the six mean ``|E|`` over the last second, over F_max; ``inf`` when a
        run fails (the continuous quantity of the uncertainty study).
    """
    ok = np.ones(len(points), dtype=bool)
    worst = np.zeros(len(points))
    F_max = np.array([pt.params.reference.F_max for pt in points])
    for c, s in _PID:
        M, S = batch_metrics(points, c, s)
        e = M[:, _k.METRIC_NAMES.index("mean_abs_E_last_s")]
        ok &= (S == 0) & (e < WORKS_SS_FRACTION * F_max)
        worst = np.maximum(worst, np.where((S == 0) & np.isfinite(e), e / F_max, np.inf))
    return ok, worst


def _pid_works(points) -> list[bool]:
    return pid_runs(points)[0].tolist()


def estimate_errors(points, continuous: bool = False
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Status of the C1 adaptive run of each point and the relative errors of its final
    estimates, ``|K_e_hat - K_e| / K_e`` and ``|B_e_hat - B_e| / B_ref`` (``B_ref = |B_e|``,
    or ``|B_e_hat0|`` when ``B_e = 0``), the quantities of ``estimates-converge``."""
    M, S = batch_metrics(points, "C1", "adaptive", continuous)
    dK, dB = np.empty(len(points)), np.empty(len(points))
    for j, (pt, m) in enumerate(zip(points, M)):
        env, ad = pt.params.environment, pt.params.adaptation
        Kf, Bf = m[_k.METRIC_NAMES.index("K_e_hat_final")], m[_k.METRIC_NAMES.index(
            "B_e_hat_final")]
        B_ref = abs(env.B_e) if env.B_e != 0.0 else abs(ad.B_e_hat0)
        dK[j] = abs(Kf - env.K_e) / env.K_e
        dB[j] = abs(Bf - env.B_e) / B_ref if B_ref > 0 else (0.0 if Bf == env.B_e else math.inf)
    return S, dK, dB


def _estimates_converge(points, continuous: bool = False, with_B: bool = True) -> list[bool]:
    S, dK, dB = estimate_errors(points, continuous)
    return [bool(s == 0 and k < _TOL_EST and (b < _TOL_EST or not with_B))
            for s, k, b in zip(S, dK, dB)]


@dataclass(frozen=True)
class Criterion:
    """A claim's own criterion.

    Attributes
    ----------
    name : str
    claims : tuple of str
        The register's claims it decides (their deciding check is ``check``).
    check : str
        The check whose computation this is.
    text : str
        What holding means, for the report.
    reads : tuple of str
        The declared assumptions the computation reads.
    simulated : bool
        True for a batch simulation (bisection rounds are batched across assumptions).
    evaluate : callable
        ``evaluate(list of Point) -> list of bool``.
    decides : bool
        False for a criterion on a simplification (its envelope is shown with the claims,
        their verdict is not changed by it).
    """

    name: str
    claims: tuple
    check: str
    text: str
    reads: tuple
    simulated: bool
    evaluate: Callable
    decides: bool = True

    def holds(self, params: Params, robust: str = "corrected") -> bool:
        """The criterion at one parameter set."""
        return bool(self.evaluate([Point(params, robust)])[0])


CRITERIA = (
    Criterion("c1-sampled", ("s41-sample-time", "s412-beta-mismatch", "intro-robust"),
              "freq-c1-sampled-1khz",
              "the full-order C1 loop sampled at run.dt is stable (spectral radius < 1) at "
              "every operating point of the full-order study",
              ("plant.beta_e", "drc.k3s2", "reference.F_max", "plant.D_p", "plant.x_lim1"),
              False, _c1_sampled),
    Criterion("pid-works", ("eq37-pid-gains", "eq38-pid-gains"), "sim-pid-gains-displacement",
              "the six sampled PID runs (C2, C3, C4; rigid, adaptive) complete with mean |E| "
              f"over the last second < {100 * WORKS_SS_FRACTION:.0f} % F_max",
              ("plant.D_p", "plant.beta_e", "pid_position.sign", "pid_force.sign",
               "reference.F_max"), True, _pid_works),
    Criterion("estimates-converge", ("s43-estimates-follow", "fig8-converge", "remark2"), "sim-estimates-converge-sampled",
              f"the sampled C1 adaptive run ends with K_e_hat and B_e_hat within "
              f"{100 * _TOL_EST:.0f} % of the actual values",
              ("reference.F_max", "adaptation.K_e_hat0", "adaptation.B_e_hat0",
               "adaptation.gain_K", "plant.beta_e", "plant.D_p", "environment.x_e",
               "reference.t_start", "reference.t_rise", "run.t_final"), True,
              _estimates_converge),
    Criterion("K_e_hat-converges-continuous", ("s43-estimates-follow",),
              "sim-estimates-converge-continuous",
              f"K_e_hat ends within {100 * _TOL_EST:.0f} % of K_e in the C1 adaptive run with "
              "continuous control (a simplification, supporting evidence: it does not change "
              "the claim's verdict)",
              ("reference.F_max", "adaptation.K_e_hat0", "adaptation.B_e_hat0",
               "adaptation.gain_K", "plant.beta_e", "plant.D_p", "environment.x_e",
               "reference.t_start", "reference.t_rise", "run.t_final"), True,
              lambda pts: _estimates_converge(pts, True, False), decides=False),
)
"""The criteria evaluated across the envelopes, with the claims each decides."""
