"""Compile (or load) the package's numba kernels once, before a parallel test session starts.

    python tests/_warm_kernels.py PART      (PART = 0 or 1; the two parts share no kernel)

conftest.py runs both parts at once, in two processes, before the xdist workers start.  On a
fresh checkout numba's disk cache (the in-tree ``__pycache__``) is empty, and every process that
reaches a kernel first compiles it: the workers, the background report builder's stage children,
all at the same time (the continuous loop alone takes ~15 s of CPU to compile, the sampled batch
~11 s).  After this every process loads them from the cache.  With a warm cache each part only
loads its kernels (about a second).  The calls are the package's own entry points with tiny
runs, so the kernels compiled are exactly those (and with the types) the analyses use.
When a part compiled its kernels (not loaded them), it also runs its sweeps of the determinism
check (tests/_determinism.py), whose first run must be a process that compiled them.
"""

from __future__ import annotations

import sys


def _continuous() -> None:
    """The single-run loop, its parallel batch and the logged batch (one shared ``_run_loop``)."""
    import numpy as np

    from hsea_analysis.params import paper_params
    from hsea_analysis.sim import run_custom, scenario_setup, simulate, simulate_batch

    p = paper_params()
    simulate_batch(p, "C1", "rigid", values={"D_p": np.array([1e-8, 2e-8])}, continuous=True,
                   t_final=0.01)
    simulate(p, "C2", "rigid", t_final=0.01, on_failure="flag")
    P, X0 = scenario_setup(p, "rigid")
    run_custom(p, "C2", np.stack([P, P]), X0, t_final=np.array([0.01, 0.02]), continuous=False)


def _sampled() -> None:
    """The sampled-data batch (structure of arrays), the reference samples and the rational
    frequency-response kernel."""
    import numpy as np

    from hsea_analysis.linear.systems import _rational_jw
    from hsea_analysis.model.reference import reference_samples
    from hsea_analysis.params import paper_params
    from hsea_analysis.sim import scenario_setup, simulate_batch

    p = paper_params()
    simulate_batch(p, "C2", "adaptive", values={"D_p": np.array([1e-8, 2e-8])}, t_final=0.01)
    P, _ = scenario_setup(p, "rigid")
    reference_samples(np.linspace(0.0, 0.01, 3), P)
    _rational_jw(np.ones((1, 2)), np.ones((1, 3)), np.ones((1, 2)), np.zeros(1), True)


PARTS = (_continuous, _sampled)
#: the kernels each part compiles or loads (tests/test_warm_kernels.py checks them)
KERNELS = (("hsea_analysis.sim.kernel", ("run", "batch", "batch_log")),
           ("hsea_analysis.sim.kernel_soa", ("batch_soa",)),
           ("hsea_analysis.model.reference", ("reference_samples",)),
           ("hsea_analysis.linear.systems", ("_rational_jw_kernel",)))


def compiled() -> list[str]:
    """``module.function`` of each kernel of :data:`KERNELS` with a signature in this process."""
    import importlib

    return [f"{mod}.{fn}" for mod, fns in KERNELS for fn in fns
            if getattr(importlib.import_module(mod), fn).signatures]


if __name__ == "__main__":
    part = int(sys.argv[1])
    PARTS[part]()
    print("\n".join(compiled()))
    from _determinism import record

    record(part)  # the determinism check's first run, when this part compiled its kernels
