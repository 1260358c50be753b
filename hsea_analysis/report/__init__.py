"""Assemble every analysis into DIR/report.html, DIR/report.pdf and DIR/summary.json.

Data flow: parameters -> analyses (cached stages, :mod:`.stages`) -> one function per
section (:mod:`.sections`) -> format-neutral blocks (:mod:`.document`) -> HTML
(:mod:`.html`) and Typst/PDF (:mod:`.typst`) and summary.json (:mod:`.jsonout`).

The three files change together (:mod:`.publish`): they are built into a temporary folder
beside DIR, which then takes DIR's place in one rename (``renameat2(RENAME_EXCHANGE)``
where available, else two renames with roll-back).  Where DIR cannot be renamed (a mount
point, or files in it that the tool did not write), the files are replaced inside DIR
under a manifest, so a set left mixed by a crash is detected and completed by the next run.
All three carry one build id (summary.json ``report.build_id`` and the HTML/PDF footer).
Output faults (read-only, full, pseudo-filesystem, a path through a file) raise
:class:`OutputError`, checked before the analyses run where possible.  SIGINT and SIGTERM
stop the run within a fraction of a second (the numeric work runs in child processes,
which are killed), remove the temporary files and leave the previous report as it was.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import signal
import sys
import tempfile
import threading
from contextlib import contextmanager
from pathlib import Path

from .cache import Cache, default_cache_dir, module_source_hash, prepare_cache_dir
from .html import render_html
from .jsonout import dumps_summary, to_jsonable, validate_summary
from .progress import Progress
from .publish import OUTPUT_FILES, OutputError, Staging
from .sections import build_sections, reproducibility_info
from .stages import Context, ReportError, prefetch
from .typst import compile_pdf, render_typst

__all__ = ["OUTPUT_FILES", "Interrupted", "OutputError", "ReportError", "build_report"]


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM during a build; ``signum`` says which (exit code 128 + signum)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@contextmanager
def _signals_raise():
    """SIGINT and SIGTERM raise :class:`Interrupted` in the main thread while building."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise Interrupted(signum)

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


