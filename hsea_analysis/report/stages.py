"""Running the analyses the report assembles: import, cache, progress, and failure policy.

Each analysis is one *stage*.  Its module may be absent from this version of the package
(``ModuleNotFoundError`` for that module itself): the stage is then *not available* and
its section says so.  A module that is present but fails to import or whose analysis
raises stops the whole run with :class:`ReportError`, so a broken analysis never yields a
half-true report.
"""

from __future__ import annotations

import importlib
import traceback
from dataclasses import dataclass, field

import matplotlib

from ..checks import Check
from .cache import Cache, module_source_hash, params_fingerprint
from .figures import figure_to_svg

__all__ = ["ReportError", "Outcome", "Context", "ANALYSES", "import_optional"]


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
    """A stage's result, or why there is none."""

    name: str
    available: bool
    result: object = None
    key: str = ""
    reason: str = ""
    module: str = ""
    cached: bool = False
    figures: list = field(default_factory=list)   # [(slug, caption, svg)]
    figures_note: str = ""


class Context:
    """Parameters, cache and progress shared by the section functions; runs each stage once."""

    def __init__(self, params, cache: Cache, progress):
        self.params = params
        self.cache = cache
        self.progress = progress
        self._outcomes: dict[str, Outcome] = {}
        self._pfp = params_fingerprint(params)

    # ------------------------------------------------------------------ analyses
    def analysis(self, name: str) -> Outcome:
        """The outcome of stage ``name`` (computed, or loaded from the cache, once)."""
        if name not in self._outcomes:
            self._outcomes[name] = self._run(ANALYSES[name])
        return self._outcomes[name]

    def _run(self, spec: _Analysis) -> Outcome:
        deps = {d: self.analysis(d) for d in spec.depends}
        with self.progress.stage(f"analysis: {spec.name}") as st:
            mod = import_optional(spec.module)
            if mod is None:
                st.note("not available")
                return Outcome(spec.name, False, module=spec.module,
                               reason=f"the module {spec.module} is not part of this version "
                                      f"of hsea_analysis")
            fn = getattr(mod, spec.call, None)
            if not callable(fn):  # ``from module import analyse`` would be an ImportError
                st.note("not available")
                return Outcome(spec.name, False, module=spec.module,
                               reason=f"the module {spec.module} of this version does not yet "
                                      f"provide {spec.call}()")
            key = self.cache.key(spec.name, self._pfp, module_source_hash(spec.module),
                                 *(f"{d}={o.key if o.available else 'absent'}"
                                   for d, o in deps.items()))
            hit, result = self.cache.get(key)
            cached = hit
            if not hit:
                kwargs = {d: (o.result if o.available else None) for d, o in deps.items()}
                try:
                    result = fn(self.params, **kwargs)
                except Exception as exc:
                    raise ReportError(
                        f"the '{spec.name}' analysis failed: {spec.module}.{spec.call} raised "
                        f"{type(exc).__name__}: {exc}\n{_where(exc)}") from exc
                self.cache.put(key, result)
            st.note("cached" if cached else "computed")
        out = Outcome(spec.name, True, result=result, key=key, module=spec.module, cached=cached)
        if spec.plots:
            self._figures(spec, out)
        return out

    def _figures(self, spec: _Analysis, out: Outcome) -> None:
        plots = import_optional(spec.plots)
        if plots is None:
            out.figures_note = (f"Figures: the module {spec.plots} is not part of this version; "
                                f"this section shows its numbers only.")
            return
        fn = getattr(plots, "figures", None)
        if not callable(fn):
            out.figures_note = (f"Figures: the module {spec.plots} of this version does not yet "
                                f"provide figures(); this section shows its numbers only.")
            return
        key = self.cache.key("figures:" + spec.name, out.key, module_source_hash(spec.plots),
                             matplotlib.__version__)
        with self.progress.stage(f"figures: {spec.name}") as st:
            hit, svgs = self.cache.get(key)
            if not hit:
                try:
                    figs = fn(out.result)
                    svgs = [(str(slug), str(caption), figure_to_svg(fig))
                            for slug, caption, fig in figs]
                except Exception as exc:
                    raise ReportError(
                        f"the '{spec.name}' figures failed: {spec.plots}.figures raised "
                        f"{type(exc).__name__}: {exc}\n{_where(exc)}") from exc
                self.cache.put(key, svgs)
            st.note(f"{len(svgs)} figures" + (" (cached)" if hit else ""))
        out.figures = list(svgs)

    # ------------------------------------------------------------------ checks
    def checks_of(self, name: str) -> list[Check]:
        """The ledger verdicts of stage ``name`` (empty when it is not available)."""
        o = self.analysis(name)
        if not o.available:
            return []
        if name == "ledger":
            checks = list(o.result)
        else:
            method = getattr(o.result, "checks", None)
            if not callable(method):
                raise ReportError(f"the '{name}' result has no .checks() method")
            try:
                checks = list(method())
            except Exception as exc:
                raise ReportError(f"the '{name}' result's .checks() raised "
                                  f"{type(exc).__name__}: {exc}\n{_where(exc)}") from exc
        for c in checks:
            if not isinstance(c, Check):
                raise ReportError(f"the '{name}' analysis returned {type(c).__name__}, "
                                  f"not hsea_analysis.checks.Check")
        return checks

    def summary_of(self, name: str) -> dict | None:
        """The JSON section of stage ``name`` (None when it is not available)."""
        o = self.analysis(name)
        if not o.available or name == "ledger":
            return None
        try:
            return o.result.summary()
        except Exception as exc:
            raise ReportError(f"the '{name}' result's .summary() raised "
                              f"{type(exc).__name__}: {exc}\n{_where(exc)}") from exc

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
