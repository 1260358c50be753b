"""Thread limits of a process that shares the CPUs with others: numba's parallel loops and BLAS."""

from __future__ import annotations

__all__ = ["limit_threads"]


def limit_threads(n: int) -> None:
    """Run numba's parallel loops and the BLAS library on at most ``n`` threads in this process.

    For processes that share the CPUs: the report's forked stage children (``n`` is the CPUs
    divided by the children running at once, so that the threads of all of them do not
    outnumber the CPUs: the paper's report on 2 CPUs, 2 children, alternated runs: CPU time
    102 -> 91-97 s, wall time 125-152 -> 72-101 s on a loaded machine, 56 -> 51 s on an idle
    one) and the uncertainty study's workers (``n = 1``).  The results do not depend on it:
    each parallel iteration is independent (summary.json equal).  numba's count is capped at
    the ``NUMBA_NUM_THREADS`` the process started with.
    """
    import numba
    from threadpoolctl import threadpool_limits

    numba.set_num_threads(max(1, min(n, numba.config.NUMBA_NUM_THREADS)))
    threadpool_limits(limits=max(1, n))
