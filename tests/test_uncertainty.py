"""The uncertainty study (issue 15): declarations, design, reduction, executors, resume, CLI."""

from __future__ import annotations

import json
import math
import os
import signal

import numpy as np
import pytest
from scipy.optimize import brentq

from hsea_analysis.cli import main
from hsea_analysis.envelopes import CRITERIA, Point
from hsea_analysis.ledger.register import load_register
from hsea_analysis.params import ParameterError, load_params, paper_params, parse_params
from hsea_analysis.uncertainty import (
    STUDY_CLAIMS,
    ChunkStore,
    Spec,
    design_rows,
    evaluate_chunk,
    row_params,
    run_study,
    sobol_indices,
    wilson,
)
from hsea_analysis.uncertainty.claims import judge_rows, study_claims

Z = 1.959963984540054

#: C1 with the 1 kHz-stable k2 of the benchmarks, short runs: estimates that move with the
#: initial values, so that every row's quantity differs (an identity test that can fail)
MOVING = """
base = "paper"
[drc]
k2 = 5000
[run]
t_final = "3 s"
substeps = 2
[uncertainty]
adaptation.K_e_hat0 = { from = "envelope" }
adaptation.B_e_hat0 = { from = "envelope" }
"""

#: exact initial estimates: the estimator starts at the actual values and stays there (the run
#: completes at k2 = 5000), whatever the disturbance amplitudes: the claim holds everywhere
EXACT = """
base = "paper"
[drc]
k2 = 5000
[adaptation]
K_e_hat0 = "1e4 N/m"
B_e_hat0 = "200 N*s/m"
[uncertainty]
disturbance.a = { distribution = "relative", plusminus = "50 %", reason = "test" }
disturbance.b = { distribution = "relative", plusminus = "50 %", reason = "test" }
"""


def _spec(text: str, claims=("estimates-converge",), seed: int = 11) -> Spec:
    p = parse_params(text)
    return Spec(p, p.uncertainties(), seed, tuple(claims))


def _js(res) -> str:
    return json.dumps({**res.summary(), "executor": "x", "scatter": res.scatter})


# --- declarations -----------------------------------------------------------------------

def test_paper_default_set_reuses_the_envelopes():
    p = paper_params()
    u = {x.key: x for x in p.uncertainties()}
    env = {a.key: a for a in p.assumptions()}
    for key in ("plant.beta_e", "plant.D_p", "adaptation.K_e_hat0", "adaptation.B_e_hat0"):
        assert u[key].distribution == "envelope"
        assert (u[key].lo, u[key].hi) == env[key].range
        assert u[key].law == ("loguniform" if env[key].scale == "log" else "uniform")
    assert (u["environment.K_e"].lo, u["environment.K_e"].hi) == (1e4, 1e6)
    assert u["disturbance.b"].lo == pytest.approx(500.0, rel=1e-15)
    # the ppf maps the unit interval onto the support, monotonically
    for x in u.values():
        v = x.ppf(np.array([0.0, 0.25, 0.5, 0.75, 0.999999]))
        assert np.all(np.diff(v) > 0) and x.lo <= v[0] and v[-1] <= x.hi
    # the truncated normal's median is its mean (symmetric bounds)
    L = u["plant.L_p"]
    assert float(L.ppf(0.5)) == pytest.approx(L.mean, rel=1e-12)


def test_a_file_section_replaces_the_base_set_and_set_defers_problems():
    assert [u.key for u in parse_params(MOVING).uncertainties()] == [
        "adaptation.K_e_hat0", "adaptation.B_e_hat0"]
    # --set of a key whose envelope the paper's set reads: loads, the study is refused
    p = load_params(None, overrides={"plant.D_p": "4 cm^3/rev"})
    with pytest.raises(ParameterError, match="uncertainty.plant.D_p"):
        p.uncertainties()
    # ... and so of a value moved out of a distribution's own range (K_e: 10 to 1000 N/mm)
    p = load_params(None, overrides={"environment.K_e": "2000 N/mm"})
    with pytest.raises(ParameterError, match=r"'uncertainty.environment.K_e': the range "
                       r"\[10000, 1e\+06\] N/m does not include environment.K_e's value 2e\+06"
                       ) as err:
        p.uncertainties()
    assert "(environment.K_e was changed by --set: choose a value" in str(err.value)
    assert "inherited" not in str(err.value)  # the paper's own entry, not a base's
    assert load_params(None, overrides={"environment.K_e": "100 N/mm"}).uncertainties()


