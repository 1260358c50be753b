"""Time the full report cold (empty cache) and warm, and check the outputs are identical.

Usage: python benchmarks/bench_report.py [--json FILE] [--params FILE]

Each run is a fresh ``hsea-report`` process (imports included, as a user sees it).  Cold:
an empty cache folder; warm: the same command again.  The script also checks that the
cold and warm report.html and summary.json are byte-identical, and with ``--twice`` that
two cold runs (separate caches, so every analysis recomputed) are too.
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
    # the cache of a/ or b/ (the default cache is the user's, shared by every run)
    cmd = [sys.executable, "-m", "hsea_analysis.cli", "--out", str(out),
           "--cache-dir", str(out.parent / ".hsea_cache")]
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
    ap.add_argument("--twice", action="store_true",
                    help="a second cold run with its own cache, compared byte for byte")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="hsea-bench-"))
    names = ("report.html", "summary.json")
    try:
        # two cold runs, each with its own empty cache (folder a/ and b/), then a warm one
        cold = _run(work / "a" / "cold", args.params)
        warm = _run(work / "a" / "warm", args.params)
        cold2 = _run(work / "b" / "cold", args.params) if args.twice else None

        def same(x: str, y: str) -> dict:
            out = {n: (work / x / n).read_bytes() == (work / y / n).read_bytes() for n in names}
            if not out["summary.json"]:  # say where: a commit between runs changes git_commit
                a, b = (json.loads((work / d / "summary.json").read_text()) for d in (x, y))
                out["differing_keys"] = sorted(
                    f"{k}.{j}" if isinstance(a.get(k), dict) else k
                    for k in set(a) | set(b) if a.get(k) != b.get(k)
                    for j in ([j for j in set(a.get(k) or {}) | set(b.get(k) or {})
                               if (a.get(k) or {}).get(j) != (b.get(k) or {}).get(j)]
                              if isinstance(a.get(k), dict) else [None]))
            return out

        result = {"cold_s": round(cold, 2), "warm_s": round(warm, 2),
                  "identical_cold_vs_warm": same("a/cold", "a/warm")}
        if cold2 is not None:
            result["cold2_s"] = round(cold2, 2)
            result["identical_cold_vs_cold"] = same("a/cold", "b/cold")
        result["sizes_bytes"] = {n: (work / "a" / "warm" / n).stat().st_size
                                 for n in ("report.html", "report.pdf", "summary.json")}
    finally:
        shutil.rmtree(work, ignore_errors=True)
    result.update({"cpus": os.cpu_count(), "python": platform.python_version()})
    print(json.dumps(result, indent=1))
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
