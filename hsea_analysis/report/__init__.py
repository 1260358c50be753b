"""Assemble every analysis into DIR/report.html, DIR/report.pdf and DIR/summary.json.

Data flow: parameters -> analyses (cached stages, :mod:`.stages`) -> one function per
section (:mod:`.sections`) -> format-neutral blocks (:mod:`.document`) -> HTML
(:mod:`.html`) and Typst/PDF (:mod:`.typst`) and summary.json (:mod:`.jsonout`).

Writes are atomic: everything is computed and rendered into a temporary folder next to
DIR first; only then each file replaces its old version (``os.replace``, with SIGINT held
back for those few microseconds).  A failed or interrupted run leaves the previous report
byte-identical.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import signal
import tempfile
import threading
from contextlib import contextmanager
from pathlib import Path

from .cache import Cache, default_cache_dir
from .html import render_html
from .jsonout import dumps_summary, to_jsonable, validate_summary
from .progress import Progress
from .sections import build_sections, reproducibility_info
from .stages import Context, ReportError, prefetch
from .typst import compile_pdf, render_typst

__all__ = ["build_report", "ReportError", "OUTPUT_FILES"]

OUTPUT_FILES = ("report.html", "report.pdf", "summary.json")


@contextmanager
def _sigint_held():
    """Defer Ctrl-C while the finished files are moved into place (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending = []
    old = signal.signal(signal.SIGINT, lambda *a: pending.append(a))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
        if pending:
            raise KeyboardInterrupt


def _summary_json(ctx: Context, sections) -> dict:
    data: dict = {}
    for s in sections:
        if s.json_key and s.status == "available":
            data[s.json_key] = s.json_value
    data.setdefault("checks", [])
    data.setdefault("reproducibility", reproducibility_info(ctx))
    data["report"] = {"title": ctx.params.title,
                      "sections": [{"id": s.id, "title": s.title, "status": s.status}
                                   for s in sections]}
    return to_jsonable(data)


def _tree_digest(root: Path, source: str) -> str:
    """sha256 of the Typst source and every file it may include (the PDF's whole input)."""
    h = hashlib.sha256(source.encode())
    for path in sorted(root.iterdir()):
        h.update(b"\0" + path.name.encode() + b"\0" + path.read_bytes())
    return h.hexdigest()


def _footer(info: dict) -> str:
    commit = info["git_commit"][:12] if info["git_commit"] else "no git commit"
    return (f"hsea_analysis {info['package_version']} · {commit}"
            f"{'+dirty' if info['git_dirty'] else ''} · parameters sha256 "
            f"{info['parameter_file_sha256'][:16]}")


def build_report(params, out_dir, *, quiet: bool = False, use_cache: bool = True,
                 cache_dir=None, jobs: int | None = None) -> Path:
    """Build the full report of ``params`` into ``out_dir``.

    Parameters
    ----------
    params : hsea_analysis.params.Params
        The parameter set (its ``title``, ``entries`` and ``source_sha256`` appear in the
        report).
    out_dir : str or Path
        Output folder; created if needed.  Only report.html, report.pdf and summary.json
        in it are replaced; other files are left alone.
    quiet : bool
        No progress output at all (otherwise rich bars on a terminal, plain lines on a
        non-terminal stderr).
    use_cache : bool
        False recomputes every stage (the fresh results are still stored).
    cache_dir : str or Path, optional
        Cache folder; default ``<parent of out_dir>/.hsea_cache`` (git-ignored).
    jobs : int, optional
        Processes for the analyses that are not cached (default: the number of CPUs; 1 runs
        everything in this process).  Independent analyses run side by side; the output is
        the same for any value.

    Returns
    -------
    Path
        ``out_dir``.

    Raises
    ------
    ReportError
        An analysis that is part of this version failed, or summary.json does not match
        the project's schema; the previous report is left in place.
    """
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ReportError(f"--out {out_dir} exists and is not a folder")
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    cache = Cache(Path(cache_dir) if cache_dir is not None else default_cache_dir(out_dir),
                  enabled=use_cache)
    tmp = Path(tempfile.mkdtemp(dir=out_dir.resolve().parent, prefix=f".{out_dir.name}.tmp-"))
    try:
        with Progress(quiet) as progress:
            ctx = Context(params, cache, progress)
            prefetch(ctx, (os.cpu_count() or 1) if jobs is None else jobs)
            sections = build_sections(ctx)
            with progress.stage("summary.json"):
                try:
                    summary = _summary_json(ctx, sections)
                except TypeError as exc:  # an analysis put a non-JSON value in its summary
                    raise ReportError(str(exc)) from exc
                try:
                    validate_summary(summary)
                except Exception as exc:  # jsonschema.ValidationError
                    path = "/".join(str(p) for p in getattr(exc, "absolute_path", []))
                    raise ReportError(
                        f"summary.json does not match hsea_analysis/report/summary.schema.json "
                        f"at '{path}': {getattr(exc, 'message', exc)}") from exc
                (tmp / "summary.json").write_text(dumps_summary(summary), encoding="utf-8")
            info = summary["reproducibility"]
            title = params.title or "HSEA analysis report"
            subtitle = (f"Verification report of Nie et al., force-tracking impedance control "
                        f"of hydraulic SEAs; parameters from {params.source_path}")
            footer = _footer(info)
            with progress.stage("report.html"):
                (tmp / "report.html").write_text(
                    render_html(title, subtitle, sections, footer), encoding="utf-8")
            with progress.stage("report.pdf"):
                build = tmp / "typst"
                build.mkdir()
                source = render_typst(title, subtitle, sections, build, footer, cache=cache)
                import typst

                pdf_key = cache.key("pdf", _tree_digest(build, source), typst.__version__)
                hit, pdf = cache.get(pdf_key, kind="data")
                if not hit:
                    try:
                        pdf = compile_pdf(source, build)
                    except Exception as exc:
                        raise ReportError(f"typst could not compile the report: {exc}") from exc
                    cache.put(pdf_key, pdf, kind="data")
                (tmp / "report.pdf").write_bytes(pdf)
        out_dir.mkdir(parents=True, exist_ok=True)
        with _sigint_held():
            for name in OUTPUT_FILES:
                os.replace(tmp / name, out_dir / name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out_dir
