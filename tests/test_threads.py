"""Threads: the report's forked stage children share the CPUs instead of each filling them, and
the numbers do not depend on how many threads computed them."""

from __future__ import annotations

import multiprocessing as mp

import numba
import numpy as np
import pytest
from threadpoolctl import threadpool_info

from hsea_analysis._threads import limit_threads
from hsea_analysis.params import paper_params
from hsea_analysis.report import stages
from hsea_analysis.uncertainty.executors import one_thread
from hsea_analysis.report.cache import Cache
from hsea_analysis.report.progress import Progress
from hsea_analysis.sim import simulate_batch


def _limits_in_child(conn, n):
    if n is None:
        one_thread()  # the uncertainty study's worker initialiser
    else:
        limit_threads(n)
    conn.send((numba.get_num_threads(),
               sorted({p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"})))


@pytest.mark.parametrize("n", [1, None], ids=["limit_threads(1)", "uncertainty-one_thread"])
def test_limit_threads_sets_numba_and_blas(n):
    """In a fresh child (so that this process keeps its own settings): one thread each, from
    the report's limit and from the uncertainty workers' initialiser alike."""
    recv, send = mp.get_context("fork").Pipe(duplex=False)
    proc = mp.get_context("fork").Process(target=_limits_in_child, args=(send, n))
    proc.start()
    numba_threads, blas = recv.recv()
    proc.join(timeout=60)
    assert proc.exitcode == 0
    assert numba_threads == 1
    assert blas == [1], blas  # numpy's BLAS is found and limited


def test_children_get_the_cpus_divided_by_the_children_running_at_once(tmp_path, monkeypatch):
    """Every child is told cpu_count // (children at once); the recording stand-in raises, so
    no stage is computed (the parent only logs a failed child during a prefetch)."""
    seen = tmp_path / "threads"

    def record(n):
        with open(seen, "a", encoding="utf-8") as f:
            f.write(f"{n}\n")
        raise RuntimeError("stop before computing")

    monkeypatch.setattr(stages, "limit_threads", record)
    monkeypatch.setattr(stages.os, "cpu_count", lambda: 6)
    ctx = stages.Context(paper_params(), Cache(tmp_path / "cache"), Progress(quiet=True))
    todo = ctx.missing()
    chains = stages._chains(todo)
    assert len(chains) >= 2  # every stage is missing from the new cache
    stages.prefetch(ctx, 2)
    got = seen.read_text().split()
    assert got == ["3"] * len(chains)  # 6 CPUs / 2 children at once
    assert ctx.missing() == todo       # nothing was computed
    seen.unlink()
    stages.prefetch(ctx, 1)
    assert seen.read_text().split() == ["6"] * len(chains)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="numba has one thread here")
def test_batch_metrics_do_not_depend_on_numba_threads():
    """The parallel sweep (sampled and continuous kernels) on 1 and 2 threads: the same bits."""
    p = paper_params()
    D = np.logspace(-9, -4, 9)
    before = numba.get_num_threads()
    out = {}
    try:
        for n in (1, 2):
            numba.set_num_threads(n)
            out[n] = [simulate_batch(p, ctrl, scen, values={"D_p": D}, **kw) for ctrl, scen, kw in
                      (("C2", "adaptive", {}),
                       ("C1", "rigid", {"continuous": True, "t_final": 0.3}))]
    finally:
        numba.set_num_threads(before)
    for a, b in zip(out[1], out[2]):
        assert a.status.tolist() == b.status.tolist()
        assert sorted(a.metrics) == sorted(b.metrics)
        for name in a.metrics:
            np.testing.assert_array_equal(a.metrics[name], b.metrics[name], err_msg=name)
