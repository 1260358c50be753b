"""Time of the verification ledger (``hsea-report check``) and of the Routh helper.

The issue requires ``hsea-report check`` to finish in at most 30 s.  This measures the cold
command (a fresh interpreter: imports, derivations and checks) and the warm ``run_checks``
(derivations cached, verdicts recomputed), and compares ``routh_conditions_numeric`` with the
sympy evaluation it replaces (``subs`` + ``evalf`` of the same Hurwitz expressions).
Prints JSON.

Run: ``python benchmarks/bench_ledger.py [--repeats 3]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    exe = Path(sys.executable).with_name("hsea-report")
    cold = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            subprocess.run([str(exe), "check", "--json", str(Path(tmp) / "l.json")], check=True,
                           stdout=subprocess.DEVNULL)
            cold.append(time.perf_counter() - t0)
    from hsea_analysis import ledger, paper_params, symbolic as sy

    p = paper_params()
    ledger.run_checks(p)
    warm = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        ledger.run_checks(p)
        warm.append(time.perf_counter() - t0)
    vals = (1e4, 200.0, 10.0, 100.0, 250.0, 1e4, 100.0)
    sy.routh_conditions_numeric(*vals)
    n = 2000
    t0 = time.perf_counter()
    for _ in range(n):
        sy.routh_conditions_numeric(*vals)
    t_fast = (time.perf_counter() - t0) / n
    cond = sy.routh_hurwitz_conditions()
    from hsea_analysis.symbolic.impedance import _LOOP_ARGS
    sub = dict(zip(_LOOP_ARGS, vals))
    t0 = time.perf_counter()
    ref = {k: float(v.subs(sub)) for k, v in cond.items()}
    t_sympy = time.perf_counter() - t0
    fast = sy.routh_conditions_numeric(*vals)
    print(json.dumps({
        "hsea_report_check_cold_s": {"median": statistics.median(cold), "all": cold},
        "run_checks_warm_s": {"median": statistics.median(warm), "all": warm},
        "routh_numeric_us": t_fast * 1e6, "routh_sympy_subs_us": t_sympy * 1e6,
        "routh_max_rel_diff": max(abs(fast[k] - ref[k]) / abs(ref[k]) for k in ref),
    }, indent=2))


if __name__ == "__main__":
    main()