@contextmanager
def _signals_held():
    """Defer SIGINT/SIGTERM while the finished files are moved into place (main thread)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    old = {s: signal.signal(s, lambda n, f: pending.append(n))
           for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        if pending:
            raise Interrupted(pending[0])


def _summary_json(ctx: Context, sections) -> dict:
    data: dict = {}
    for s in sections:
        if s.json_key and s.status == "available":
            data[s.json_key] = s.json_value
        if s.status == "available":
            data.update(s.json_more)
    data.setdefault("checks", [])
    data.setdefault("reproducibility", reproducibility_info(ctx))
    data["report"] = {"title": ctx.params.title,
                      "sections": [{"id": s.id, "title": s.title, "status": s.status}
                                   for s in sections]}
    return to_jsonable(data)


def _build_id(summary: dict) -> str:
    """16 hex digits naming this build: summary.json's content and the report's own code.

    The same inputs give the same id (builds stay byte-identical); the three files of one
    build carry it, so a mixed set shows.
    """
    h = hashlib.sha256(dumps_summary(summary).encode())
    h.update(module_source_hash("hsea_analysis.report").encode())
    return h.hexdigest()[:16]


def _tree_digest(root: Path, source: str) -> str:
    """sha256 of the Typst source and every file it may include (the PDF's whole input)."""
    h = hashlib.sha256(source.encode())
    for path in sorted(root.iterdir()):
        h.update(b"\0" + path.name.encode() + b"\0" + path.read_bytes())
    return h.hexdigest()


def _footer(info: dict, build_id: str) -> str:
    commit = info["git_commit"][:12] if info["git_commit"] else "no git commit"
    return (f"hsea_analysis {info['package_version']} · {commit}"
            f"{'+dirty' if info['git_dirty'] else ''} · parameters sha256 "
            f"{info['parameter_file_sha256'][:16]} · build {build_id}")


def _validated(summary: dict) -> None:
    """Schema check of summary.json; a violation names its JSON path, a failure of the
    checking machinery itself (jsonschema missing, a bug) is reported as what it is."""
    try:
        import jsonschema
    except ImportError as exc:
        raise ReportError(f"cannot check summary.json against its schema: importing "
                          f"{exc.name or 'jsonschema'} failed: {exc}") from exc
    try:
        validate_summary(summary)
    except jsonschema.ValidationError as exc:
        path = "/".join(str(p) for p in exc.absolute_path)
        raise ReportError(
            f"summary.json does not match hsea_analysis/report/summary.schema.json "
            f"at '/{path}': {exc.message}") from exc
    except Exception as exc:
        raise ReportError(
            f"checking summary.json against its schema failed (an internal error, not a "
            f"schema mismatch): {type(exc).__module__}.{type(exc).__name__}: {exc}") from exc


def _say(quiet: bool, text: str) -> None:
    if not quiet:
        print(f"hsea-report: {text}", file=sys.stderr, flush=True)


def _open_cache(cache_dir, use_cache: bool, quiet: bool) -> tuple[Cache, Path | None]:
    """The run's cache; a private temporary one when the folder may not be used."""
    root = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    why = prepare_cache_dir(root)
    private = None
    if why:
        try:
            private = Path(tempfile.mkdtemp(prefix="hsea-cache-"))
        except OSError as exc:
            raise OutputError(f"{why}, and no private cache folder can be made in the "
                              f"temporary folder ({exc.strerror})") from exc
        _say(quiet, f"cache: {why}: not used; this run computes everything in a private "
                    f"temporary cache (use --cache-dir DIR)")
        root = private
    cache = Cache(root, enabled=use_cache)
    for note in cache.notes:
        _say(quiet, f"cache: {note}")
    cache.clean_temp()
    return cache, private


def _report_rejected(cache: Cache, quiet: bool) -> None:
    if not cache.rejected:
        return
    whys: dict[str, int] = {}
    for _kind, _key, why in cache.rejected:
        whys[why] = whys.get(why, 0) + 1
    detail = "; ".join(f"{n} {why}" for why, n in sorted(whys.items()))
    _say(quiet, f"cache: ignored {len(cache.rejected)} entr"
                f"{'y' if len(cache.rejected) == 1 else 'ies'} in {cache.root} and recomputed "
                f"(never unpickled unless authenticated): {detail}")


def build_report(params, out_dir, *, quiet: bool = False, use_cache: bool = True,
                 cache_dir=None, jobs: int | None = None, summary_only: bool = False) -> Path:
    """Build the full report of ``params`` into ``out_dir``.

    Parameters
    ----------
    params : hsea_analysis.params.Params
        The parameter set (its ``title``, ``entries`` and ``source_sha256`` appear in the
        report).
    out_dir : str or Path
        Output folder; created if needed.  Only report.html, report.pdf, summary.json and
        the manifest ``.hsea-report.json`` in it are replaced; other files are left alone.
    quiet : bool
        No progress output at all (otherwise rich bars on a terminal, plain lines on a
        non-terminal stderr).
    use_cache : bool
        False recomputes every stage (the fresh results are still stored).
    cache_dir : str or Path, optional
        Cache folder; default ``$HSEA_CACHE_DIR``, else the user's cache folder
        (``~/.cache/hsea_analysis`` on Linux).  A folder owned by another user or writable
        by group or others is not used (a private temporary cache is, with a warning).
    jobs : int, optional
        Processes for the analyses that are not cached (default: the number of CPUs; 1 runs
        everything in this process).  Independent analyses run side by side; the output is
        the same for any value.
    summary_only : bool
        Write summary.json alone: every analysis and verdict, no figures, report.html or
        report.pdf (about a fifth less CPU).  Its summary.json is the one the full build
        writes, byte for byte; a report.html and report.pdf an earlier build left in
        ``out_dir`` are removed with the publication, so the folder never mixes two builds.

    Returns
    -------
    Path
        ``out_dir``.

    Raises
    ------
    OutputError
        ``out_dir`` cannot take the report (read-only, full, on a pseudo-filesystem, under
        a file); the previous report is left in place.
    ReportError
        An analysis that is part of this version failed, or summary.json does not match
        the project's schema; the previous report is left in place.
    Interrupted
        SIGINT or SIGTERM; worker processes and temporary files are gone, the previous
        report is left in place.
    """
    out_dir = Path(out_dir)
    files = ("summary.json",) if summary_only else OUTPUT_FILES
    # every output fault found here raises OutputError; a full build's other files go
    staging = Staging(out_dir, quiet=quiet, files=files,
                      drops=tuple(f for f in OUTPUT_FILES if f not in files))
    private = None
    try:
        with _signals_raise():
            staging.create()
            cache, private = _open_cache(cache_dir, use_cache, quiet)
            tmp = staging.path
            with staging.writing(), Progress(quiet) as progress:
                ctx = Context(params, cache, progress, figures=not summary_only)
                prefetch(ctx, (os.cpu_count() or 1) if jobs is None else jobs)
                sections = build_sections(ctx)
                with progress.stage("summary.json"):
                    try:
                        summary = _summary_json(ctx, sections)
                    except TypeError as exc:  # an analysis put a non-JSON value in its summary
                        raise ReportError(str(exc)) from exc
                    build_id = _build_id(summary)
                    summary["report"]["build_id"] = build_id
                    _validated(summary)
                    (tmp / "summary.json").write_text(dumps_summary(summary), encoding="utf-8")
                if not summary_only:  # the HTML and PDF views of the same sections
                    info = summary["reproducibility"]
                    title = params.title or "HSEA analysis report"
                    subtitle = (f"Verification report of Nie et al., force-tracking impedance "
                                f"control of hydraulic SEAs; parameters from {params.source_path}")
                    footer = _footer(info, build_id)
                    with progress.stage("report.html"):
                        (tmp / "report.html").write_text(
                            render_html(title, subtitle, sections, footer), encoding="utf-8")
                    with progress.stage("report.pdf"):
                        build = staging.scratch("typst")
                        source = render_typst(title, subtitle, sections, build, footer, cache=cache)
                        import typst

                        pdf_key = cache.key("pdf", _tree_digest(build, source), typst.__version__)
                        hit, pdf = cache.get(pdf_key, kind="data",
                                             expect=lambda v: None if isinstance(v, bytes) and
                                             v.startswith(b"%PDF-") else "not PDF bytes")
                        if not hit:
                            try:
                                pdf = compile_pdf(source, build)
                            except Exception as exc:
                                raise ReportError(
                                    f"typst could not compile the report: {exc}") from exc
                            cache.put(pdf_key, pdf, kind="data")
                        (tmp / "report.pdf").write_bytes(pdf)
                        shutil.rmtree(build)
            _report_rejected(cache, quiet)
            with _signals_held():
                staging.publish(build_id)
    finally:
        staging.discard()
        if private is not None:
            shutil.rmtree(private, ignore_errors=True)
    return out_dir
