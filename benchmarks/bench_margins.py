"""Vectorised ideal-loop sweep against a python-control loop over 1000 K_e values.

Both sides compute, for the same loop gains L = G/Z_t (hsea_analysis.frequency.ideal_loop):
the frequency response on a common grid and the stability margins (gm, pm, sm and their
frequencies).  The vectorised side is timed twice: with its default compiled (numba) Horner
kernel and with numpy array arithmetic only.  The python-control side is what a user would write:
``control.tf`` + ``control.stability_margins`` + ``control.frequency_response`` per point.
Prints JSON: median times over repeats, their ratio, and the largest relative disagreement.

Run: ``python benchmarks/bench_margins.py [--n 1000] [--repeats 5]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import control as ct
import numpy as np

from hsea_analysis import frequency as fr
from hsea_analysis import paper_params


def _vectorised(params, K, B, w, engine="numba"):
    loop = fr.ideal_loop(params, K, B)
    L = fr.RationalBatch(loop.L.num, loop.L.den, engine=engine)
    mg = fr.margins(L)
    H = L.response(np.broadcast_to(w, (K.size, w.size)))
    return mg, H


def _python_control(params, K, B, w):
    loop = fr.ideal_loop(params, K, B)  # same coefficients
    out = np.empty((K.size, 6))
    H = np.empty((K.size, w.size), complex)
    for i in range(K.size):
        L = ct.tf(loop.L.num[i], loop.L.den[i])
        out[i] = ct.stability_margins(L)
        r = ct.frequency_response(L, w)
        H[i] = r.magnitude * np.exp(1j * r.phase)
    return out, H


def _rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    both_inf = np.isinf(a) & np.isinf(b)
    both_nan = np.isnan(a) & np.isnan(b)
    with np.errstate(all="ignore"):
        e = np.abs(a - b) / np.maximum(np.abs(b), 1e-300)
    return float(np.max(np.where(both_inf | both_nan, 0.0, e)))


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    params = paper_params()
    K = np.geomspace(1e2, 1e9, args.n)
    B = np.full(args.n, params.environment.B_e)
    w = np.geomspace(1e-2, 1e5, 500)
    _vectorised(params, K[:10], B[:10], w)  # warm-up
    _python_control(params, K[:10], B[:10], w)
    _vectorised(params, K[:10], B[:10], w, "numpy")
    tv, tn, tc = [], [], []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        mg, Hv = _vectorised(params, K, B, w)
        tv.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        mg_n, Hn = _vectorised(params, K, B, w, "numpy")
        tn.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        ref, Hc = _python_control(params, K, B, w)
        tc.append(time.perf_counter() - t0)
    ours = np.stack([mg.gm, mg.pm, mg.sm, mg.wpc, mg.wgc, mg.wms], axis=1)
    names = ["gm", "pm", "sm", "wpc", "wgc", "wms"]
    dis = {k: _rel(ours[:, j], ref[:, j]) for j, k in enumerate(names)}
    ours_n = np.stack([mg_n.gm, mg_n.pm, mg_n.sm, mg_n.wpc, mg_n.wgc, mg_n.wms], axis=1)
    dis_numpy = {k: _rel(ours_n[:, j], ref[:, j]) for j, k in enumerate(names)}
    with np.errstate(all="ignore"):
        dis["frequency_response"] = float(np.max(np.abs(Hv - Hc) / np.abs(Hc)))
    res = {
        "n_K_e": args.n, "repeats": args.repeats, "n_frequencies": int(w.size),
        "median_s_vectorised": statistics.median(tv),
        "median_s_vectorised_numpy_only": statistics.median(tn),
        "median_s_python_control": statistics.median(tc),
        "ratio": statistics.median(tc) / statistics.median(tv),
        "ratio_numpy_only": statistics.median(tc) / statistics.median(tn),
        "max_rel_disagreement": dis,
        "max_rel_disagreement_margins": max(v for k, v in dis.items() if k != "wms"),
        "max_rel_disagreement_numpy_only": dis_numpy,
        "control_version": ct.__version__,
    }
    print(json.dumps(res, indent=2))
    return res


if __name__ == "__main__":
    main()
