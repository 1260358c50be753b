"""Same bits whether numba compiles the kernels in this process or loads them from its disk cache."""

import os
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest

import hsea_analysis
from hsea_analysis.sim import kernel as K
from hsea_analysis.sim import kernel_soa as KS

from _determinism import RECORD_ENV, lines, recorded, store

ROOT = Path(hsea_analysis.__file__).resolve().parent.parent

TESTS = Path(__file__).resolve().parent
# the sweeps (tests/_determinism.py) in a fresh process, one metric per line
_SCRIPT = (f"import sys; sys.path.insert(0, {str(TESTS)!r}); from _determinism import lines; "
           "print(chr(10).join(lines()))")


def _run(cache_dir: Path) -> str:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache_dir), "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-c", _SCRIPT], env=env, capture_output=True,
                       text=True, timeout=900, check=False)
    assert r.returncode == 0, r.stderr[-3000:]
    return r.stdout


def _run_here() -> tuple[str, bool]:
    """The sweeps in this process, and whether their kernels were loaded from numba's disk
    cache (the session's: written by the kernel warm-up, an earlier run or this one) rather
    than compiled here."""
    before = {k: sum(k.stats.cache_misses.values()) for k in (K.batch, KS.batch_soa)}
    out = "".join(line + "\n" for line in lines())
    loaded = all(sum(k.stats.cache_hits.values()) > 0 and
                 sum(k.stats.cache_misses.values()) == before[k] == 0 for k in before)
    return out, loaded


@pytest.mark.slow
def test_first_run_compiling_equals_run_from_numba_cache(tmp_path):
    """The first run (a process that compiled every kernel itself: numba's cache was empty)
    and a run from a disk cache give bit-identical sweep metrics.

    The first run is the kernel warm-up's when it compiled them (a fresh checkout under
    xdist), or the record of an earlier session's first run made for exactly the kernels now
    in numba's cache (tests/_determinism.py), else a fresh process with an empty private
    cache (which is then recorded for the next session).  The
    run from a cache is this process's, when numba loaded its kernels from the session's
    cache, else a second process loading the cache the first one wrote.  This process runs
    numba on one thread under xdist, a fresh process on every CPU: the sampled batch's blocks
    of runs differ, its metrics may not."""
    cache = tmp_path / "numba_cache"
    first = recorded()
    compiled_now = first is None
    if compiled_now:
        first = _run(cache)
        assert any(cache.rglob("*.nbi")), "the first run wrote no numba cache; nothing tested"
    second, loaded = _run_here()
    if not loaded:  # compiled here (no usable cache in this session): load a written cache
        if not any(cache.rglob("*.nbi")):
            _run(cache)
        assert any(cache.rglob("*.nbi")), "no numba cache was written; nothing was tested"
        second = _run(cache)
    lines_ = first.splitlines()
    assert len(lines_) == 3 * (len(K.METRIC_NAMES) + 1)
    diff = [(a.split()[:3], i) for i, (a, b) in enumerate(zip(lines_, second.splitlines()))
            if a != b]
    where = ("" if compiled_now else f" (the first run is the record in {os.environ[RECORD_ENV]}"
             ": if that record is wrong, `pytest --cache-clear` drops it)")
    assert first == second, f"metrics differ between compiled and cached kernels{where}: {diff}"
    if loaded and compiled_now:  # the kernels this process loaded reproduce a compiling
        store(first)  # process's run: the record of the next session


def _refcount_ops(dispatcher) -> int:
    """Lines of the compiled IR that define, call or inline numba's reference counting."""
    ir = "".join(dispatcher.inspect_llvm().values())
    return sum(1 for line in ir.splitlines() if "NRT_incref" in line or "NRT_decref" in line
               or "atomicrmw" in line)


def test_private_nrt_option_still_removes_reference_counting():
    """``_nrt=False`` (a private numba option the time loops rely on for speed) is still
    accepted and still removes the reference counting of array views: a loop passing views to
    a callee counts references when compiled by default, and not at all with the option."""
    for loop in (K._run_loop, KS._soa_loop):
        assert loop.targetoptions.get("_nrt") is False, loop.__name__

    @numba.njit
    def first(a):
        return a[0]

    def body(x):
        s = 0.0
        for i in range(3):
            s += first(x[i:])
        return s

    default, without = numba.njit(body), numba.njit(_nrt=False)(body)
    x = np.arange(4.0)
    assert default(x) == without(x) == 3.0
    assert _refcount_ops(default) > 0, "numba no longer counts references here: update the test"
    assert _refcount_ops(without) == 0, ("numba ignores _nrt=False now: _run_loop and _soa_loop "
                                        "count references again (about half their speed)")
