"""Benchmark of the uncertainty study's executors (issue 15): many closed-loop runs in chunks.

    python benchmarks/bench_uncertainty.py [--runs 100000] [--chunk 2000] [--soa] [--json FILE]

Each run is C1 in the adaptive scenario, sampled at 1 kHz for 10 s (``drc.k2 = 5000``, the gain
at which the sampled loop is stable, as in BENCHMARKS.md's sweep), with its own parameters
drawn from the scrambled Sobol' sequence by global run index (environment K_e, plant bulk
modulus, pump displacement, initial estimates) and its own disturbance amplitude (39).  The
runs go through :func:`hsea_analysis.uncertainty.executors.run_chunks` in chunks, on a local
process pool and on a Dask LocalCluster, with 1 and 2 workers (one thread each); every
configuration's metrics are hashed in run order, so the table also shows that they agree bit
for bit.

``--soa`` uses the vectorised sampled-data kernel (:func:`hsea_analysis.sim.kernel_soa.
batch_soa`), which needs one disturbance for all runs of a call: the amplitude is then drawn per
chunk, not per run.  Not a timed test: the numbers go to BENCHMARKS.md.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time

import numpy as np

from hsea_analysis.model.layout import CTRL_STATE_NAMES, NC, idx
from hsea_analysis.params import paper_params
from hsea_analysis.sim import kernel as _k
from hsea_analysis.sim import kernel_soa as _ks
from hsea_analysis.sim.scenarios import scenario_setup
from hsea_analysis.uncertainty.design import unit_points
from hsea_analysis.uncertainty.executors import run_chunks

SEED = 15


def _base():
    p = paper_params().replace(**{"drc.k2": 5000.0, "run.substeps": 1})
    return scenario_setup(p, "adaptive")


def bench_chunk(cfg: dict, start: int, stop: int):
    """Runs ``start .. stop - 1``: (start, stop, metrics, statuses)."""
    P, X0 = _base()
    u = unit_points(3, SEED, start, stop)  # 6 coordinates per run
    m = stop - start
    Ps, X0s = np.tile(P, (m, 1)), np.tile(X0, (m, 1))
    Ps[:, idx("K_e")] = 1e4 * 10 ** (2 * u[:, 0])            # 1e4 .. 1e6 N/m
    Ps[:, idx("beta_p")] = 6e8 + 1.2e9 * u[:, 1]               # 0.6 .. 1.8 GPa (plant)
    Ps[:, idx("D_p")] = P[idx("D_p")] * (0.95 + 0.1 * u[:, 2])  # +-5 %
    X0s[:, 5 + CTRL_STATE_NAMES.index("K_e_hat")] = 1e3 * 30 ** u[:, 3]
    X0s[:, 5 + CTRL_STATE_NAMES.index("B_e_hat")] = 20 * 30 ** u[:, 4]
    amp = 0.5 + u[:, 5]                                        # disturbance x 0.5 .. 1.5
    if cfg["soa"]:
        amp[:] = amp[0]  # one disturbance per call
    Ps[:, idx("d1_a")] *= amp
    Ps[:, idx("d1_b")] *= amp
    M = np.empty((m, _k.N_METRICS))
    S = np.zeros(m, dtype=np.int64)
    F = np.full((m, 1 + 5 + NC), np.nan)
    if cfg["soa"]:
        _ks.batch_soa(1, Ps, X0s, 1e-3, 10000, 1, 1, M, S, F)
    else:
        _k.batch(1, Ps, X0s, 1e-3, 10000, 1, False, M, S, F)
    return start, stop, M, S


def measure(runs: int, chunk: int, executor: str, workers: int, soa: bool) -> dict:
    """Wall time of one configuration and the hash of its metrics in run order."""
    cfg = {"soa": soa}
    chunks = [(a, min(runs, a + chunk)) for a in range(0, runs, chunk)]
    digests, ok = {}, [0]

    def done(res):
        a, _, M, S = res
        digests[a] = hashlib.sha256(M.tobytes() + S.tobytes()).hexdigest()
        ok[0] += int((S == 0).sum())

    t0 = time.perf_counter()
    run_chunks(bench_chunk, cfg, chunks, executor=executor, workers=workers,
               dask="local" if executor == "dask" else None, on_result=done)
    wall = time.perf_counter() - t0
    h = hashlib.sha256("".join(digests[a] for a, _ in chunks).encode()).hexdigest()
    return {"executor": executor, "workers": workers, "runs": runs, "wall_s": round(wall, 2),
            "runs_per_s": round(runs / wall, 1), "completed": ok[0], "sha256": h[:16]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=100_000)
    ap.add_argument("--chunk", type=int, default=2000)
    ap.add_argument("--soa", action="store_true")
    ap.add_argument("--workers", default="1,2")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    rows = []
    for w in (int(x) for x in a.workers.split(",")):
        for ex in ("local", "dask"):
            r = measure(a.runs, a.chunk, ex, w, a.soa)
            rows.append(r)
            print(json.dumps(r), flush=True)
    by = {(r["executor"], r["workers"]): r["wall_s"] for r in rows}
    for w in sorted({r["workers"] for r in rows}):
        print(f"workers {w}: dask overhead {100 * (by['dask', w] / by['local', w] - 1):+.1f} %")
    if ("local", 1) in by and ("local", 2) in by:
        print(f"scaling 1 -> 2 workers: local x{by['local', 1] / by['local', 2]:.2f}, "
              f"dask x{by['dask', 1] / by['dask', 2]:.2f}")
    print("identical metrics across configurations:", len({r["sha256"] for r in rows}) == 1)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"soa": a.soa, "chunk": a.chunk, "rows": rows}, fh, indent=1)


if __name__ == "__main__":
    main()
