"""Time-domain simulation: this simulator against python-control and scipy on the identical model.

The model is the continuous closed loop of the paper's C1 (DRC (9)-(13) with the impedance model,
estimator (22)) in the adaptive scenario, d1 (39) on, 10 s, sampled for output at 1 kHz.  Every
implementation integrates the same right-hand side: :func:`oracles.plant_python.rhs` for the
plant and the compiled control law (called from Python for python-control and scipy).

* ``python-control``: ``control.nlsys`` + ``control.input_output_response`` (RK45, its default
  method, with the tolerances below);
* ``scipy``: ``scipy.integrate.solve_ivp`` (DOP853) on the same ``f(t, X)``;
* ``hsea``: :func:`hsea_analysis.sim.simulate` with ``continuous=True`` (fixed-step RK4).

Accuracy is ``max |dF_e|`` over the 10001 output samples against a tight reference
(``solve_ivp`` DOP853, rtol = atol = 1e-12).  Also timed: the sampled-data (1 kHz ZOH) run of the
same scenario with its own accuracy against ``tests/oracles/solve_ivp_run.reference_run``, and the
batch over 1000 K_e values (``sweep_1000_s``).

Run: ``python benchmarks/run.py [--json FILE] [--repeats 5] [--quick]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from hsea_analysis.model.layout import idx
from hsea_analysis.params import paper_params
from hsea_analysis.sim import kernel as K
from hsea_analysis.sim import scenario_setup, simulate, simulate_batch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from oracles.plant_python import rhs as py_rhs
from oracles.solve_ivp_run import _python_plant, reference_run

CTRL, SCEN = "C1", "adaptive"
ACCURACY_N = 1e-4  # target max |dF_e| against the tight reference


def _closed_loop(params):
    P, X0 = scenario_setup(params, SCEN)
    m0, _ = _python_plant(params, P)
    r = np.empty(4)
    fe = np.empty(2)
    cdot = np.zeros(5)

    def f(t, X):
        K.reference(t, P, r)
        K.measure(t, X[:5], P, fe)
        w = K.control(1, t, X[:5], X[5:], r, fe, P, cdot)
        return np.r_[py_rhs(t, X[:5], w, m0), cdot]

    return f, X0, P


def _F_e(X, P):
    """Contact force ``K_e (x_load - x_e) + B_e xdot_load`` [N] of augmented states ``X``."""
    return P[idx("K_e")] * (X[:, 0] - P[idx("x_e")]) + P[idx("B_e")] * X[:, 2]


def _median_time(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", metavar="FILE", default=None)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="one repeat of the slow tools")
    a = ap.parse_args(argv)
    load_start = os.getloadavg()[0]
    import control as ct
    from scipy.integrate import solve_ivp

    params = paper_params()
    t_final, dt = params.run.t_final, params.run.dt
    T = np.arange(int(round(t_final / dt)) + 1) * dt
    f, X0, P = _closed_loop(params)
    slow_rep = 1 if a.quick else max(1, min(3, a.repeats))

    t0 = time.perf_counter()
    ref = solve_ivp(f, (0, t_final), X0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=T)
    t_ref = time.perf_counter() - t0
    Fe_ref = _F_e(ref.y.T, P)
    out = {"model": f"{CTRL} {SCEN}, continuous control, d1 on, {t_final:g} s, outputs at "
                    f"{1 / dt:g} Hz", "reference": {"method": "solve_ivp DOP853 rtol=atol=1e-12",
                                                     "time_s": t_ref}}

    # python-control and scipy: the loosest tolerance that meets the accuracy target, so that
    # all tools are compared at (at least) the same accuracy
    sysnl = ct.nlsys(lambda t, x, u, p: f(t, x), None, states=len(X0), inputs=0, outputs=None,
                     name="hsea_c1")

    def run_pc(tol):
        resp = ct.input_output_response(sysnl, T, 0, X0, solve_ivp_method="RK45",
                                        solve_ivp_kwargs=tol)
        return resp.states.T

    def run_sp(tol):
        return solve_ivp(f, (0, t_final), X0, method="DOP853", t_eval=T, **tol).y.T

    for key, runner, method in (("python_control", run_pc, "RK45"),
                                ("solve_ivp", run_sp, "DOP853")):
        tried = []
        for rtol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
            tol = dict(rtol=rtol, atol=rtol * 1e-2)
            t_x, ts_x, X_x = _median_time(lambda: runner(tol), slow_rep)
            err = float(np.max(np.abs(_F_e(X_x, P) - Fe_ref)))
            tried.append({"rtol": rtol, "atol": rtol * 1e-2, "median_s": t_x, "times_s": ts_x,
                          "max_abs_dF_e_N": err})
            if err <= ACCURACY_N:
                break
        out[key] = {"method": method, **tried[-1], "tried": tried}
    t_pc = out["python_control"]["median_s"]
    t_sp = out["solve_ivp"]["median_s"]

    hs = {}
    for sub in (2, params.run.substeps):
        simulate(params, CTRL, SCEN, continuous=True, substeps=sub, t_final=0.01)  # JIT warm-up
        t_h, ts_h, res = _median_time(
            lambda: simulate(params, CTRL, SCEN, continuous=True, substeps=sub), a.repeats)
        hs[f"substeps_{sub}"] = {"median_s": t_h, "times_s": ts_h,
                                 "max_abs_dF_e_N": float(np.max(np.abs(res.F_e - Fe_ref)))}
    best = hs["substeps_2"]
    out["hsea_continuous"] = hs
    out["speedup_vs_python_control"] = t_pc / best["median_s"]
    out["speedup_vs_solve_ivp"] = t_sp / best["median_s"]
    out["speedup_vs_python_control_substeps_default"] = t_pc / hs[
        f"substeps_{params.run.substeps}"]["median_s"]
    out["max_abs_dF_e_N"] = best["max_abs_dF_e_N"]

    # sampled-data (1 kHz ZOH) production mode: DRC gains stable at 1 kHz need k2 <= ~9e3
    p_s = params.replace("drc", k2=5000.0)
    simulate(p_s, CTRL, SCEN, t_final=0.01)
    t_s, ts_s, res_s = _median_time(lambda: simulate(p_s, CTRL, SCEN), a.repeats)
    t0 = time.perf_counter()
    Ts, Xs = reference_run(p_s, CTRL, SCEN, t_final=t_final, rtol=1e-11, atol=1e-12)
    t_sref = time.perf_counter() - t0
    out["hsea_sampled_1kHz"] = {
        "note": "C1 with k2 = 5000 N s/m (the paper's 5e4 diverges at 1 kHz), substeps = "
                f"{params.run.substeps}", "median_s": t_s, "times_s": ts_s,
        "max_abs_dF_e_N": float(np.max(np.abs(res_s.F_e - _F_e(Xs, P)))),
        "reference_time_s": t_sref,
        "reference": "one solve_ivp DOP853 (rtol 1e-11) call per control period"}

    # batch: 1000 K_e values.  Substeps for the sweep: the loosest setting (as for the
    # competitors' tolerances) whose max |dF_e| against reference_run is <= ACCURACY_N at
    # check points spread over the sweep (both ends included)
    Ke = np.logspace(3.5, 5.0, 1000)
    checks = Ke[[0, 333, 666, 999]]
    acc = {}
    t0 = time.perf_counter()
    refs = []
    for ke in checks:
        Tk, Xk = reference_run(p_s, CTRL, SCEN, t_final=t_final, rtol=1e-11, atol=1e-12,
                               K_e=float(ke))
        refs.append(_F_e(Xk, scenario_setup(p_s, SCEN, K_e=float(ke))[0]))
    t_refs = time.perf_counter() - t0
    for sub in (1, 2, 4, params.run.substeps):
        errs = []
        for ke, Fe_k in zip(checks, refs):
            r = simulate(p_s, CTRL, SCEN, substeps=sub, K_e=float(ke), on_failure="flag")
            errs.append(float(np.max(np.abs(r.F_e - Fe_k))) if not r.failed else float("inf"))
        acc[sub] = errs
    sweep_sub = min(s_ for s_, e in acc.items() if max(e) <= ACCURACY_N)
    sweeps = {}
    for label, pp, ctrl, kw in (
            (f"C1_sampled_k2_5000_substeps{sweep_sub}", p_s, "C1", dict(substeps=sweep_sub)),
            ("C1_sampled_k2_5000_substeps2", p_s, "C1", dict(substeps=2)),
            (f"C1_sampled_k2_5000_substeps{params.run.substeps}", p_s, "C1",
             dict(substeps=params.run.substeps)),
            ("C4_sampled", params, "C4", {}),
            ("C1_continuous_substeps2", params, "C1", dict(continuous=True, substeps=2))):
        if label in sweeps:
            continue
        simulate_batch(pp, ctrl, SCEN, values={"K_e": Ke[:2]}, t_final=0.01, **kw)
        reps = 1 if (a.quick or kw.get("continuous")) else 3
        times, cpu, b = [], [], None
        for _ in range(reps):
            t0, c0 = time.perf_counter(), time.process_time()
            b = simulate_batch(pp, ctrl, SCEN, values={"K_e": Ke}, **kw)
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        sweeps[label] = {"median_s": statistics.median(times), "times_s": times,
                         "cpu_over_wall": statistics.median(c / w for c, w in zip(cpu, times)),
                         "failed_runs": int(b.failed.sum()), "batch": b}
    key_fast = f"C1_sampled_k2_5000_substeps{sweep_sub}"
    key_def = f"C1_sampled_k2_5000_substeps{params.run.substeps}"
    bf, bd = sweeps[key_fast].pop("batch"), sweeps[key_def].pop("batch")
    for v in sweeps.values():
        v.pop("batch", None)
    out["sweeps_1000_K_e"] = sweeps
    out["sweep_1000_s"] = sweeps[key_fast]["median_s"]
    out["sweep_1000_accuracy"] = {
        "substeps": sweep_sub,
        "rule": f"smallest substeps with max |dF_e| <= {ACCURACY_N:g} N against reference_run "
                "(one solve_ivp DOP853 call per period, rtol 1e-11) at the check points",
        "check_K_e_N_per_m": [float(k) for k in checks],
        "max_abs_dF_e_N_by_substeps": {str(k): v for k, v in acc.items()},
        "reference_time_s": t_refs,
        f"max_abs_d_rms_E_vs_substeps{params.run.substeps}_N": float(
            np.max(np.abs(bf.metrics["rms_E"] - bd.metrics["rms_E"]))),
        f"max_abs_d_max_E_vs_substeps{params.run.substeps}_N": float(
            np.max(np.abs(bf.metrics["max_E"] - bd.metrics["max_E"]))),
    }
    out["machine"] = {"cpus": os.cpu_count(), "python": platform.python_version(),
                      "numba_threads": int(__import__("numba").get_num_threads()),
                      "load_avg_1min": os.getloadavg()[0], "load_avg_1min_start": load_start}
    text = json.dumps(out, indent=2)
    print(text)
    if a.json:
        with open(a.json, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")


if __name__ == "__main__":
    main()
