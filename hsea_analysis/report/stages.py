"""Running the analyses the report assembles: import, cache, progress, and failure policy.

Each analysis is one *stage*.  Its module may be absent from this version of the package
(``ModuleNotFoundError`` for that module itself): the stage is then *not available* and
its section says so.  A module that is present but fails to import or whose analysis
raises stops the whole run with :class:`ReportError`, so a broken analysis never yields a
half-true report.

Stages missing from the cache are computed in forked child processes (:func:`prefetch`, at
least one even with ``jobs=1``), so the main process stays responsive to SIGINT/SIGTERM;
the children hand their results over through the cache, under keys the parent fixed at the
start of the run.  Children die with the parent (``PR_SET_PDEATHSIG`` on Linux, plus a
watchdog thread) and are killed when the parent is interrupted.

Every entry read from the cache is checked for the shape its reader needs (a wrong shape is
a miss, recomputed), so an entry of an unexpected type can never crash a later build.
"""

from __future__ import annotations

import importlib
import os
import signal
import threading
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

from .._threads import limit_threads
from ..checks import Check
from ..plots import PlotFigure
from .cache import Cache, module_source_hash, params_fingerprint, source_file
from .figures import figure_to_svg

__all__ = ["ANALYSES", "Context", "Outcome", "ReportError", "figures_shape", "import_optional",
           "prefetch", "result_shape", "stage_data_shape"]


class ReportError(RuntimeError):
    """An analysis that is part of this version failed; the message names it and why."""


@dataclass(frozen=True)
class _Analysis:
    name: str           # stage name and summary.json key
    module: str         # module holding the analysis
    call: str           # function to call
    plots: str          # module with figures(result), "" for none
    depends: tuple = ()  # stages whose results are passed on (keyword = stage name)
    text: bool = False   # its result quotes the declarations' reasons (params_fingerprint text)


