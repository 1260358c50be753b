"""The sweeps of the determinism check (tests/test_determinism.py), as text lines.

The simulator paths of the report's sweeps: sampled batches go through ``batch_soa`` (the
kernel whose fastmath once made the first build differ), continuous ones through ``batch``;
every metric is written as the hex of its float64 bits, so that any difference in the last bit
shows.

The kernel warm-up (tests/_warm_kernels.py) writes the lines of its part's sweeps to
``$HSEA_TEST_COMPILED_RUN/part<N>.txt`` when it compiled that part's kernels itself (a fresh
checkout: numba's cache was empty): that is the determinism check's first run, compiled
in-process, so the test does not compile every kernel a second time.
"""

from __future__ import annotations

import os
from pathlib import Path

#: (controller, scenario, simulate_batch keywords) of each sweep
SWEEPS = (("C2", "adaptive", {}), ("C4", "rigid", {}),
          ("C1", "rigid", {"continuous": True, "t_final": 0.5}))
#: the sweeps of each warm-up part: 0 the continuous loop, 1 the sampled batch
PART_SWEEPS = ((2,), (0, 1))
#: the numba modules each part's sweeps run (all their kernels compiled in the part's process)
PART_MODULES = (("hsea_analysis.sim.kernel",), ("hsea_analysis.sim.kernel_soa",))
RECORD_ENV = "HSEA_TEST_COMPILED_RUN"


def lines(which=range(len(SWEEPS))) -> list[str]:
    """The metric lines of the sweeps ``which`` (indices into :data:`SWEEPS`), in order."""
    import numpy as np

    from hsea_analysis.params import paper_params
    from hsea_analysis.sim import simulate_batch

    p = paper_params()
    D = np.logspace(-9, -4, 41)
    out = []
    for i in which:
        ctrl, scen, kw = SWEEPS[i]
        b = simulate_batch(p, ctrl, scen, values={"D_p": D[::4] if kw else D}, **kw)
        assert np.isfinite(b.metrics["rms_E"]).all()
        out += [f"{ctrl} {scen} {name} {b.metrics[name].tobytes().hex()}"
                for name in sorted(b.metrics)]
        out.append(f"{ctrl} {scen} status {b.status.tolist()}")
    return out


def _dispatchers(modules):
    import importlib

    from numba.core.registry import CPUDispatcher

    for mod in modules:
        for obj in vars(importlib.import_module(mod)).values():
            if isinstance(obj, CPUDispatcher):
                yield obj


def compiled_here(modules) -> bool:
    """Whether every kernel of ``modules`` this process ran was compiled here: none loaded
    from numba's disk cache, at least one compiled."""
    hits = misses = 0
    for d in _dispatchers(modules):
        hits += sum(d.stats.cache_hits.values())
        misses += sum(d.stats.cache_misses.values())
    return hits == 0 and misses > 0


def record(part: int) -> None:
    """In a warm-up part: write its sweeps' lines when it compiled its kernels itself."""
    folder = os.environ.get(RECORD_ENV)
    if not folder or not compiled_here(PART_MODULES[part]):
        return
    text = "\n".join(lines(PART_SWEEPS[part])) + "\n"
    if not compiled_here(PART_MODULES[part]):  # the sweeps loaded another kernel
        return
    path = Path(folder) / f"part{part}.txt"
    tmp = path.with_suffix(".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)


def recorded() -> str | None:
    """The warm-up's first run of every sweep, in :data:`SWEEPS` order, when both parts
    compiled their kernels; else None."""
    folder = os.environ.get(RECORD_ENV)
    if not folder:
        return None
    parts = [Path(folder) / f"part{i}.txt" for i in range(len(PART_SWEEPS))]
    if not all(p.exists() for p in parts):
        return None
    by_sweep = {}
    for which, path in zip(PART_SWEEPS, parts):
        got = path.read_text(encoding="utf-8").splitlines()
        per = len(got) // len(which)
        for k, i in enumerate(which):
            by_sweep[i] = got[k * per:(k + 1) * per]
    return "".join(line + "\n" for i in range(len(SWEEPS)) for line in by_sweep[i])
