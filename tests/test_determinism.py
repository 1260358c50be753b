"""Same bits whether numba compiles the kernels in this process or loads them from its disk cache."""

import contextlib
import io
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

ROOT = Path(hsea_analysis.__file__).resolve().parent.parent

# The simulator paths of the report's sweeps: sampled batches go through batch_soa (the kernel
# whose fastmath made the first build differ), continuous ones through batch; every metric is
# printed as the hex of its float64 bits, so that any difference in the last bit shows.
_SCRIPT = r"""
import numpy as np
from hsea_analysis.params import paper_params
from hsea_analysis.sim import simulate_batch
p = paper_params()
D = np.logspace(-9, -4, 41)
for ctrl, scen, kw in (("C2", "adaptive", {}), ("C4", "rigid", {}),
                       ("C1", "rigid", {"continuous": True, "t_final": 0.5})):
    b = simulate_batch(p, ctrl, scen, values={"D_p": D[::4] if kw else D}, **kw)
    assert np.isfinite(b.metrics["rms_E"]).all()
    for name in sorted(b.metrics):
        print(ctrl, scen, name, b.metrics[name].tobytes().hex())
    print(ctrl, scen, "status", b.status.tolist())
"""


def _run(cache_dir: Path) -> str:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache_dir), "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-c", _SCRIPT], env=env, capture_output=True,
                       text=True, timeout=900, check=False)
    assert r.returncode == 0, r.stderr[-3000:]
    return r.stdout


def _run_here() -> tuple[str, bool]:
    """The script in this process, and whether both batch kernels were loaded from numba's
    disk cache (the session's: written by the kernel warm-up, an earlier run or this one)
    rather than compiled here."""
    before = {k: sum(k.stats.cache_misses.values()) for k in (K.batch, KS.batch_soa)}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(_SCRIPT, "<determinism script>", "exec"), {})
    loaded = all(sum(k.stats.cache_hits.values()) > 0 and
                 sum(k.stats.cache_misses.values()) == before[k] == 0 for k in before)
    return out.getvalue(), loaded


@pytest.mark.slow
def test_first_run_compiling_equals_run_from_numba_cache(tmp_path):
    """The first run (a fresh process with an empty numba cache: every kernel compiled
    in-process) and a run from a disk cache (this process's kernels, when numba loaded them
    from the session's cache; otherwise a second process loading the cache the first one
    wrote) give bit-identical sweep metrics.  This process runs numba on one thread under
    xdist, the first run on every CPU: the sampled batch's blocks of runs differ, its metrics
    may not."""
    cache = tmp_path / "numba_cache"
    first = _run(cache)
    assert any(cache.rglob("*.nbi")), "the first run wrote no numba cache; nothing was tested"
    second, loaded = _run_here()
    if not loaded:  # compiled here (no usable cache in this session): load the first's cache
        second = _run(cache)
    lines = first.splitlines()
    assert len(lines) == 3 * (len(K.METRIC_NAMES) + 1)
    diff = [(a.split()[:3], i) for i, (a, b) in enumerate(zip(lines, second.splitlines()))
            if a != b]
    assert first == second, f"metrics differ between compiled and cached kernels: {diff}"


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