ANALYSES = {
    "ledger": _Analysis("ledger", "hsea_analysis.ledger", "run_checks", ""),
    "frequency": _Analysis("frequency", "hsea_analysis.frequency", "analyse",
                           "hsea_analysis.plots.frequency"),
    "simulation": _Analysis("simulation", "hsea_analysis.sim", "analyse",
                            "hsea_analysis.plots.simulation"),
    "validation": _Analysis("validation", "hsea_analysis.validation", "analyse",
                            "hsea_analysis.plots.validation"),
    "lmi": _Analysis("lmi", "hsea_analysis.lmi", "analyse", "hsea_analysis.plots.lmi",
                     depends=("simulation",)),
    "envelopes": _Analysis("envelopes", "hsea_analysis.envelopes", "analyse", ""),
    "uncertainty": _Analysis("uncertainty", "hsea_analysis.uncertainty", "analyse",
                             "hsea_analysis.plots.uncertainty", text=True),
    "repairs": _Analysis("repairs", "hsea_analysis.repair", "analyse", ""),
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


def stage_data_shape(value, ledger: bool = False) -> str | None:
    """Why ``value`` is not a stage's cached ``{"summary": dict, "checks": [Check]}`` (or None)."""
    if not isinstance(value, dict) or set(value) != {"summary", "checks"}:
        return f"expected a dict with keys 'summary' and 'checks', got {type(value).__name__}"
    summary, checks = value["summary"], value["checks"]
    if not (summary is None if ledger else isinstance(summary, dict)):
        return f"'summary' is {type(summary).__name__}"
    if not isinstance(checks, list) or not all(isinstance(c, Check) for c in checks):
        return "'checks' is not a list of hsea_analysis.checks.Check"
    return None


def figures_shape(value) -> str | None:
    """Why ``value`` is not a list of rendered :class:`~hsea_analysis.plots.PlotFigure`
    (slug, caption and SVG strings, a section id, paper figure numbers; unique slugs) or None."""
    if not isinstance(value, list) or not all(
            isinstance(f, PlotFigure) and all(isinstance(x, str) for x in f[:4]) and f.section
            and isinstance(f.paper_figures, tuple)
            and all(type(n) is int for n in f.paper_figures) for f in value):
        return ("expected a list of PlotFigure(slug, caption, svg, section, paper_figures) "
                "with str fields, a section and int figure numbers")
    if len({f.slug for f in value}) != len(value):
        return "two figures share a slug"
    return None


def result_shape(value, ledger: bool = False) -> str | None:
    """Why ``value`` is not an analysis result (or None): a list of Check for the ledger,
    else an object with ``summary()`` and ``checks()`` methods."""
    if ledger:
        ok = isinstance(value, list) and all(isinstance(c, Check) for c in value)
        return None if ok else "expected a list of hsea_analysis.checks.Check"
    if not all(callable(getattr(value, m, None)) for m in ("summary", "checks")):
        return f"{type(value).__name__} has no summary()/checks() methods"
    return None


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
    figures: list = field(default_factory=list)   # [PlotFigure] with SVG text, section set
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

    def __init__(self, params, cache: Cache, progress, *, figures: bool = True):
        self.params = params
        self.cache = cache
        self.progress = progress
        self.figures = figures  # False: the stages' numbers and checks only (summary.json)
        self._outcomes: dict[str, Outcome] = {}
        self._keys: dict[str, str | None] = {}
        self._pfp = {False: params_fingerprint(params),
                     True: params_fingerprint(params, text=True)}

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
                self._keys[name] = self.cache.key(spec.name, self._pfp[spec.text],
                                                  module_source_hash(spec.module), *deps)
        return self._keys[name]

    def missing(self) -> list[str]:
        """Stages whose results, or (when this build draws them) figures, are not in the
        cache: they will be computed (a summary-only build leaves the figures undrawn)."""
        def cached(name: str, key: str) -> bool:
            if not self.cache.has(key, kind="data"):
                return False
            fig = self._figures_key(ANALYSES[name], key) if self.figures else None
            return fig is None or self.cache.has(fig, kind="data")

        return [n for n in ANALYSES
                if (k := self.stage_key(n)) is not None and not cached(n, k)]

    def _figures_key(self, spec: _Analysis, stage_key: str) -> str | None:
        """Cache key of the figures of stage ``spec`` (None when it has no plots module)."""
        if not spec.plots or not _exists(spec.plots):
            return None
        return self.cache.key("figures:" + spec.name, stage_key, module_source_hash(spec.plots),
                              matplotlib.__version__)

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
            ledger = spec.name == "ledger"
            hit, data = self.cache.get(key, kind="data",
                                       expect=lambda v: stage_data_shape(v, ledger))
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
        if spec.plots and self.figures:
            self._figures(spec, out)
        return out

    def _function(self, spec: _Analysis):
        mod = import_optional(spec.module)
        if mod is None:
            return None
        fn = getattr(mod, spec.call, None)  # ``from module import analyse`` -> ImportError
        return fn if callable(fn) else None

    def _load_or_compute(self, spec: _Analysis, key: str, deps: dict, fn=None):
        hit, result = self.cache.get(key, kind="object",
                                     expect=lambda v: result_shape(v, spec.name == "ledger"))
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
        key = self._figures_key(spec, out.key)
        with self.progress.stage(f"figures: {spec.name}") as st:
            hit, svgs = self.cache.get(key, kind="data", expect=figures_shape)
            if not hit:
                plots = import_optional(spec.plots)
                fn = getattr(plots, "figures", None) if plots is not None else None
                if not callable(fn):
                    out.figures_note = (f"Figures: the module {spec.plots} of this version "
                                        f"does not yet provide figures(); this section shows "
                                        f"its numbers only.")
                    return
                try:
                    svgs = [f._replace(figure=figure_to_svg(f.figure),
                                       section=f.section or spec.name)
                            for f in fn(out.result())]
                except ReportError:
                    raise
                except Exception as exc:
                    raise ReportError(
                        f"the '{spec.name}' figures failed: {spec.plots}.figures raised "
                        f"{type(exc).__name__}: {exc}\n{_where(exc)}") from exc
                if (why := figures_shape(svgs)) is not None:
                    raise ReportError(f"the '{spec.name}' figures: {spec.plots}.figures() "
                                      f"returned a wrong shape: {why}")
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


_COST_ORDER = ("validation", "uncertainty", "simulation", "lmi", "frequency", "envelopes",
               "repairs", "ledger")


def _chains(names: list[str]) -> list[list[str]]:
    """Group stages so that each runs in the same process as the stages it depends on."""
    chains: list[list[str]] = []
    placed: dict[str, list[str]] = {}
    for n, spec in ANALYSES.items():  # dependency order
        if n not in names:
            continue
        home = next((placed[d] for d in spec.depends if d in placed), None)
        if home is None:
            home = []
            chains.append(home)
        home.append(n)
        placed[n] = home
    return chains


_PR_SET_PDEATHSIG = 1


def _die_with_parent(parent: int) -> None:
    """In a child: be killed when ``parent`` dies (Linux prctl; elsewhere a watchdog thread)."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)

    def watch():
        while True:
            if os.getppid() != parent:
                os._exit(1)
            threading.Event().wait(0.5)

    threading.Thread(target=watch, daemon=True, name="hsea-parent-watchdog").start()


def _child(conn, parent: int, params, cache_root: str, enabled: bool, chain: list[str],
           keys: dict, threads: int, figures: bool = True) -> None:
    """Entry of a forked child: run ``chain`` on ``threads`` threads, send (written, rejected,
    error) to the parent.

    Errors are not raised here: the parent then runs the stage itself and reports the error
    with its full message.  SIGINT is ignored (the parent decides and kills its children);
    SIGTERM kills at once.
    """
    _die_with_parent(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    cache = Cache(Path(cache_root), enabled=enabled)
    from .progress import Progress

    ctx = Context(params, cache, Progress(quiet=True), figures=figures)
    ctx._keys.update(keys)  # the parent's keys, so both agree even if a file changes meanwhile
    err = ""
    try:
        limit_threads(threads)
        for name in chain:
            ctx.analysis(name)
    except BaseException as exc:  # noqa: BLE001 - reported by the parent's own run
        err = f"{type(exc).__name__}: {exc}"
    conn.send((cache.written, cache.rejected, err))
    conn.close()


_PRELOAD = ("sympy", "scipy.signal", "cvxpy", "control")
"""Libraries the analyses import inside their functions, imported by :func:`prefetch` before
it forks so that the children share them instead of each importing them again."""


def _preload(names: list[str]) -> None:
    """Import the modules of stages ``names`` and :data:`_PRELOAD` in this process (about 1 s
    of CPU here; the paper's report without it took 78-92 s of CPU in all, with it 73-84 s,
    alternated).  A stage module that fails to import is left to its child, which reports it
    as it would without this."""
    for name in names:
        try:
            import_optional(ANALYSES[name].module)
        except ReportError:
            pass
    for mod in _PRELOAD:
        importlib.import_module(mod)


def prefetch(ctx: Context, jobs: int) -> None:
    """Compute the missing stages in up to ``jobs`` forked child processes, filling the cache.

    At least one child runs even with ``jobs=1``: the numeric work then never blocks the
    main process, which stays able to act on a signal within a fraction of a second.
    Afterwards :meth:`Context.analysis` finds every stage in the cache (or, if a child
    failed, recomputes that stage and raises its error).  On any exception here (Ctrl-C,
    SIGTERM turned into an exception by the caller) the children are killed, their
    half-written cache files removed, and the exception re-raised.  Without ``fork``
    (not POSIX) nothing happens and the stages run in this process.
    """
    import multiprocessing as mp
    from multiprocessing.connection import wait

    todo = ctx.missing()
    if not todo or "fork" not in mp.get_all_start_methods():
        return
    # longest first (typical costs on the paper's parameters: validation >> simulation + lmi
    # > frequency > ledger), so the long chain never starts last
    chains = sorted(_chains(todo), key=lambda c: min(_COST_ORDER.index(n) if n in _COST_ORDER
                                                    else len(_COST_ORDER) for n in c))
    if len(chains) > 1:  # shared by several children (one child imports what it needs itself)
        _preload(todo)
    n = max(1, min(jobs, len(chains)))
    threads = max(1, (os.cpu_count() or 1) // n)  # the children's threads together fill the CPUs
    fork = mp.get_context("fork")
    bars = {name: ctx.progress.start(f"analysis: {name} (worker)") for name in todo}
    running: dict = {}  # connection -> (process, chain)
    pending = list(chains)
    me = os.getpid()
    try:
        while pending or running:
            while pending and len(running) < n:
                chain = pending.pop(0)
                recv, send = fork.Pipe(duplex=False)
                proc = fork.Process(target=_child, name=f"hsea-{'+'.join(chain)}",
                                    args=(send, me, ctx.params, str(ctx.cache.root),
                                          ctx.cache.enabled, chain, dict(ctx._keys),
                                          threads, ctx.figures))
                proc.start()
                send.close()
                running[recv] = (proc, chain)
            for conn in wait(list(running), timeout=1.0):
                proc, chain = running.pop(conn)
                try:
                    written, rejected, err = conn.recv()
                except (EOFError, OSError):
                    written, rejected, err = [], [], "the worker process died"
                conn.close()
                proc.join()
                ctx.cache.trust(written)
                ctx.cache.rejected += [r for r in rejected if r not in ctx.cache.rejected]
                for name in chain:
                    bars[name].done(f"failed ({err[:60]}), rerun here" if err
                                    else f"computed in one of {n} processes")
    finally:
        if running:
            procs = [p for p, _ in running.values()]
            for p in procs:
                p.kill()
            for p in procs:
                p.join()
            ctx.cache.clean_temp({p.pid for p in procs})
            for conn in running:
                conn.close()
