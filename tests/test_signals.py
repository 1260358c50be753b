"""SIGTERM, SIGINT and SIGKILL of a running ``hsea-report`` (issue 17).

Each test starts the real command with a fresh cache, so the analyses are computing in
worker processes when the signal arrives.  After SIGTERM/SIGINT the command must exit
within a loose bound (10 s; the benchmark benchmarks/bench_signals.py measures the real
time), with no worker left, no temporary folder left and the old report unchanged.  After
SIGKILL of the main process its workers must be gone within about 5 s (PR_SET_PDEATHSIG).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(),
                                reason="process checks read /proc (Linux)")


def _fields(pid: int) -> list[bytes] | None:
    """The fields of /proc/``pid``/stat after the command name, None when it is gone."""
    try:
        return Path(f"/proc/{pid}/stat").read_bytes().rpartition(b")")[2].split()
    except OSError:
        return None


def _stat(pid: int) -> tuple[int, str, int] | None:
    """(ppid, state, start time) of ``pid`` from /proc, None when it is gone."""
    fields = _fields(pid)
    if fields is None:
        return None
    return int(fields[1]), fields[0].decode(), int(fields[19])


def children(pid: int) -> dict[int, int]:
    """Live child processes of ``pid``: {child pid: start time}."""
    out = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            st = _stat(int(entry))
            if st and st[0] == pid and st[1] != "Z":
                out[int(entry)] = st[2]
    return out


def alive(procs: dict[int, int]) -> list[int]:
    """Which of ``procs`` (pid: start time) still run (zombies and reused pids do not)."""
    return [p for p, t in procs.items() if (s := _stat(p)) and s[1] != "Z" and s[2] == t]


def start(tmp_path: Path, out: Path) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT), XDG_CONFIG_HOME=str(tmp_path / "config"),
               XDG_CACHE_HOME=str(tmp_path / "xdg-cache"))
    env.pop("HSEA_CACHE_DIR", None)
    return subprocess.Popen(
        [sys.executable, "-m", "hsea_analysis.cli", "--out", str(out), "--cache-dir",
         str(tmp_path / "cache"), "--jobs", "2"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of ``pid`` so far [s] (0 when it is gone)."""
    fields = _fields(pid)
    if fields is None:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def wait_for_workers(proc: subprocess.Popen, n: int = 1, timeout: float = 60,
                     busy: float = 0.5) -> dict:
    """The workers of ``proc`` once ``n`` of them run and one has computed ``busy`` CPU
    seconds (it is in the numeric work, past the fork)."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        kids = children(proc.pid)
        if len(kids) >= n and max(map(cpu_seconds, kids)) >= busy:
            return children(proc.pid)
        if proc.poll() is not None:
            pytest.fail(f"hsea-report ended early: {proc.communicate()[1]}")
        time.sleep(0.1)
    pytest.fail("no worker process started")


def old_report(out: Path) -> dict:
    out.mkdir(parents=True)
    for n in ("report.html", "report.pdf", "summary.json"):
        (out / n).write_text(f"old {n}")
    return {p.name: p.read_bytes() for p in out.iterdir()}


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_sigterm_sigint_stop_cleanly(tmp_path, sig):
    out = tmp_path / "proj" / "out"
    before = old_report(out)
    proc = start(tmp_path, out)
    workers = wait_for_workers(proc)
    t0 = time.monotonic()
    proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail(f"{sig.name}: still running 10 s after the signal")
    dt = time.monotonic() - t0
    assert proc.returncode == 128 + sig, (proc.returncode, err)
    assert "interrupted" in err and "Traceback" not in err, err
    deadline = time.monotonic() + 2
    while alive(workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert alive(workers) == [], f"workers survived {sig.name}"
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    left = [p.name for p in out.parent.iterdir() if p.name != "out"]
    assert left == [], left
    tmp_files = [p for p in (tmp_path / "cache").rglob(".tmp-*")]
    assert tmp_files == []
    print(f"{sig.name}: exit after {dt:.2f} s")


def test_sigkill_of_main_kills_workers(tmp_path):
    out = tmp_path / "proj" / "out"
    before = old_report(out)
    proc = start(tmp_path, out)
    workers = wait_for_workers(proc)
    proc.kill()
    proc.wait()
    deadline = time.monotonic() + 5
    while alive(workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert alive(workers) == [], "workers survived SIGKILL of their parent"
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    # the dead run's temp folder is removed by the next run (here: its start-up check)
    leftovers = [p for p in out.parent.iterdir() if ".tmp-" in p.name]
    assert leftovers, "expected the killed run's temporary folder"
    code = ("import sys; from hsea_analysis.report.publish import Staging; "
            "Staging(sys.argv[1], quiet=True).recover()")
    subprocess.run([sys.executable, "-c", code, str(out)], check=True,
                   env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert [p for p in out.parent.iterdir() if ".tmp-" in p.name] == []
