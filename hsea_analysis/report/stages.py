"""Running the analyses the report assembles: import, cache, progress, and failure policy.

Each analysis is one *stage*.  Its module may be absent from this version of the package
(``ModuleNotFoundError`` for that module itself): the stage is then *not available* and
its section says so.  A module that is present but fails to import or whose analysis
raises stops the whole run with :class:`ReportError`, so a broken analysis never yields a
half-true report.

Stages missing from the cache can be computed side by side in forked worker processes
(:func:`prefetch`); the workers hand their results over through the cache, under keys the
parent fixed at the start of the run.
"""

from __future__ import annotations

import importlib
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

from ..checks import Check
from .cache import Cache, module_source_hash, params_fingerprint, source_file
from .figures import figure_to_svg

__all__ = ["ReportError", "Outcome", "Context", "ANALYSES", "import_optional", "prefetch"]


class ReportError(RuntimeError):
    """An analysis that is part of this version failed; the message names it and why."""


@dataclass(frozen=True)
class _Analysis:
    name: str           # stage name and summary.json key
    module: str         # module holding the analysis
    call: str           # function to call
    plots: str          # module with figures(result), "" for none
    depends: tuple = ()  # stages whose results are passed on (keyword = stage name)


ANALYSES = {
    "ledger": _Analysis("ledger", "hsea_analysis.ledger", "run_checks", ""),
    "frequency": _Analysis("frequency", "hsea_analysis.frequency", "analyse",
                           "hsea_analysis.plots.frequency"),
    "simulation": _Analysis("simulation", "hsea_analysis.simulate", "analyse",
                            "hsea_analysis.plots.simulation"),
    "validation": _Analysis("validation", "hsea_analysis.validate", "analyse",
                            "hsea_analysis.plots.validation"),
    "lmi": _Analysis("lmi", "hsea_analysis.lmi", "analyse", "hsea_analysis.plots.lmi",
                     depends=("simulation",)),
}


def import_optional(modname: str):
    """Import ``modname``; None when it (or its parent package) is not part of this version.

    Raises
    ------
    ReportError
        When the module exists but importing it fails (a bug, not an absence).
    """
    try:
        return importlib.import_module(modname)
    except ModuleNotFoundError as exc:
        parts = modname.split(".")
        absent = {".".join(parts[:i]) for i in range(2, len(parts) + 1)}
        if exc.name in absent:
            return None
        raise ReportError(f"importing {modname} failed: {type(exc).__name__}: {exc}") from exc
    except Exception as exc:
        raise ReportError(
            f"importing {modname} failed: {type(exc).__name__}: {exc}\n{_where(exc)}") from exc


def _where(exc: BaseException) -> str:
    tb = traceback.extract_tb(exc.__traceback__)
    return f"  (at {tb[-1].filename}:{tb[-1].lineno}, in {tb[-1].name})" if tb else ""


@dataclass
class Outcome:
    """A stage's results, or why there is none.

    ``summary``, ``checks`` and ``figures`` are plain data (cached on their own, so a warm
    run needs neither the analysis module nor its result object); :meth:`result` loads
    the result object itself only when a downstream stage has to be recomputed.
    """

    name: str
    available: bool
    key: str = ""
    reason: str = ""
    module: str = ""
    cached: bool = False
    summary: dict | None = None
    checks: list = field(default_factory=list)
    figures: list = field(default_factory=list)   # [(slug, caption, svg)]
    figures_note: str = ""
    _loader: object = None
    _result: object = None

    def result(self):
        """The analysis's result object (computed or unpickled on first use)."""
        if self._result is None and self._loader is not None:
            self._result = self._loader()
        return self._result


def _exists(modname: str) -> bool:
    """Whether the module's source file is part of this version (found without importing)."""
    return source_file(modname) is not None


