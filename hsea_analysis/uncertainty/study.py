"""The uncertainty study: chunks of samples evaluated through an executor, reduced as they finish.

A study is a :class:`Spec` (the parameter file, its ``[uncertainty]`` declarations, the seed and
the claims judged) and a number of samples ``N``.  Samples ``[0, N)`` are split into chunks;
each chunk is evaluated by :func:`evaluate_chunk` (design rows -> parameter sets -> every
claim's criterion and quantity) wherever the executor runs it, and reduced by
:class:`~.reduce.Reducer` in the parent.  A chunk's result depends only on the spec and its
global sample indices, so the executor, the worker count and the chunk size cannot change the
result.  With a ``store`` (the report's signed cache, :class:`ChunkStore`), every finished
chunk is saved, and a study interrupted and started again computes only the missing ones.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass

import numpy as np

from .claims import judge_rows, study_claims
from .design import design_rows, row_params, rows_per_sample
from .executors import run_chunks
from .reduce import Reducer

__all__ = ["DEFAULT_CHUNK", "REPORT_CLAIMS", "REPORT_SAMPLES", "REPORT_SEED", "ChunkResult",
           "ChunkStore", "Spec", "StudyResult", "analyse", "chunks_of", "evaluate_chunk",
           "run_study"]

DEFAULT_CHUNK = 16
"""Samples per chunk (each sample is D + 2 evaluations)."""
REPORT_SAMPLES = 256
"""Samples of the report's study (x (D + 2) evaluations; the `uncertainty` command runs more):
256 samples of the paper's 8 parameters (2560 evaluations of the five report claims, about
5 ms each with the batched full-order loops, one BLAS thread, and the rows whose loops equal
row A's computed once) keep the stage near 13 s of CPU (measured; see the notes of issue 15
and of round 5)."""
REPORT_SEED = 20240615
"""Seed of the report's study."""
REPORT_CLAIMS = ("c1-sampled", "estimates-converge", "c1-continuous", "c2-sampled",
                 "ideal-margins")
"""Claims the report's study judges: ``pid-works`` (six runs per evaluation) is left to the
``uncertainty`` command to keep the cold report within its budget."""


@dataclass(frozen=True)
class Spec:
    """What a study evaluates: parameters, declared uncertainty, seed, claims (names)."""

    params: object
    uncertain: tuple
    seed: int
    claims: tuple

    def digest(self) -> str:
        """sha256 of everything a chunk's result depends on (besides the code)."""
        import dataclasses

        data = {"params": self.params.as_dict(),
                "reading": dataclasses.asdict(self.params.reading),
                "uncertain": [u.as_dict() for u in self.uncertain], "seed": self.seed,
                "claims": list(self.claims)}
        text = json.dumps(data, sort_keys=True, default=repr)
        return hashlib.sha256(text.encode()).hexdigest()


@dataclass
class ChunkResult:
    """One chunk's per-sample results (samples ``start .. stop - 1``, every Saltelli row).

    ``holds`` and ``q`` have shape ``(n, D + 2, C)``, ``feasible`` ``(n, D + 2)``, ``values``
    ``(n, D)`` (the study point ``A`` of each sample, SI).
    """

    start: int
    stop: int
    holds: np.ndarray
    q: np.ndarray
    feasible: np.ndarray
    values: np.ndarray


