"""The sweeps of the determinism check (tests/test_determinism.py), as text lines.

The simulator paths of the report's sweeps: sampled batches go through ``batch_soa`` (the
kernel whose fastmath once made the first build differ), continuous ones through ``batch``;
every metric is written as the hex of its float64 bits, so that any difference in the last bit
shows.

The kernel warm-up (tests/_warm_kernels.py) writes the lines of its part's sweeps to
``$HSEA_TEST_COMPILED_RUN/part<N>.txt`` when it compiled every kernel of that part's module itself
(a fresh checkout, or an edit that made numba recompile them; :func:`compiled_here`): that is
the determinism check's first run, compiled in-process, so the test does not compile every
kernel a second time.  The folder
is pytest's cache (``.pytest_cache``), so a record outlives its session: it holds the
:func:`part_key` of the code files the compiling process wrote, and is read only while numba's
cache still holds those files unchanged (and the sweeps' inputs are unchanged): a later
session's run loads the code whose compiling run was recorded.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from functools import lru_cache
from pathlib import Path

#: (controller, scenario, simulate_batch keywords) of each sweep
SWEEPS = (("C2", "adaptive", {}), ("C4", "rigid", {}),
          ("C1", "rigid", {"continuous": True, "t_final": 0.5}))
#: the sweeps of each warm-up part: 0 the continuous loop, 1 the sampled batch
PART_SWEEPS = ((2,), (0, 1))
#: the numba modules each part's sweeps run (all their kernels compiled in the part's process)
PART_MODULES = (("hsea_analysis.sim.kernel",), ("hsea_analysis.sim.kernel_soa",))
#: the kernel each part's sweeps call (numba caches a kernel with the code of every function
#: it calls: the loop, the laws, the plant, the d1 table)
PART_ENTRIES = (("hsea_analysis.sim.kernel", "batch"), ("hsea_analysis.sim.kernel_soa", "batch_soa"))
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
    """The numba kernels defined in ``modules`` (not those they import)."""
    import importlib

    from numba.core.registry import CPUDispatcher

    for mod in modules:
        for obj in vars(importlib.import_module(mod)).values():
            if isinstance(obj, CPUDispatcher) and obj.py_func.__module__ in modules:
                yield obj


def compiled_here(modules) -> bool:
    """Whether every kernel defined in ``modules`` that this process ran was compiled here:
    none loaded from numba's disk cache, at least one compiled.

    Helpers of other modules that they call without inlining (model/plant.py's d1 table and
    plant constants) are not counted: the two warm-up parts share them, and whichever part
    reaches one second loads the first one's (seen on a fresh clone in CI: the continuous
    part loaded the sampled part's d1 table and recorded nothing).  The part that compiled a
    helper runs it in its own first run (both parts' sweeps call the d1 table)."""
    hits = misses = 0
    for d in _dispatchers(modules):
        hits += sum(d.stats.cache_hits.values())
        misses += sum(d.stats.cache_misses.values())
    return hits == 0 and misses > 0


@lru_cache(maxsize=None)
def _sources_digest() -> str:
    """sha256 of the sources of what :func:`lines` calls (the import closure of ``sim.run``
    and ``params``, paper.toml, this file), the versions of Python, numpy, numba and llvmlite
    and the host CPU (name and features); once per process."""
    import llvmlite
    import numba
    import numpy as np
    from llvmlite import binding

    from hsea_analysis._sources import module_source_hash, source_file

    h = hashlib.sha256()
    h.update(module_source_hash("hsea_analysis.sim.run", "hsea_analysis.params",
                                parents=False).encode())
    h.update((source_file("hsea_analysis.params").parent.parent / "paper.toml").read_bytes())
    h.update(Path(__file__).read_bytes())
    # numba keeps its cache across an llvmlite upgrade, and a folder copied to another CPU
    # loads the code of another file: both would make a record of other code
    h.update(f"{sys.version} {np.__version__} {numba.__version__} {llvmlite.__version__} "
             f"{binding.get_host_cpu_name()} {binding.get_host_cpu_features().flatten()}"
             .encode())
    return h.hexdigest()


def part_key(part: int) -> dict | None:
    """What part ``part``'s sweep lines depend on: the sha256 of numba's code files (``.nbc``,
    one per compiled signature) of the kernel its sweeps call (:data:`PART_ENTRIES`; another
    kernel compiled on its own, say by a test of a law, does not matter), and
    :func:`_sources_digest`.  None while that kernel has no code file."""
    import importlib

    mod, name = PART_ENTRIES[part]
    cache_file = getattr(getattr(importlib.import_module(mod), name)._cache, "_cache_file",
                         None)  # numba's internals
    index = None if cache_file is None else Path(cache_file._index_path)
    if index is None or not index.exists():
        return None
    code = {path.name: hashlib.sha256(path.read_bytes()).hexdigest()
            for path in index.parent.glob(index.stem + ".*.nbc")}
    if not code:
        return None
    return {"sources": _sources_digest(), "code": dict(sorted(code.items()))}


def _holds(key: dict, part: int) -> bool:
    """Whether the kernels a record was made with are still those in numba's cache: the same
    sources, and every code file it names unchanged (code compiled since for other signatures,
    by other tests of the session, is added beside them and does not matter)."""
    now = part_key(part)
    return (now is not None and key.get("sources") == now["sources"] and
            all(now["code"].get(name) == digest for name, digest in key["code"].items()))


def _write(part: int, key: dict, text: str) -> None:
    path = Path(os.environ[RECORD_ENV]) / f"part{part}.txt"
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    tmp.write_text(f"{json.dumps(key)}\n{text}", encoding="utf-8")
    tmp.replace(path)


def store(first: str) -> None:
    """Keep ``first``, the sweeps' lines of a process that compiled the kernels (the
    determinism test's own first run, in a fresh process), as each part's record for the
    kernels now in numba's cache, which this process has just been shown to reproduce it."""
    if not os.environ.get(RECORD_ENV):
        return
    got = first.splitlines()
    per = len(got) // len(SWEEPS)
    for part, which in enumerate(PART_SWEEPS):
        key = part_key(part)
        if key is not None:
            _write(part, key, "".join(line + "\n" for i in which
                                      for line in got[i * per:(i + 1) * per]))


def record(part: int) -> None:
    """In a warm-up part: write its sweeps' lines, after the key of the cache files it wrote,
    when it compiled its kernels itself."""
    folder = os.environ.get(RECORD_ENV)
    if not folder or not compiled_here(PART_MODULES[part]):
        return
    text = "\n".join(lines(PART_SWEEPS[part])) + "\n"
    key = part_key(part)
    if key is None or not compiled_here(PART_MODULES[part]):  # the sweeps loaded a kernel
        return
    _write(part, key, text)


def recorded() -> str | None:
    """The first run of every sweep, in :data:`SWEEPS` order, when a warm-up part (of this
    session or an earlier one) recorded each part's sweeps from exactly the kernels now in
    numba's cache (:func:`part_key`); else None."""
    folder = os.environ.get(RECORD_ENV)
    if not folder:
        return None
    parts = [Path(folder) / f"part{i}.txt" for i in range(len(PART_SWEEPS))]
    if not all(p.exists() for p in parts):
        return None
    by_sweep = {}
    for part, (which, path) in enumerate(zip(PART_SWEEPS, parts)):
        key, *got = path.read_text(encoding="utf-8").splitlines()
        try:
            key = json.loads(key)
        except ValueError:  # a record of an older format
            return None
        if not isinstance(key, dict) or not _holds(key, part):  # recompiled since, or the
            return None  # sweeps' inputs changed
        per = len(got) // len(which)
        for k, i in enumerate(which):
            by_sweep[i] = got[k * per:(k + 1) * per]
    return "".join(line + "\n" for i in range(len(SWEEPS)) for line in by_sweep[i])