class Context:
    """Parameters, cache and progress shared by the section functions; runs each stage once."""

    def __init__(self, params, cache: Cache, progress):
        self.params = params
        self.cache = cache
        self.progress = progress
        self._outcomes: dict[str, Outcome] = {}
        self._keys: dict[str, str | None] = {}
        self._pfp = params_fingerprint(params)

    # ------------------------------------------------------------------ analyses
    def analysis(self, name: str) -> Outcome:
        """The outcome of stage ``name`` (computed, or loaded from the cache, once)."""
        if name not in self._outcomes:
            self._outcomes[name] = self._run(ANALYSES[name])
        return self._outcomes[name]

    def stage_key(self, name: str) -> str | None:
        """Cache key of stage ``name`` (None if its module is absent), without running it.

        The key covers the parameters' SI values, the package version, the sources of the
        module's import closure and the keys of the stages it depends on.
        """
        if name not in self._keys:  # fixed for the run: the code as it was at its start
            spec = ANALYSES[name]
            if not _exists(spec.module):
                self._keys[name] = None
            else:
                deps = [f"{d}={self.stage_key(d) or 'absent'}" for d in spec.depends]
                self._keys[name] = self.cache.key(spec.name, self._pfp,
                                                  module_source_hash(spec.module), *deps)
        return self._keys[name]

    def missing(self) -> list[str]:
        """Stages whose results are not in the cache (they will be computed)."""
        return [n for n in ANALYSES
                if (k := self.stage_key(n)) is not None and not self.cache.has(k, kind="data")]

    def _absent(self, spec: _Analysis, reason: str) -> Outcome:
        return Outcome(spec.name, False, module=spec.module, reason=reason)

    def _run(self, spec: _Analysis) -> Outcome:
        deps = {d: self.analysis(d) for d in spec.depends}
        absent = f"the module {spec.module} is not part of this version of hsea_analysis"
        with self.progress.stage(f"analysis: {spec.name}") as st:
            if not _exists(spec.module):
                st.note("not available")
                return self._absent(spec, absent)
            key = self.stage_key(spec.name)
            hit, data = self.cache.get(key, kind="data")
            if hit:
                st.note("cached")
                out = Outcome(spec.name, True, key=key, module=spec.module, cached=True,
                              summary=data["summary"], checks=data["checks"])
                out._loader = lambda: self._load_or_compute(spec, key, deps)
            else:
                fn = self._function(spec)
                if fn is None:
                    st.note("not available")
                    return self._absent(spec, f"the module {spec.module} of this version does "
                                              f"not yet provide {spec.call}()")
                result = self._load_or_compute(spec, key, deps, fn)
                summary, checks = self._extract(spec, result)
                self.cache.put(key, {"summary": summary, "checks": checks}, kind="data")
                out = Outcome(spec.name, True, key=key, module=spec.module, cached=False,
                              summary=summary, checks=checks)
                out._result = result
                st.note("computed")
        if spec.plots:
            self._figures(spec, out)
        return out

    def _function(self, spec: _Analysis):
        mod = import_optional(spec.module)
        if mod is None:
            return None
        fn = getattr(mod, spec.call, None)  # ``from module import analyse`` -> ImportError
        return fn if callable(fn) else None

    def _load_or_compute(self, spec: _Analysis, key: str, deps: dict, fn=None):
        hit, result = self.cache.get(key, kind="object")
        if hit:
            return result
        fn = fn or self._function(spec)
        if fn is None:
            raise ReportError(f"{spec.module}.{spec.call} disappeared during the run")
        kwargs = {d: (o.result() if o.available else None) for d, o in deps.items()}
        try:
            result = fn(self.params, **kwargs)
        except Exception as exc:
            raise ReportError(
                f"the '{spec.name}' analysis failed: {spec.module}.{spec.call} raised "
                f"{type(exc).__name__}: {exc}\n{_where(exc)}") from exc
        self.cache.put(key, result, kind="object")
        return result

    def _extract(self, spec: _Analysis, result) -> tuple[dict | None, list[Check]]:
        """summary() and checks() of a result, checked for the agreed types."""
        if spec.name == "ledger":
            checks, summary = list(result), None
        else:
            for meth in ("summary", "checks"):
                if not callable(getattr(result, meth, None)):
                    raise ReportError(f"the '{spec.name}' result "
                                      f"({type(result).__name__}) has no .{meth}() method")
            try:
                summary = result.summary()
                checks = list(result.checks())
            except Exception as exc:
                raise ReportError(f"the '{spec.name}' result's summary()/checks() raised "
                                  f"{type(exc).__name__}: {exc}\n{_where(exc)}") from exc
            if not isinstance(summary, dict):
                raise ReportError(f"the '{spec.name}' summary() returned "
                                  f"{type(summary).__name__}, not a dict")
        for c in checks:
            if not isinstance(c, Check):
                raise ReportError(f"the '{spec.name}' analysis returned {type(c).__name__}, "
                                  f"not hsea_analysis.checks.Check")
        return summary, checks

    def _figures(self, spec: _Analysis, out: Outcome) -> None:
        if not _exists(spec.plots):
            out.figures_note = (f"Figures: the module {spec.plots} is not part of this version; "
                                f"this section shows its numbers only.")
            return
        key = self.cache.key("figures:" + spec.name, out.key, module_source_hash(spec.plots),
                             matplotlib.__version__)
        with self.progress.stage(f"figures: {spec.name}") as st:
            hit, svgs = self.cache.get(key, kind="data")
            if not hit:
                plots = import_optional(spec.plots)
                fn = getattr(plots, "figures", None) if plots is not None else None
                if not callable(fn):
                    out.figures_note = (f"Figures: the module {spec.plots} of this version "
                                        f"does not yet provide figures(); this section shows "
                                        f"its numbers only.")
                    return
                try:
                    figs = fn(out.result())
                    svgs = [(str(slug), str(caption), figure_to_svg(fig))
                            for slug, caption, fig in figs]
                except ReportError:
                    raise
                except Exception as exc:
                    raise ReportError(
                        f"the '{spec.name}' figures failed: {spec.plots}.figures raised "
                        f"{type(exc).__name__}: {exc}\n{_where(exc)}") from exc
                self.cache.put(key, svgs, kind="data")
            st.note(f"{len(svgs)} figures" + (" (cached)" if hit else ""))
        out.figures = list(svgs)

    # ------------------------------------------------------------------ checks
    def checks_of(self, name: str) -> list[Check]:
        """The ledger verdicts of stage ``name`` (empty when it is not available)."""
        o = self.analysis(name)
        return list(o.checks) if o.available else []

    def summary_of(self, name: str) -> dict | None:
        """The JSON section of stage ``name`` (None when it is not available)."""
        o = self.analysis(name)
        return o.summary if o.available else None

    def all_checks(self) -> list[Check]:
        """Every verdict of every available stage, in stage order, exact duplicates removed."""
        seen: set = set()
        out: list[Check] = []
        for name in ANALYSES:
            for c in self.checks_of(name):
                k = (c.id, c.verdict, c.section, c.derived, c.printed, c.evidence)
                if k not in seen:
                    seen.add(k)
                    out.append(c)
        return out