BAD = [
    ("plant.bogus = { from = \"envelope\" }", "uncertainty.plant.bogus"),
    ("nosection.K_e = { from = \"envelope\" }", "uncertainty.nosection"),
    ("environment.K_e = { distribution = \"uniform\", range = [\"1 m\", \"2 m\"], "
     "reason = \"r\" }", "uncertainty.environment.K_e.range[0]"),
    ("environment.K_e = { distribution = \"uniform\", range = [\"2 N/mm\", \"2 N/mm\"], "
     "reason = \"r\" }", "uncertainty.environment.K_e.range"),
    ("environment.K_e = { distribution = \"gamma\", range = [1, 2], reason = \"r\" }",
     "uncertainty.environment.K_e.distribution"),
    ("environment.K_e = { from = \"envelope\" }", "uncertainty.environment.K_e.from"),
    ("plant.D_p = { distribution = \"uniform\", range = [\"1 cm^3/rev\", \"2 cm^3/rev\"], "
     "reason = \"r\" }", "uncertainty.plant.D_p"),
    ("environment.K_e = { distribution = \"loguniform\", range = [\"1 N/mm\", \"2 N/mm\"] }",
     "uncertainty.environment.K_e"),
    ("environment.B_e = { distribution = \"normal\", sd = \"-5 N*s/m\", range = [100, 300], "
     "reason = \"r\" }", "uncertainty.environment.B_e.sd"),
    ("environment.B_e = { distribution = \"relative\", plusminus = \"150 %\", reason = \"r\" }",
     "uncertainty.environment.B_e.plusminus"),
    ("environment.B_e = { distribution = \"uniform\", range = [100, 300], reason = \"r\", "
     "spread = 2 }", "uncertainty.environment.B_e.spread"),
    # a range that leaves out the file's value (environment.B_e = 200 N*s/m), as an
    # envelope's range may not (fuzz, round 7)
    ("environment.B_e = { distribution = \"uniform\", range = [300, 400], reason = \"r\" }",
     "'uncertainty.environment.B_e': the range [300, 400] N*s/m does not include "
     "environment.B_e's value 200 N*s/m"),
    ("environment.B_e = { distribution = \"normal\", mean = 150, sd = 10, "
     "range = [100, 180], reason = \"r\" }", "does not include environment.B_e's value 200"),
]


def test_a_value_at_a_range_end_written_in_another_unit_is_inside():
    """0.3 cm^3/rev and 3e-7 m^3/rev are the same displacement, one last digit apart in SI:
    a value at the end of its range is inside it (envelopes and the study's ranges share
    ``in_range``); a value 1e-9 beyond the end is not."""
    from hsea_analysis.params.envelope import in_range
    from hsea_analysis.params.quantity import to_si

    v, end = to_si("0.3 cm^3/rev", "m^3/rad", "v"), to_si("3e-7 m^3/rev", "m^3/rad", "end")
    assert v != end and v == pytest.approx(end, rel=1e-15)  # the premise: an ulp apart
    assert in_range(v, 0.5 * end, end) and in_range(end, 0.5 * end, v)
    assert not in_range(end * (1 + 1e-9), 0.5 * end, end)
    assert not in_range(0.5 * end * (1 - 1e-9), 0.5 * end, end)
    p = parse_params('base = "paper"\n[plant]\nD_p = { value = "0.3 cm^3/rev", assumed = "t", '
                     'range = ["0.2 cm^3/rev", "3e-7 m^3/rev"], range_reason = "the value at '
                     'the upper end, in another unit" }\n')
    assert p.plant.D_p == v


