"""Time from SIGINT/SIGTERM to the exit of a computing ``hsea-report``, and orphaned workers.

Usage: python benchmarks/bench_signals.py [--repeat N] [--delay S] [--root CHECKOUT] [--json FILE]

Each trial starts ``python -m hsea_analysis.cli`` (from CHECKOUT, default this one) with an
empty cache in a temporary folder, waits ``--delay`` seconds after its first worker
process appears (so the analyses are computing), sends the signal and measures the time
until the main process exits (given up after 120 s), then counts the worker processes still
alive 2 s later (and kills them).  Prints the median, minimum and maximum per signal.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _stat(pid: int):
    try:
        raw = Path(f"/proc/{pid}/stat").read_bytes()
    except OSError:
        return None
    f = raw.rpartition(b")")[2].split()
    return int(f[1]), f[0].decode(), int(f[19])


def _children(pid: int) -> dict[int, int]:
    out = {}
    for e in os.listdir("/proc"):
        if e.isdigit() and (s := _stat(int(e))) and s[0] == pid and s[1] != "Z":
            out[int(e)] = s[2]
    return out


def _alive(procs: dict[int, int]) -> list[int]:
    return [p for p, t in procs.items() if (s := _stat(p)) and s[1] != "Z" and s[2] == t]


def trial(root: Path, sig: int, delay: float) -> tuple[float | None, int]:
    work = Path(tempfile.mkdtemp(prefix="hsea-bench-sig-"))
    env = dict(os.environ, PYTHONPATH=str(root), XDG_CONFIG_HOME=str(work / "config"),
               XDG_CACHE_HOME=str(work / "xdg"), HSEA_CACHE_DIR=str(work / "cache"))
    cmd = [sys.executable, "-m", "hsea_analysis.cli", "--out", str(work / "out"), "--quiet"]
    if (root / "hsea_analysis" / "report" / "publish.py").exists():
        cmd += ["--cache-dir", str(work / "cache")]
    proc = subprocess.Popen(cmd, env=env, cwd=work, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        t0 = time.monotonic()
        while not _children(proc.pid) and time.monotonic() - t0 < 60:
            time.sleep(0.05)
        time.sleep(delay)
        workers = _children(proc.pid)
        t0 = time.monotonic()
        proc.send_signal(sig)
        try:
            proc.wait(timeout=120)
            dt = time.monotonic() - t0
        except subprocess.TimeoutExpired:
            dt = None
            proc.kill()
            proc.wait()
        time.sleep(2)
        left = _alive(workers)
        for p in left:
            os.kill(p, signal.SIGKILL)
        return dt, len(left)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--delay", type=float, default=3.0)
    ap.add_argument("--root", default=str(Path(__file__).resolve().parents[1]))
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args()
    result = {"root": args.root, "delay_s": args.delay}
    for sig in (signal.SIGINT, signal.SIGTERM):
        runs = [trial(Path(args.root), sig, args.delay) for _ in range(args.repeat)]
        times = [t for t, _ in runs if t is not None]
        result[sig.name] = {
            "exit_s": [None if t is None else round(t, 3) for t, _ in runs],
            "median_s": round(statistics.median(times), 3) if times else None,
            "min_s": round(min(times), 3) if times else None,
            "max_s": round(max(times), 3) if times else None,
            "workers_left": [n for _, n in runs]}
    print(json.dumps(result, indent=1))
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
