"""Benchmark: the full-order loops of many design points built in one call, against a loop.

    PYTHONPATH=. python benchmarks/bench_loops.py [--sets 64] [--repeat 5] [--json FILE]

The uncertainty study linearises the C1 and C2 loops at every point of the full-order study
(:func:`hsea_analysis.frequency.full_order.study_points`) of every design point.  What a user
would write instead is a Python loop of the one-point API,
:func:`hsea_analysis.frequency.full_order.study_loop`; this times that loop against
:func:`~hsea_analysis.frequency.full_order.study_batch` on the same points (parameter sets
with D_p, beta_e and K_s drawn log-uniformly in the paper's ranges, seeded), and checks that
every matrix agrees bit for bit and that the same loops fail.  Medians of ``--repeat`` CPU
times (``time.process_time``), alternated.  Not a timed test: the numbers go to BENCHMARKS.md.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time

import numpy as np

from hsea_analysis.frequency.full_order import study_batch, study_loop, study_points
from hsea_analysis.params import paper_params

_FIELDS = ("A", "B", "C", "D")


def _sets(n: int, seed: int = 11):
    p = paper_params()
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        f = np.exp(rng.uniform(np.log(0.5), np.log(2.0), 3))
        out.append(p.replace(**{"plant.D_p": p.plant.D_p * f[0],
                                "plant.beta_e": p.plant.beta_e * f[1],
                                "plant.K_s": p.plant.K_s * f[2]}))
    return out


def _one_by_one(sets, ctrl, pts):
    owner, K, F, x = pts
    out = []
    for i in range(owner.size):
        p = sets[owner[i]]
        try:
            out.append(study_loop(p, ctrl, float(K[i]), p.environment.B_e, float(F[i]),
                                  float(x[i])))
        except ValueError as exc:
            out.append(exc)
    return out


def _batched(sets, ctrl, pts):
    owner, K, F, x = pts
    B = np.array([sets[j].environment.B_e for j in owner])
    return study_batch(sets, ctrl, owner, K, B, F, x)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", type=int, default=64)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    sets = _sets(a.sets)
    pts = study_points(sets)
    res = {"machine": f"{platform.machine()}, {platform.python_version()}",
           "parameter_sets": a.sets, "loops_per_controller": int(pts[0].size)}
    for ctrl in ("C1", "C2"):
        _batched(sets, ctrl, pts)  # warm: imports, first calls
        t_loop, t_batch = [], []
        for _ in range(a.repeat):
            c = time.process_time()
            ref = _one_by_one(sets, ctrl, pts)
            t_loop.append(time.process_time() - c)
            c = time.process_time()
            bat = _batched(sets, ctrl, pts)
            t_batch.append(time.process_time() - c)
        same = True
        for i, r in enumerate(ref):
            if isinstance(r, Exception):
                same &= i in bat.faults and str(bat.faults[i]) == str(r)
                continue
            lp = bat.loop(i)
            same &= all(np.array_equal(getattr(lp, f), getattr(r, f)) for f in _FIELDS)
        n_fail = sum(isinstance(r, Exception) for r in ref)
        res[ctrl] = {"loop_s": statistics.median(t_loop), "batch_s": statistics.median(t_batch),
                     "ratio": statistics.median(t_loop) / statistics.median(t_batch),
                     "failing_loops": n_fail, "bit_identical": bool(same)}
        print(f"{ctrl}: {pts[0].size} loops ({n_fail} without equilibrium): Python loop of "
              f"study_loop {res[ctrl]['loop_s']:.3f} s, study_batch {res[ctrl]['batch_s']:.3f} s "
              f"CPU (medians of {a.repeat}), ratio {res[ctrl]['ratio']:.1f}x, "
              f"bit-identical: {same}")
    if a.json:
        with open(a.json, "w", encoding="utf-8") as f:
            json.dump(res, f, indent=1)
    return res


if __name__ == "__main__":
    main()
