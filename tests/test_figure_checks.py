"""The figure-level simulation checks (sim.claims_figs) and the reading checks of the ledger
(ledger.readings): synthetic runs with hand-set traces, closed forms, and the real analysis."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from hsea_analysis.ledger import run_checks
from hsea_analysis.ledger.readings import SIMILAR_FACTOR
from hsea_analysis.params import paper_params
from hsea_analysis.sim import claims_figs as cf

P0 = paper_params()


def _run(ctrl, t, xp=None, E=None, failed=False):
    t = np.asarray(t, float)
    return SimpleNamespace(controller=ctrl, t=t, x_p=np.zeros_like(t) if xp is None else xp,
                           E=np.zeros_like(t) if E is None else E,
                           E_contact=np.zeros_like(t) if E is None else E, failed=failed,
                           message=f"{ctrl}/x: piston end-stop at t = 1 s; state: ...")


def _an(runs, p=P0):
    return SimpleNamespace(params=p, runs=runs, D_p_alt=math.nan)


def test_xp_checks_follow_hand_set_traces():
    """C1's x_p a bump at the ramp's start only: confined; C2's x_p 3x larger everywhere."""
    ref = P0.reference
    t = np.linspace(0, 10, 10001)
    bump = np.exp(-((t - ref.t_start) / 0.1) ** 2)  # < 2e-11 outside +-0.5 s
    flat = 3.0 * np.ones_like(t)
    runs = {("sampled", "rigid", "C1"): _run("C1", t, xp=bump),
            ("sampled", "rigid", "C2"): _run("C2", t, xp=flat)}
    fig6, c2 = cf._xp_checks(_an(runs), "sampled")
    assert fig6.verdict == "confirmed" and c2.verdict == "confirmed"
    # C1's x_p also at t = 7 s (far from the turning points 0.5 s, 2.5 s): not confined
    runs[("sampled", "rigid", "C1")] = _run("C1", t, xp=bump + 0.5 * (np.abs(t - 7) < 0.01))
    fig6, c2 = cf._xp_checks(_an(runs), "sampled")
    assert fig6.verdict == "not-reproduced" and c2.verdict == "not-reproduced"
    # a failed C1 run: nothing to read
    runs[("sampled", "rigid", "C1")] = _run("C1", t, failed=True)
    fig6, c2 = cf._xp_checks(_an(runs), "sampled")
    assert fig6.verdict == c2.verdict == "not-reproduced" and "fails" in fig6.consequence


@pytest.mark.parametrize("after, c4, expect", [(5.0, 10.0, "confirmed"),
                                               (2.0, 10.0, "not-reproduced"),
                                               (5.0, 5.2, "not-reproduced")])
def test_peaking_follows_hand_set_errors(after, c4, expect):
    """Peak after the change vs before (factor PEAK_FACTOR) and C1 vs C4 (10 % margin)."""
    ts = P0.environment.t_switch
    t = np.linspace(0, 10, 10001)
    e1 = np.where((t >= ts) & (t < ts + 0.1), after, 1.0)
    e4 = np.where((t >= ts) & (t < ts + 0.1), c4, 1.0)
    runs = {("sampled", "variable", "C1"): _run("C1", t, E=e1),
            ("sampled", "variable", "C4"): _run("C4", t, E=e4)}
    assert cf._peaking(_an(runs), "sampled").verdict == expect
    assert (after >= cf.PEAK_FACTOR * 1.0 and c4 * 0.9 >= after) is (expect == "confirmed")


def test_faster_softer_follows_hand_set_errors():
    """C1 back in the 1 % band 0.5 s after the change with a 2 N peak; C2 after 2 s, 4 N."""
    ts, band = P0.environment.t_switch, 0.01 * P0.reference.F_max
    t = np.linspace(0, 10, 10001)
    e1 = np.where((t >= ts) & (t < ts + 0.5), 2.0, 0.5 * band)
    e2 = np.where((t >= ts) & (t < ts + 2.0), 4.0, 0.5 * band)
    runs = {("sampled", "variable", "C1"): _run("C1", t, E=e1),
            ("sampled", "variable", "C2"): _run("C2", t, E=e2)}
    assert cf._faster_softer(_an(runs), "sampled").verdict == "confirmed"
    runs[("sampled", "variable", "C1")] = _run("C1", t, E=e2 * 0.95)  # within the margin
    assert cf._faster_softer(_an(runs), "sampled").verdict == "not-reproduced"


@pytest.fixture(scope="module")
def analysis():
    from hsea_analysis.sim.analysis import analyse

    return analyse(P0)


def test_figure_checks_on_the_paper_set(analysis):
    """At 1 kHz every C1 run of the paper set diverges (the runs themselves say so), so the
    sampled figure checks are not reproduced; the best-gains check is not confirmed when the
    printed gains fail; the readings' checks run both readings."""
    cs = {c.id: c for c in cf.figure_checks(analysis)}
    assert analysis.runs[("sampled", "rigid", "C1")].failed
    for k in ("sim-xp-turning-points-sampled", "sim-xp-c2-drastic-sampled",
              "sim-peaking-sampled", "sim-c1-faster-softer-sampled", "sim-best-gains-sampled"):
        assert cs[k].verdict == "not-reproduced", k
    assert "printed gains" in cs["sim-best-gains-sampled"].consequence
    g = cs["sim-gamma-reading"]
    assert len(g.extra["sampled_converges"]) == 2
    assert (g.verdict == "confirmed") is any(g.extra["sampled_converges"].values())
    s = cs["sim-stiffness-change-reading"]
    assert set(s.extra["sampled_shows_peaking"]) == {"step", "ramp"}
    assert "ramp, sampled" in s.evidence and "step, continuous" in s.evidence
    # continuous control: the peaking verdict re-read from the runs' traces by hand
    r1 = analysis.runs[("continuous", "variable", "C1")]
    r4 = analysis.runs[("continuous", "variable", "C4")]
    ts = P0.environment.t_switch
    after = (r1.t >= ts) & (r1.t < ts + 1.0)
    before = (r1.t < ts) & (r1.t >= ts - 1.0)
    pa, pb = np.abs(r1.E[after]).max(), np.abs(r1.E[before]).max()
    pa4 = np.abs(r4.E[(r4.t >= ts) & (r4.t < ts + 1.0)]).max()
    expect = pa >= cf.PEAK_FACTOR * pb and pa <= 0.9 * pa4
    assert (cs["sim-peaking-continuous"].verdict == "confirmed") is bool(expect)


def test_reading_checks_of_the_ledger_against_closed_forms():
    cs = {c.id: c for c in run_checks(P0, ids=["ks-unit-reading", "s42-kes-limit",
                                               "fig3-linear-ramp"])}
    # K_s in N/mm: 1e7 N/m against K_e = 1e4 N/m is a ratio 1e-3, outside a factor 10
    K_e = P0.environment.K_e
    assert (1 / SIMILAR_FACTOR <= K_e / 1e7 <= SIMILAR_FACTOR) is False
    assert cs["ks-unit-reading"].verdict == "erratum"
    assert "K_e/K_s = 0.001" in cs["ks-unit-reading"].evidence
    # K_es/K_s = K_e/(K_e + K_s) at K_e_rigid
    Kr, Ks = P0.environment.K_e_rigid, P0.plant.K_s
    assert cs["s42-kes-limit"].verdict == "confirmed"
    assert f"{Kr / (Kr + Ks):.4g}" in cs["s42-kes-limit"].evidence
    assert cs["fig3-linear-ramp"].verdict == "erratum"
    assert not any(c.error for c in cs.values())
