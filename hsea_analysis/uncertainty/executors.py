"""Where the chunks run: in process, a local process pool, or a Dask cluster.

Every worker runs its kernel on one thread (numba's threads, and the BLAS threads of the
processes this module starts, set to 1), so adding workers is what scales.  Results reach
``on_result`` in the order chunks finish; the reduction does not depend on that order.  On
Dask, a chunk whose worker is lost is recomputed by the scheduler on another worker (its
result reaches ``on_result`` once: a future has one result), and a chunk whose task raised
is retried (``retries``) before the study fails.
"""

from __future__ import annotations

import os
from collections.abc import Callable

from .._threads import limit_threads

__all__ = ["EXECUTORS", "ONE_THREAD_ENV", "one_thread", "run_chunks"]

EXECUTORS = ("serial", "local", "dask")
"""Executor names of :func:`run_chunks`."""
ONE_THREAD_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
                  "MKL_NUM_THREADS": "1"}
"""Environment of the worker processes started here: one thread each."""
_RETRIES = 3
#: imported by the local pool's fork server before it forks the workers
_STUDY_MODULE = "hsea_analysis.uncertainty.study"


def one_thread() -> None:
    """One numba and one BLAS thread in this process (the workers' initialiser):
    :func:`hsea_analysis._threads.limit_threads` with 1."""
    limit_threads(1)


def _pool(fn, spec, chunks, workers, on_result):
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    saved = {k: os.environ.get(k) for k in ONE_THREAD_ENV}
    os.environ.update(ONE_THREAD_ENV)  # inherited by the server the workers are forked from
    # a fork server (a fresh single-threaded process, started once, that has imported the
    # study's modules) forks each worker: they share its imports instead of each spawning an
    # interpreter and importing them again; fork-safe, unlike forking this process
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload([_STUDY_MODULE])
    try:
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                                 initializer=one_thread) as ex:
            futs = [ex.submit(fn, spec, a, b) for a, b in chunks]
            try:
                for f in as_completed(futs):
                    on_result(f.result())
            except BaseException:
                for f in futs:
                    f.cancel()
                raise
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _dask(fn, spec, chunks, address, workers, on_result):
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if address == "local":
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, env=dict(ONE_THREAD_ENV))
        address = cluster.scheduler_address
    try:
        with Client(address, set_as_default=False) as client:
            client.run(one_thread)
            spec_f = client.scatter(spec, broadcast=True)
            futs = [client.submit(fn, spec_f, a, b, pure=False, retries=_RETRIES)
                    for a, b in chunks]
            try:
                for f in as_completed(futs, loop=client.loop):
                    on_result(f.result())
            finally:
                client.cancel(futs)
    finally:
        if cluster is not None:
            cluster.close()


def run_chunks(fn: Callable, spec, chunks, *, executor: str = "serial",
               workers: int | None = None, dask: str | None = None,
               on_result: Callable) -> None:
    """Evaluate ``fn(spec, start, stop)`` for every chunk; ``on_result(result)`` as each ends.

    Parameters
    ----------
    executor : {"serial", "local", "dask"}
    workers : int, optional
        Processes of the local pool or of a LocalCluster (default: ``os.cpu_count()``).
    dask : str, optional
        ``"local"`` (a LocalCluster) or a scheduler address, for ``executor = "dask"``.
    """
    if executor not in EXECUTORS:
        raise ValueError(f"executor must be one of {EXECUTORS}; got {executor!r}")
    if not chunks:
        return
    workers = workers or os.cpu_count() or 1
    if executor == "serial":
        for a, b in chunks:
            on_result(fn(spec, a, b))
    elif executor == "local":
        _pool(fn, spec, chunks, workers, on_result)
    else:
        if not dask:
            raise ValueError("executor 'dask' needs dask = 'local' or 'tcp://HOST:PORT'")
        _dask(fn, spec, chunks, dask, workers, on_result)