@pytest.mark.parametrize("line, key", BAD)
def test_bad_uncertainty_entry_exits_2_naming_file_and_key(tmp_path, capsys, line, key):
    f = tmp_path / "bad.toml"
    f.write_text(f"base = \"paper\"\n[uncertainty]\n{line}\n")
    code = main(["uncertainty", "--params", str(f), "--samples", "4", "--out",
                 str(tmp_path / "out"), "--no-cache", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert str(f) in err and key in err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("opts, word", [(["--samples", "1"], "--samples"),
                                         (["--seed", "-3"], "--seed"),
                                         (["--dask", "nohost"], "--dask"),
                                         (["--claims", "c1,bogus"], "--claims"),
                                         (["--chunk", "0"], "--chunk"),
                                         # round 7 (fuzz): a MemoryError traceback, exit 1
                                         (["--samples", "1000000000000"],
                                          "--samples must be a whole number from 2 to 1048576; "
                                          "got 1000000000000")])
def test_bad_options_exit_2_naming_the_option(tmp_path, capsys, opts, word):
    code = main(["uncertainty", "--out", str(tmp_path / "o"), "--no-cache", *opts])
    err = capsys.readouterr().err
    assert code == 2 and word in err and "Traceback" not in err


# --- design and reduction ---------------------------------------------------------------

def test_design_is_salibs_and_independent_of_chunking():
    from SALib.sample import sobol as salib_sobol

    D, seed = 3, 5
    problem = {"num_vars": D, "names": ["a", "b", "c"], "bounds": [[0.0, 1.0]] * D}
    ref = salib_sobol.sample(problem, 16, calc_second_order=False, scramble=True, seed=seed)
    mine = design_rows(D, seed, 0, 16)
    assert np.array_equal(mine, ref)
    parts = np.vstack([design_rows(D, seed, a, b) for a, b in ((0, 3), (3, 10), (10, 16))])
    assert np.array_equal(parts, ref)


def test_sobol_indices_of_ishigami_match_the_closed_form():
    a, b, D, N = 7.0, 0.1, 3, 1 << 13
    X = -math.pi + 2 * math.pi * design_rows(D, 3, 0, N)
    Y = np.sin(X[:, 0]) + a * np.sin(X[:, 1]) ** 2 + b * X[:, 2] ** 4 * np.sin(X[:, 0])
    V1 = 0.5 * (1 + b * math.pi ** 4 / 5) ** 2
    V2 = a ** 2 / 8
    V13 = b ** 2 * math.pi ** 8 * (1 / 18 - 1 / 50)
    V = V1 + V2 + V13
    S1 = [V1 / V, V2 / V, 0.0]
    ST = [(V1 + V13) / V, V2 / V, V13 / V]
    got = sobol_indices(Y, ["x1", "x2", "x3"], seed=1)
    for j in range(3):
        assert got[j]["S1"] == pytest.approx(S1[j], abs=0.03)
        assert got[j]["ST"] == pytest.approx(ST[j], abs=0.03)
    # a constant quantity has no index
    const = sobol_indices(np.ones(5 * 8), ["x1", "x2", "x3"], seed=1)
    assert all(s["S1"] is None and s["ST"] is None for s in const)


def test_wilson_interval_against_its_defining_score_equation():
    n = 40
    assert wilson(n, n) == [pytest.approx(n / (n + Z * Z), rel=1e-12), 1.0]
    assert wilson(0, n) == [0.0, pytest.approx(Z * Z / (n + Z * Z), rel=1e-12)]
    k = 13
    ph = k / n

    def score(p):
        return abs(ph - p) / math.sqrt(p * (1 - p) / n) - Z

    lo, hi = brentq(score, 1e-9, ph), brentq(score, ph, 1 - 1e-9)
    assert wilson(k, n) == [pytest.approx(lo, rel=1e-10), pytest.approx(hi, rel=1e-10)]


# --- the study ----------------------------------------------------------------------------

def test_claims_are_the_registers_and_agree_with_the_criteria():
    ids = {c.id for c in load_register().claims}
    for c in STUDY_CLAIMS:
        assert set(c.claims) <= ids
    spec = _spec(MOVING, ("pid-works", "estimates-converge"))
    plist, _ = row_params(spec.params, spec.uncertain, design_rows(2, 11, 0, 2))
    holds, q = judge_rows(study_claims(spec.claims), plist)
    for c, name in enumerate(spec.claims):
        crit = next(x for x in CRITERIA if x.name == name)
        assert holds[:, c].tolist() == crit.evaluate([Point(p) for p in plist])
    assert np.ptp(q[:, 1]) > 0  # the estimate error moves with the initial values


def test_probability_one_where_the_claim_holds_everywhere_zero_where_it_fails():
    n = 16
    res = run_study(_spec(EXACT), n, chunk=8)
    # one entry per claim the criterion decides, each with the criterion's numbers
    c, *same = res.summary()["claims"]
    assert [d["id"] for d in [c, *same]] == list(STUDY_CLAIMS[2].claims)
    assert all({**d, "id": c["id"]} == c for d in same)
    assert (c["p_holds"], c["holds"], c["judged"]) == (1.0, n, n)
    assert c["ci95"] == [pytest.approx(n / (n + Z * Z), rel=1e-12), 1.0]
    assert all(s["ST"] is None for s in c["sensitivity"])  # error 0 at every row
    # the paper's k2 at 1 kHz: the sampled C1 adaptive run diverges at every corner of the range
    text = EXACT.replace("[drc]\nk2 = 5000\n", "")
    q = parse_params(text)
    for da in (50.0, 150.0):
        for db in (500.0, 1500.0):
            assert not CRITERIA[2].holds(q.replace(**{"disturbance.a": da, "disturbance.b": db}))
    res0 = run_study(_spec(text), n, chunk=8)
    c0 = res0.summary()["claims"][0]
    assert (c0["p_holds"], c0["holds"]) == (0.0, 0)
    assert c0["ci95"] == [0.0, pytest.approx(Z * Z / (n + Z * Z), rel=1e-12)]


def test_result_does_not_depend_on_chunking():
    spec = _spec(MOVING)
    a = run_study(spec, 24, chunk=24)
    assert _js(a) == _js(run_study(spec, 24, chunk=5)) == _js(run_study(spec, 24, chunk=7))
    c = a.summary()["claims"][0]
    assert c["quantity_range"][0] < c["quantity_range"][1]
    assert all(s["ST"] is not None for s in c["sensitivity"])


class _Stop(Exception):
    pass


def test_interrupted_study_resumes_from_the_signed_cache(tmp_path):
    from hsea_analysis.report.cache import Cache

    spec = _spec(MOVING)
    ref = run_study(spec, 20, chunk=4)
    cache = Cache(tmp_path / "cache", key=b"k" * 32)
    seen = []

    def stop_after_two(done, n):
        seen.append(done)
        if done >= 8:
            raise _Stop

    with pytest.raises(_Stop):
        run_study(spec, 20, chunk=4, store=ChunkStore(cache, spec, "code"),
                  progress=stop_after_two)
    again = run_study(spec, 20, chunk=4, store=ChunkStore(Cache(tmp_path / "cache",
                                                                key=b"k" * 32), spec, "code"))
    assert again.resumed == 8
    assert _js(again) == _js(ref)


# --- executors -----------------------------------------------------------------------------

def test_local_cluster_gives_the_local_pools_result_over_several_chunks_and_workers():
    """80 samples in 8 chunks on 2 workers (the equality, not the size, is the point)."""
    spec = _spec(MOVING)
    pool = run_study(spec, 80, chunk=10, executor="local", workers=2)
    dask = run_study(spec, 80, chunk=10, executor="dask", dask="local", workers=2)
    assert _js(pool) == _js(dask)
    assert pool.summary()["executor"] == "local" and dask.summary()["executor"] == "dask"
    c = pool.summary()["claims"][0]
    assert c["judged"] == 80 and c["quantity_range"][0] < c["quantity_range"][1]


def test_a_worker_killed_mid_study_still_gives_the_complete_identical_result():
    from distributed import Client, LocalCluster

    spec = _spec(MOVING)
    ref = run_study(spec, 32, chunk=4)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, \
            Client(cluster.scheduler_address, set_as_default=False) as client:
        pids = client.run(os.getpid)
        killed = []

        def kill_one(done, n):
            if 0 < done < n and not killed:
                victim = sorted(pids.values())[0]
                os.kill(victim, signal.SIGKILL)
                killed.append(victim)

        res = run_study(spec, 32, chunk=4, executor="dask", dask=cluster.scheduler_address,
                        progress=kill_one)
        assert killed
        assert set(client.run(os.getpid).values()) != set(pids.values())  # a new worker
    assert _js(res) == _js(ref)
    assert res.summary()["claims"][0]["judged"] == 32


def test_a_worker_judges_its_chunk_without_loading_sympy():
    """A study's worker process (pool or Dask) imports the study and evaluates its criteria,
    all numeric: sympy (the derived formulas of the checks' text, ~0.4 s per process) is not
    loaded.  In a fresh interpreter, a serial study of two samples."""
    import subprocess
    import sys

    from _child import child_env

    code = ("import sys\n"
            "from hsea_analysis.params import parse_params\n"
            "from hsea_analysis.uncertainty import Spec, run_study\n"
            f"p = parse_params({MOVING!r})\n"
            "r = run_study(Spec(p, p.uncertainties(), 11, ('estimates-converge',)), 2, chunk=2)\n"
            "assert r.summary()['claims'][0]['judged'] == 2\n"
            "print('sympy' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], env=child_env(), capture_output=True,
                         text=True, timeout=300, check=False)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "False", "a study worker loads sympy again"


def test_cli_writes_the_study(tmp_path, capsys):
    f = tmp_path / "moving.toml"
    f.write_text(MOVING)
    out = tmp_path / "out"
    code = main(["uncertainty", "--params", str(f), "--samples", "4", "--out", str(out),
                 "--claims", "estimates-converge", "--workers", "1", "--no-cache"])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    assert "4/4 samples" in cap.err
    data = json.loads((out / "uncertainty.json").read_text())
    assert data["samples"] == 4 and data["executor"] == "local"
    assert [c["id"] for c in data["claims"]] == list(STUDY_CLAIMS[2].claims)
    assert (out / "uncertainty-probability.svg").read_text().startswith("<?xml")
    # the chunk evaluated alone is the same as inside the command
    spec = Spec(parse_params(MOVING), parse_params(MOVING).uncertainties(), data["seed"],
                ("estimates-converge",))
    ch = evaluate_chunk(spec, 0, 4)
    assert data["claims"][0]["holds"] == int(ch.holds[:, 0, 0].sum())


# --- the batched full-order criteria ------------------------------------------------------

def _design_points(text: str, n: int, seed: int = 5):
    p = parse_params(text)
    u = p.uncertainties()
    plist, _ = row_params(p, u, design_rows(len(u), seed, 0, n))
    return p, u, plist


def _per_point_loops(params, controller):
    from hsea_analysis.frequency.full_order import _full_order_points, study_loop

    ops, Ks = _full_order_points(params)
    out = []
    for K in Ks:
        for F, x in ops:
            try:
                out.append(study_loop(params, controller, K, params.environment.B_e, F, x))
            except ValueError:
                continue
    return out


def test_batched_full_order_poles_equal_the_per_point_criterion():
    from hsea_analysis.envelopes.criteria import (c1_sampled_radius, c1_study_loops,
                                                  full_order_poles)
    from hsea_analysis.linear import sample_with_reference

    _, _, plist = _design_points('base = "paper"', 2)
    pts = [Point(q) for q in plist] + [Point(paper_params(), "printed")]
    rho, re = full_order_poles(pts, "C1")
    # the sampled radius: bit-identical to each point's loops sampled one at a time, and to
    # the per-point criterion
    assert rho.tolist() == [
        max(float(np.max(np.abs(np.linalg.eigvals(fo.sampled(pt.params.run.dt)[0]))))
            for fo in c1_study_loops(pt.params, pt.robust)) for pt in pts]
    assert rho.tolist() == [c1_sampled_radius(pt.params, pt.robust) for pt in pts]
    assert np.ptp(rho) > 0
    # C2: each loop sampled alone through LinearLoop.sampled, its eigenvalues one at a time
    rho2, re2 = full_order_poles(pts[:-1], "C2")
    for pt, r, e in zip(pts, rho2, re2):
        loops = _per_point_loops(pt.params, "C2")
        assert r == max(float(np.max(np.abs(np.linalg.eigvals(fo.sampled(pt.params.run.dt)[0]))))
                        for fo in loops)
        assert e == max(float(np.linalg.eigvals(fo.A).real.max()) for fo in loops)
    # the batch of sample_with_reference is the stack of its single calls
    loops = _per_point_loops(paper_params(), "C1")
    args = [np.array([getattr(fo, a) for fo in loops]) for a in ("J_X", "J_w", "J_r", "L_X",
                                                                 "L_r")]
    M, N = sample_with_reference(*args, 1e-3)
    for i, fo in enumerate(loops):
        Mi, Ni = fo.sampled(1e-3)
        assert np.array_equal(M[i], Mi) and np.array_equal(N[i], Ni)


def test_points_that_differ_only_where_the_loops_do_not_read_share_their_poles():
    """full_order_poles computes equal-key points once: changing the estimator, the
    disturbance or environment.K_e leaves every full-order loop equal (so the share is exact);
    changing a plant value does not."""
    from hsea_analysis.envelopes.criteria import _loop_key, full_order_poles

    p = paper_params()
    free = [p.replace(**{k: v}) for k, v in (
        ("adaptation.K_e_hat0", 2e3), ("adaptation.B_e_hat0", 50.0), ("adaptation.gain_K", 7.0),
        ("adaptation.gain_B", 3.0), ("disturbance.a", 123.0), ("disturbance.b", 456.0),
        ("disturbance.c", 2.0), ("disturbance.t0", 0.5), ("disturbance.omega", 9.0),
        ("environment.K_e", 3e5))]
    moved = p.replace(**{"plant.beta_e": 0.7 * p.plant.beta_e})
    assert len({_loop_key(Point(q)) for q in [p, *free]}) == 1
    assert _loop_key(Point(moved)) != _loop_key(Point(p))
    for ctrl in ("C1", "C2"):
        ref = _per_point_loops(p, ctrl)
        for q in free:
            got = _per_point_loops(q, ctrl)
            assert len(got) == len(ref)
            for a, b in zip(ref, got):
                for name in ("A", "B", "C", "D", "J_X", "J_w", "J_r", "L_X", "L_r", "x_op"):
                    assert np.array_equal(getattr(a, name), getattr(b, name)), (q, name)
        rho, re = full_order_poles([Point(q) for q in [p, *free, moved]], ctrl)
        alone = [full_order_poles([Point(q)], ctrl) for q in (p, moved)]
        assert rho.tolist() == [alone[0][0][0]] * (1 + len(free)) + [alone[1][0][0]]
        assert re.tolist() == [alone[0][1][0]] * (1 + len(free)) + [alone[1][1][0]]
        assert rho[-1] != rho[0]


#: the impedance filter far from the paper's: the slowest continuous pole of C1 moves from
#: about -1 1/s towards 0 (a quantity that moves; the claim holds at every row)
IMPEDANCE = """
base = "paper"
[uncertainty]
impedance.M_t = { distribution = "loguniform", range = ["0.001 kg", "1000 kg"], reason = "test" }
impedance.B_t = { distribution = "loguniform", range = ["0.001 N*s/m", "2000 N*s/m"], reason = "test" }
impedance.K_t = { distribution = "loguniform", range = ["0.001 N/m", "1e6 N/m"], reason = "test" }
"""


@pytest.mark.parametrize("text", ['base = "paper"', IMPEDANCE])
def test_continuous_c1_probability_is_a_direct_count(text):
    n = 12
    p, u, plist = _design_points(text, n, seed=11)
    res = run_study(Spec(p, u, 11, ("c1-continuous",)), n, chunk=5)
    (c,) = res.summary()["claims"]
    assert c["id"] == "remark3"
    # independently: every A row (the first of each sample's rows), its loops one by one
    R = len(plist) // n
    worst = [max(float(np.linalg.eigvals(fo.A).real.max()) for fo in _per_point_loops(q, "C1"))
             for q in plist[::R]]
    assert (c["holds"], c["judged"]) == (sum(w < 0 for w in worst), n)
    assert c["quantity_range"] == [pytest.approx(min(worst), rel=1e-12),
                                   pytest.approx(max(worst), rel=1e-12)]
