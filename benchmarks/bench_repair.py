"""Benchmark: the full repair of the paper's set (``hsea-report repair``), wall and CPU time.

Run ``PYTHONPATH=. python benchmarks/bench_repair.py``; the target is <= 120 s on the
2-core machine (issue 16).  The first call compiles nothing new (the kernel is cached by
numba), so the time is the searches, verifications and margins themselves.
"""

from __future__ import annotations

import resource
import sys
import tempfile
import time
from pathlib import Path

from hsea_analysis.params import paper_params
from hsea_analysis.repair import FULL, QUICK, repair_all, write_repairs


def main() -> int:
    p = paper_params()
    for name, effort in (("full", FULL), ("quick (report stage)", QUICK)):
        c0 = resource.getrusage(resource.RUSAGE_SELF).ru_utime
        t0 = time.perf_counter()
        reps = repair_all(p, effort)
        with tempfile.TemporaryDirectory() as d:
            write_repairs(p, reps, Path(d))
        wall = time.perf_counter() - t0
        cpu = resource.getrusage(resource.RUSAGE_SELF).ru_utime - c0
        found = ", ".join(f"{r.claim} {'found' if r.found else 'not found'}" for r in reps)
        print(f"{name}: {wall:.1f} s wall, {cpu:.1f} s CPU; {found}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
