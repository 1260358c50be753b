"""Envelope criteria that recompute a deciding check at a point: its own function, its verdict.

Each criterion here runs, at one parameter set, the computation behind a claim's deciding
check and reads that check's verdict off the check function itself (no physics of its own):

* simulation comparisons and performance (section 4): the report's sampled runs
  (:func:`hsea_analysis.sim.simulate`, as :func:`hsea_analysis.sim.analysis.analyse` makes
  them) go to :func:`hsea_analysis.sim.claims._c1_beats_c2` (rigid and adaptive apart),
  ``_c1_best``, ``_c4_worst``, ``_variable``
  and :func:`~hsea_analysis.sim.claims.drc_works`, judged on ``reading.force_error`` of
  the point (so the force-error reading is an assumption like any other);
* the ideal loop's stiffness margins (Remark 3): :func:`~hsea_analysis.frequency.sweeps.
  ideal_margin_rows` (the margin columns of ``ideal_sweep``) into ``_margins_hold``, the
  verdict function of ``_check_margins``;
* the port passivity of the full-order loops (title, Remark 3):
  :func:`~hsea_analysis.frequency.full_order.port_passivity` into ``_check_fo_passivity``;
* Proposition 1's inner loop (``freq-prop1-inner-loop``): the C1 loop is stable sampled at
  ``run.dt`` (:func:`~.criteria.c1_sampled_radius`) and continuous at every point of the
  full-order study.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from types import SimpleNamespace

import numpy as np

from ..frequency.claims import _check_fo_passivity, _margins_hold
from ..frequency.full_order import port_passivity
from ..frequency.sweeps import ideal_margin_rows
from ..sim import simulate
from ..sim.claims import _c1_beats_c2, _c1_best, _c4_worst, _variable, drc_works
from ..sim.claims_figs import _faster_softer, _peaking, _xp_checks
from .criteria import Criterion, c1_sampled_radius, c1_study_loops

__all__ = ["CHECK_CRITERIA", "c1_continuous_stable", "sampled_runs", "shared_runs"]

_SHARED: dict | None = None  # the memo of an open shared_runs() block, else None


@contextmanager
def shared_runs():
    """Within this block the check criteria compute each sampled run and each port passivity
    once per parameter set, and share it: they run the same scenarios at the same envelope
    points (518 distinct runs of 1613 on the paper's set).  A completed run's logs are about
    1.4 MB, so the memo lives only as long as the block (an envelopes analysis); outside one,
    nothing is kept.  Nested blocks share the outer one's memo."""
    global _SHARED
    if _SHARED is not None:
        yield
        return
    _SHARED = {}
    try:
        yield
    finally:
        _SHARED = None


def _shared(key: tuple, compute):
    if _SHARED is None:
        return compute()
    if key not in _SHARED:
        _SHARED[key] = compute()
    return _SHARED[key]

#: the assumptions a section-4 run reads (simulation of the rigid and adaptive cases)
_SIM_READS = ("plant.D_p", "plant.beta_e", "plant.x_lim1", "plant.x_lim2", "environment.x_e",
              "reference.F_max", "reference.t_start", "reference.t_rise",
              "pid_position.sign", "pid_force.sign", "reading.force_error")
_RIGID = ("environment.K_e_rigid", "environment.B_e_rigid")
_CHANGE = ("environment.t_switch", "reading.stiffness_change")
_RIGID4 = tuple(("rigid", c) for c in ("C1", "C2", "C3", "C4"))
_ADAPT = ("adaptation.gain_K", "adaptation.K_e_hat0", "adaptation.B_e_hat0", "run.t_final")


def sampled_runs(pt, pairs) -> SimpleNamespace:
    """The report's sampled runs ``(scenario, controller)`` at a point, as the check functions
    of :mod:`hsea_analysis.sim.claims` read them (``an.runs[("sampled", s, c)]``)."""
    p = pt.params
    runs = {("sampled", s, c): _sampled_run(p, c, s, pt.robust) for s, c in pairs}
    return SimpleNamespace(params=p, runs=runs, D_p_alt=math.nan)


def _sampled_run(params, controller: str, scenario: str, robust: str):
    """One sampled run (shared within :func:`shared_runs`)."""
    return _shared(("run", params, controller, scenario, robust),
                   lambda: simulate(params, controller, scenario, on_failure="flag",
                                    drc_robust=robust))


def _sim_check(fn, pairs, *args):
    def evaluate(points):
        return [fn(sampled_runs(pt, pairs), "sampled", *args, d=pt.params.reading.force_error
                   ).verdict == "confirmed" for pt in points]
    return evaluate


def _xp_check(which: int, pairs):
    """The ``which``-th check of :func:`~hsea_analysis.sim.claims_figs._xp_checks` (0: the
    turning points, 1: C2's x_p against C1's) at each point."""
    def evaluate(points):
        return [_xp_checks(sampled_runs(pt, pairs), "sampled")[which].verdict == "confirmed"
                for pt in points]
    return evaluate


def _drc(points):
    out = []
    for pt in points:
        an = sampled_runs(pt, (("rigid", "C1"),))
        out.append(drc_works(an.runs[("sampled", "rigid", "C1")],
                             pt.params.reference.F_max, pt.params.reading.force_error))
    return out


def _margins(points):
    # the verdict function of _check_margins, without the check's symbolic text (a sympy
    # derivation of about 3 s that only its Check needs); every point's default sweep in one
    # batch (ideal_margin_rows: the margin columns of ideal_sweep's rows)
    return [_margins_hold(rows)
            for rows in ideal_margin_rows((pt.params, None, None) for pt in points)]


def _passivity(ctrl):
    def evaluate(points):
        out = []
        for pt in points:
            res, point = _port_passivity(pt.params, ctrl)
            s = SimpleNamespace(passivity=() if res is None else (res,), passivity_point=point)
            out.append(_check_fo_passivity(s, ctrl).verdict == "confirmed")
        return out
    return evaluate


def _port_passivity(params, ctrl: str):
    """:func:`~hsea_analysis.frequency.full_order.port_passivity` (shared within
    :func:`shared_runs`: the C1 and C2 criteria share envelope points)."""
    return _shared(("passivity", params, ctrl), lambda: port_passivity(params, ctrl))


def c1_continuous_stable(params, robust: str = "corrected") -> bool:
    """Every linearisable point of the full-order study has a stable continuous C1 loop
    (``robust`` as in :class:`~.criteria.Point`)."""
    return all(np.linalg.eigvals(fo.A).real.max() < 0.0 for fo in c1_study_loops(params, robust))


def _prop1_inner(points):
    # the check's verdict is (continuous stable) and (sampled stable); the sampled radius is
    # the cheaper of the two and decides alone when it fails
    return [c1_sampled_radius(pt.params, pt.robust, stop_above=1.0) < 1.0
            and c1_continuous_stable(pt.params, pt.robust) for pt in points]


CHECK_CRITERIA = (
    *(Criterion(f"c1-beats-c2-{scen}", claims, f"sim-c1-beats-c2-sampled-{scen}",
                f"the check sim-c1-beats-c2-sampled-{scen} at the point: C1 and C2 both "
                f"complete on the {scen} run and C1 is clearly better (its criterion), on the "
                "force error of reading.force_error",
                _SIM_READS + extra, True,
                _sim_check(_c1_beats_c2, ((scen, "C1"), (scen, "C2")), (scen,)))
      for scen, claims, extra in (
          ("rigid", ("s42-c1-beats-c2-rigid",), _RIGID),
          ("adaptive", ("s43-adaptive-effective", "s43-c1-beats-c2-soft"), _ADAPT))),
    Criterion("c1-best-rigid", ("fig4-c1-best-rigid",), "sim-c1-best-sampled-rigid",
              "the check sim-c1-best-sampled-rigid at the point: C1-C4 complete on the rigid "
              "run and C1 is clearly better than each of C2, C3 and C4",
              _SIM_READS + _RIGID, True, _sim_check(_c1_best, _RIGID4)),
    Criterion("c4-worst", ("s42-c4-worse", "fig5-c4-largest"), "sim-c4-worst-sampled",
              "the check sim-c4-worst-sampled at the point: C1-C3 complete on the rigid run and "
              "C4 has the clearly largest RMS force error (or fails alone)",
              _SIM_READS + _RIGID, True,
              _sim_check(_c4_worst, _RIGID4)),
    Criterion("drc-works", ("eq36-drc-gains", "fig5-c1-fast-convergence", "s42-precise"),
              "sim-drc-gains-sampled",
              "the sampled C1 rigid run completes with mean |force error| over the last second "
              "below the works fraction of F_max (the criterion of sim-drc-gains-sampled)",
              _SIM_READS + _RIGID + ("drc.k3s2",), True, _drc),
    Criterion("variable-stiffness", ("s43-variable-valid", "fig10-estimation-verified"),
              "sim-variable-stiffness-sampled",
              "the check sim-variable-stiffness-sampled at the point: the sampled C1 run with "
              "the stiffness change completes, K_e_hat ends within 5 % of K_e_final and the "
              "mean |force error| over the last second is below 1 % F_max",
              _SIM_READS + _ADAPT + _CHANGE, True,
              _sim_check(_variable, tuple(("variable", c) for c in ("C1", "C2", "C3", "C4")))),
    Criterion("peaking", ("s43-peaking",), "sim-peaking-sampled",
              "the check sim-peaking-sampled at the point: the sampled C1 error peaks at the "
              "stiffness change and C1's peak is clearly below C4's",
              _SIM_READS + _ADAPT + _CHANGE, True,
              _sim_check(_peaking, (("variable", "C1"), ("variable", "C4")))),
    Criterion("c1-faster-softer", ("fig9-c1-faster-softer",), "sim-c1-faster-softer-sampled",
              "the check sim-c1-faster-softer-sampled at the point: after the stiffness change "
              "C1 settles faster and peaks lower per unit change than C2, sampled",
              _SIM_READS + _ADAPT + _CHANGE, True,
              _sim_check(_faster_softer, (("variable", "C1"), ("variable", "C2")))),
    Criterion("xp-turning-points", ("fig6-xp-turning-point",), "sim-xp-turning-points-sampled",
              "the check sim-xp-turning-points-sampled at the point: C1's |x_p| on the sampled "
              "rigid run is confined to windows around F_r's turning points",
              _SIM_READS + _RIGID, True, _xp_check(0, (("rigid", "C1"), ("rigid", "C2")))),
    Criterion("xp-c2-drastic", ("s42-xp-c2-drastic",), "sim-xp-c2-drastic-sampled",
              "the check sim-xp-c2-drastic-sampled at the point: C2's x_p is large and not "
              "confined to the turning points, C1's is",
              _SIM_READS + _RIGID, True, _xp_check(1, (("rigid", "C1"), ("rigid", "C2")))),
    Criterion("stiffness-margins", ("remark3",), "freq-robust-stiffness-margins",
              "the check freq-robust-stiffness-margins at the point: the ideal loop keeps the "
              "phase and gain margin limits at every point of the K_e x B_e sweep",
              ("plant.beta_e", "drc.k3s2", "reference.F_max", "plant.K_s"), False, _margins),
    Criterion("port-passivity-c1", ("remark3", "intro-impedance-safe"),
              "freq-port-passivity-c1",
              "the check freq-port-passivity-c1 at the point: the linearised continuous C1 "
              "loop's port admittance is positive real",
              ("plant.beta_e", "drc.k3s2", "reference.F_max", "plant.D_p", "plant.x_lim1"),
              False, _passivity("C1")),
    Criterion("port-passivity-c2", ("intro-impedance-safe",), "freq-port-passivity-c2",
              "the check freq-port-passivity-c2 at the point: the linearised continuous C2 "
              "loop's port admittance is positive real",
              ("plant.D_p", "plant.beta_e", "pid_position.sign", "reference.F_max",
               "plant.x_lim1"), False, _passivity("C2")),
    Criterion("prop1-inner-loop", ("prop1-almost-perfect", "s42-position-error-reason",
                                   "remark2"), "freq-prop1-inner-loop",
              "the check freq-prop1-inner-loop at the point: the full-order C1 loop is stable "
              "continuous and sampled at run.dt at every point of the full-order study",
              ("plant.beta_e", "drc.k3s2", "reference.F_max", "plant.D_p", "plant.x_lim1"),
              False, _prop1_inner),
)
"""The criteria of this module (with :data:`~.criteria.CRITERIA`, every envelope criterion)."""