# ----------------------------------------------------------------------------- parallel


_COST_ORDER = ("validation", "simulation", "lmi", "frequency", "ledger")


def _chains(names: list[str]) -> list[list[str]]:
    """Group stages so that each runs in the same process as the stages it depends on."""
    chains: list[list[str]] = []
    placed: dict[str, list[str]] = {}
    for n in ANALYSES:  # dependency order
        if n not in names:
            continue
        home = next((placed[d] for d in ANALYSES[n].depends if d in placed), None)
        if home is None:
            home = []
            chains.append(home)
        home.append(n)
        placed[n] = home
    return chains


def _worker(params, cache_root: str, enabled: bool, chain: list[str], keys: dict):
    """Run a chain of stages in a child process; the results reach the parent via the cache.

    Errors are not raised here: the parent then runs the stage itself and reports the error
    with its full message.
    """
    cache = Cache(Path(cache_root), enabled=enabled)
    from .progress import Progress

    ctx = Context(params, cache, Progress(quiet=True))
    ctx._keys.update(keys)  # the parent's keys, so both agree even if a file changes meanwhile
    try:
        for name in chain:
            ctx.analysis(name)
    except BaseException as exc:  # noqa: BLE001 - reported by the parent's own run
        return cache.written, f"{type(exc).__name__}: {exc}"
    return cache.written, ""


def prefetch(ctx: Context, jobs: int) -> None:
    """Compute the missing stages in up to ``jobs`` child processes (fork), filling the cache.

    Afterwards :meth:`Context.analysis` finds every stage in the cache (or, if a child
    failed, recomputes that stage and raises its error).  With ``jobs <= 1`` or fewer than
    two independent chains of stages to compute, nothing happens.
    """
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    todo = ctx.missing()
    # longest first (typical costs on the paper's parameters: validation >> simulation + lmi
    # > frequency > ledger), so the long chain never starts last
    chains = sorted(_chains(todo), key=lambda c: min(_COST_ORDER.index(n) if n in _COST_ORDER
                                                    else len(_COST_ORDER) for n in c))
    if jobs <= 1 or len(chains) < 2 or "fork" not in mp.get_all_start_methods():
        return
    n = min(jobs, len(chains))
    bars = {name: ctx.progress.start(f"analysis: {name} (worker)") for name in todo}
    pool = ProcessPoolExecutor(max_workers=n, mp_context=mp.get_context("fork"))
    try:
        futures = {pool.submit(_worker, ctx.params, str(ctx.cache.root), ctx.cache.enabled,
                               chain, dict(ctx._keys)): chain for chain in chains}
        for fut in as_completed(futures):
            written, err = fut.result()
            ctx.cache.trust(written)
            for name in futures[fut]:
                bars[name].done(f"failed ({err[:60]}), rerun here" if err
                                else f"computed in one of {n} processes")
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