def evaluate_chunk(spec: Spec, start: int, stop: int) -> ChunkResult:
    """Evaluate every row of samples ``start .. stop - 1`` (runs wherever the executor puts it).

    BLAS runs on one thread here, whatever the executor: the batched matrix exponentials and
    eigenvalues of small loops gain nothing from threads, which under load cost up to ten
    times the CPU time (measured; see the notes of issue 15), and every executor then computes
    the same numbers the same way.
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _evaluate_chunk(spec, start, stop)


def _evaluate_chunk(spec: Spec, start: int, stop: int) -> ChunkResult:
    D = len(spec.uncertain)
    R = rows_per_sample(D)
    claims = study_claims(spec.claims)
    rows = design_rows(D, spec.seed, start, stop)
    plist, vals = row_params(spec.params, spec.uncertain, rows)
    holds, q = judge_rows(claims, plist)
    n = stop - start
    feas = np.array([p is not None for p in plist]).reshape(n, R)
    return ChunkResult(start, stop, holds.reshape(n, R, len(claims)),
                       q.reshape(n, R, len(claims)), feas, vals.reshape(n, R, D)[:, 0, :])


def chunks_of(n: int, size: int) -> list:
    """``[(start, stop)]`` covering ``[0, n)`` in chunks of ``size``."""
    if size < 1:
        raise ValueError(f"chunk size must be at least 1; got {size}")
    return [(a, min(n, a + size)) for a in range(0, n, size)]


class ChunkStore:
    """Chunk results in a signed cache (:class:`hsea_analysis.report.cache.Cache`), for resuming.

    Parameters
    ----------
    cache : Cache
        Any object with the report cache's ``key``, ``get`` and ``put``.
    spec : Spec
    code : str
        Fingerprint of the code that evaluates a chunk (the report's module source hash).
    """

    def __init__(self, cache, spec: Spec, code: str):
        self.cache, self.base = cache, (spec.digest(), code)

    def _key(self, a: int, b: int) -> str:
        return self.cache.key("uncertainty-chunk", *self.base, str(a), str(b))

    def get(self, a: int, b: int):
        """The stored result of chunk ``[a, b)`` or None."""
        ok, val = self.cache.get(self._key(a, b), kind="uncertainty",
                                 expect=lambda v: None if isinstance(v, ChunkResult) and (
                                     v.start, v.stop) == (a, b) else "not this chunk")
        return val if ok else None

    def put(self, res: ChunkResult) -> None:
        """Store a finished chunk."""
        self.cache.put(self._key(res.start, res.stop), res, kind="uncertainty")


@dataclass
class StudyResult:
    """The reduced study: :meth:`summary` for summary.json, plus the scatter data."""

    spec: Spec
    n: int
    executor: str
    claims: list
    scatter: dict
    infeasible: int
    seconds: float
    resumed: int
    note: str = ""

    def summary(self) -> dict:
        """summary.json ``uncertainty``: samples, seed, executor, parameters, claims.

        No wall time, worker count or host in it (summary.json stays byte-identical)."""
        return {"samples": self.n, "seed": self.spec.seed, "executor": self.executor,
                "evaluations_per_sample": rows_per_sample(len(self.spec.uncertain)),
                "infeasible": self.infeasible,
                "probability_interval": "Wilson score, 95 %",
                "sensitivity_method": "Sobol' S1 (Saltelli 2010) and ST (Jansen), SALib "
                                      "analyze.sobol on Saltelli rows of one scrambled Sobol' "
                                      "sequence",
                "parameters": [u.as_dict() for u in self.spec.uncertain],
                "claims": self.claims, **({"note": self.note} if self.note else {})}

    def checks(self) -> list:
        """No check of its own: the probabilities are shown with the claims, not verdicts."""
        return []


def run_study(spec: Spec, n: int, *, chunk: int = DEFAULT_CHUNK, executor: str = "serial",
              workers: int | None = None, dask: str | None = None, store=None,
              progress=None, label: str | None = None) -> StudyResult:
    """Run the study of ``n`` samples.

    Parameters
    ----------
    spec : Spec
    n : int
        Samples (each ``D + 2`` evaluations).
    chunk : int
        Samples per chunk.
    executor : {"serial", "local", "dask"}
        In this process; a local process pool; a Dask cluster at ``dask`` (``"local"`` for a
        ``LocalCluster``, else a scheduler address ``tcp://HOST:PORT``).
    workers : int, optional
        Processes of the pool or the LocalCluster (default: the machine's cores).
    store : ChunkStore, optional
        Finished chunks are read from and written to it (resume after an interruption).
    progress : callable, optional
        ``progress(done_samples, n)`` after each finished chunk.
    label : str, optional
        The ``executor`` written in the summary (default: the executor's name); the report
        fixes it so that summary.json does not depend on how it was computed.
    """
    if not isinstance(n, int) or n < 2:
        raise ValueError(f"a study needs at least 2 samples; got {n!r}")
    t0 = time.perf_counter()
    claims = study_claims(spec.claims)
    D = len(spec.uncertain)
    red = Reducer(n, D, len(claims))
    todo, resumed = [], 0
    for a, b in chunks_of(n, chunk):
        got = store.get(a, b) if store is not None else None
        if got is not None:
            red.add(got)
            resumed += b - a
        else:
            todo.append((a, b))
    done = [resumed]
    if progress is not None:
        progress(done[0], n)

    def finished(res: ChunkResult) -> None:
        if store is not None:
            store.put(res)
        red.add(res)
        done[0] += res.stop - res.start
        if progress is not None:
            progress(done[0], n)

    run_chunks(evaluate_chunk, spec, todo, executor=executor, workers=workers, dask=dask,
               on_result=finished)
    if not red.complete:
        raise RuntimeError("the study ended with samples missing (a chunk was lost)")
    names = [u.key for u in spec.uncertain]
    out = []
    for c, claim in enumerate(claims):
        r = red.claim(c, names, spec.seed + 1)
        for cid in claim.claims:
            out.append({"id": cid, "criterion": claim.criterion, "quantity": claim.quantity,
                        **r})
    sc = {"parameters": names, "values": red.sc_values.tolist(),
          "holds": {cl.criterion: red.sc_holds[:, c].tolist() for c, cl in enumerate(claims)},
          "feasible": red.sc_feasible.tolist()}
    return StudyResult(spec, n, label or executor, out, sc, n - red.feasible,
                       time.perf_counter() - t0, resumed)


def analyse(params) -> StudyResult:
    """The report's study (stage ``uncertainty``): :data:`REPORT_SAMPLES` samples in process.

    A file without ``[uncertainty]``, or whose inherited declarations no longer fit it, gives
    a study of 0 samples whose ``note`` says why (the rest of the report is unaffected)."""
    from ..params import ParameterError

    try:
        uncertain = params.uncertainties()
        note = "" if uncertain else "the parameter file declares no [uncertainty] section"
    except ParameterError as exc:
        uncertain, note = (), str(exc)
    spec = Spec(params, uncertain, REPORT_SEED, REPORT_CLAIMS)
    if note:
        return StudyResult(spec, 0, "local", [], {"parameters": [], "values": [], "holds": {},
                                                  "feasible": []}, 0, 0.0, 0, note)
    return run_study(spec, REPORT_SAMPLES, executor="serial", label="local")
