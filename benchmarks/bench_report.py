"""Time the full report cold (empty cache) and warm, and check the outputs are identical.

Usage: python benchmarks/bench_report.py [--json FILE] [--params FILE]

Each run is a fresh ``hsea-report`` process (imports included, as a user sees it).  Cold:
an empty cache folder; warm: the same command again.  The script also checks that the
cold and warm report.html and summary.json are byte-identical.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _run(out: Path, params: str | None) -> float:
    cmd = [sys.executable, "-m", "hsea_analysis.cli", "--out", str(out)]
    if params:
        cmd += ["--params", params]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.exit(f"hsea-report failed ({proc.returncode}):\n{proc.stderr}")
    print(proc.stderr, end="", file=sys.stderr)
    return dt


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", metavar="FILE")
    ap.add_argument("--params", metavar="FILE")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="hsea-bench-"))
    try:
        cold = _run(work / "cold", args.params)
        warm = _run(work / "warm", args.params)
        same = {name: (work / "cold" / name).read_bytes() == (work / "warm" / name).read_bytes()
                for name in ("report.html", "summary.json")}
        sizes = {name: (work / "warm" / name).stat().st_size
                 for name in ("report.html", "report.pdf", "summary.json")}
    finally:
        shutil.rmtree(work, ignore_errors=True)
    result = {"cold_s": round(cold, 2), "warm_s": round(warm, 2),
              "identical_cold_vs_warm": same, "sizes_bytes": sizes,
              "cpus": os.cpu_count(), "python": platform.python_version()}
    print(json.dumps(result, indent=1))
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
