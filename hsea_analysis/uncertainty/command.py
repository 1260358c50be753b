"""``hsea-report uncertainty``: the study at a chosen size, on a chosen executor, resumable.

Writes ``uncertainty.json`` (the summary of :meth:`~.study.StudyResult.summary` plus the scatter
data), the figures as SVG and a small ``uncertainty.html`` into ``--out``.  Finished chunks go
to the report's signed cache (:class:`hsea_analysis.report.cache.Cache`), so an interrupted
study started again with the same arguments computes only what is missing.
"""

from __future__ import annotations

import argparse
import html
import json
import sys
from pathlib import Path

from .claims import STUDY_CLAIMS
from .study import DEFAULT_CHUNK, REPORT_SEED, ChunkStore, Spec, run_study

__all__ = ["DEFAULT_SAMPLES", "MAX_SAMPLES", "Progress", "parser", "run"]

DEFAULT_SAMPLES = 1024
"""Samples of ``hsea-report uncertainty`` without ``--samples``."""
MAX_SAMPLES = 2 ** 20
"""Most samples of one study: ~10 evaluations each of ~5 ms, so about 14 h on one core; the
study's bookkeeping grows with the count (1e12 samples asked for 931 GB at the start)."""


class Progress:
    """A bar on stderr counting finished samples (a line per 10 % when stderr is not a tty)."""

    def __init__(self, stream=None, quiet: bool = False):
        self.stream = stream or sys.stderr
        self.quiet = quiet
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self._last = -1

    def __call__(self, done: int, n: int) -> None:
        """Show ``done`` of ``n`` samples."""
        if self.quiet:
            return
        pct = 100 * done // n
        if self.tty:
            bar = "#" * (pct // 4)
            self.stream.write(f"\runcertainty [{bar:<25}] {done}/{n} samples")
            if done == n:
                self.stream.write("\n")
        elif pct // 10 != self._last or done == n:
            self.stream.write(f"uncertainty: {done}/{n} samples ({pct} %)\n")
        self._last = pct // 10
        self.stream.flush()


def parser(params_arg) -> argparse.ArgumentParser:
    """The command's options (``params_arg`` adds the CLI's ``--params`` and ``--set``)."""
    p = argparse.ArgumentParser(
        prog="hsea-report uncertainty",
        description="Probability that each claim holds over the [uncertainty] section of the "
                    "parameter file, with 95 % intervals and Sobol' sensitivity indices.")
    params_arg(p)
    p.add_argument("--samples", type=int, default=DEFAULT_SAMPLES, metavar="N",
                   help=f"samples (each D + 2 evaluations; default {DEFAULT_SAMPLES}; a power "
                        "of 2 keeps the Sobol' sequence balanced)")
    p.add_argument("--out", metavar="DIR", default="hsea_report_out/uncertainty",
                   help="output folder (default: ./hsea_report_out/uncertainty)")
    p.add_argument("--seed", type=int, default=REPORT_SEED, help="seed of the scrambled "
                   f"Sobol' sequence (default {REPORT_SEED}, the report's)")
    p.add_argument("--dask", metavar="ADDRESS", default=None,
                   help="run on a Dask cluster: 'local' for a LocalCluster, or the scheduler "
                        "address tcp://HOST:PORT (default: a local process pool)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="processes of the pool or the LocalCluster (default: number of CPUs)")
    p.add_argument("--chunk", type=int, default=DEFAULT_CHUNK, metavar="N",
                   help=f"samples per chunk (default {DEFAULT_CHUNK}); the result does not "
                        "depend on it")
    p.add_argument("--claims", default=None, metavar="A,B",
                   help="criteria to judge (default: all: "
                        f"{', '.join(c.criterion for c in STUDY_CLAIMS)})")
    p.add_argument("--no-cache", action="store_true", help="recompute every chunk")
    p.add_argument("--cache-dir", metavar="DIR", default=None, help="cache folder (as the "
                   "report's)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _store(args, spec):
    from ..report.cache import Cache, default_cache_dir, module_source_hash, prepare_cache_dir

    if args.no_cache:
        return None
    root = Path(args.cache_dir) if args.cache_dir else default_cache_dir()
    why = prepare_cache_dir(root)
    if why:
        print(f"hsea-report uncertainty: not caching: {why}", file=sys.stderr)
        return None
    return ChunkStore(Cache(root), spec, module_source_hash("hsea_analysis.uncertainty"))


def _html(summary: dict, figs: dict) -> str:
    rows = "".join(
        f"<tr><td>{html.escape(c['id'])}</td><td>{html.escape(c['criterion'])}</td>"
        f"<td>{c['holds']}/{c['judged']}</td><td>[{c['ci95'][0]:.3f}, {c['ci95'][1]:.3f}]</td>"
        "</tr>" for c in summary["claims"])
    body = "".join(f"<figure>{svg}</figure>" for svg in figs.values())
    return ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>Uncertainty study</title>"
            "</head><body><h1>Uncertainty study</h1>"
            f"<p>{summary['samples']} samples, seed {summary['seed']}, executor "
            f"{html.escape(summary['executor'])}; probability interval: "
            f"{html.escape(summary['probability_interval'])}.</p><table><tr><th>claim</th>"
            f"<th>criterion</th><th>holds</th><th>95 % interval</th></tr>{rows}</table>"
            f"{body}</body></html>")


def run(args: argparse.Namespace, params, user_error) -> int:
    """Run the command on loaded ``params``; ``user_error`` is the CLI's exit-2 exception."""
    from . import claims as _claims

    if args.samples is None or not 2 <= args.samples <= MAX_SAMPLES:
        raise user_error(f"--samples must be a whole number from 2 to {MAX_SAMPLES}; got "
                         f"{args.samples}")
    for opt in ("workers", "chunk"):
        v = getattr(args, opt)
        if v is not None and v < 1:
            raise user_error(f"--{opt} must be a whole number >= 1; got {v}")
    if args.seed < 0:
        raise user_error(f"--seed must be a whole number >= 0; got {args.seed}")
    if args.dask is not None and args.dask != "local" and "://" not in args.dask:
        raise user_error(f"--dask must be 'local' or a scheduler address such as "
                         f"tcp://HOST:8786; got {args.dask!r}")
    uncertain = params.uncertainties()
    if not uncertain:
        raise user_error(f"{params.source_path}: no [uncertainty] section: declare at least "
                         "one distribution (see hsea_analysis/paper.toml)")
    names = None if args.claims is None else tuple(s.strip() for s in args.claims.split(","))
    try:
        claims = _claims.study_claims(names)
    except ValueError as exc:
        raise user_error(f"--claims: {exc}") from None
    out = Path(args.out)
    from ..report.publish import OutputError, writable_folder

    try:  # before the study: a bad folder costs no time
        writable_folder(args.out)
    except OutputError as exc:
        raise user_error(str(exc)) from None
    spec = Spec(params, uncertain, args.seed, tuple(c.criterion for c in claims))
    executor = "local" if args.dask is None else "dask"
    try:
        res = run_study(spec, args.samples, chunk=args.chunk, executor=executor,
                        workers=args.workers, dask=args.dask, store=_store(args, spec),
                        progress=Progress(quiet=args.quiet))
    except (OSError, TimeoutError) as exc:
        if args.dask is None:
            raise
        raise user_error(f"--dask {args.dask}: cannot use the cluster ({exc})") from None
    summary = res.summary()
    from ..plots.uncertainty import figures
    from ..report.figures import figure_to_svg

    figs = {f.slug: figure_to_svg(f.figure) for f in figures(res)}
    out.mkdir(parents=True, exist_ok=True)
    (out / "uncertainty.json").write_text(
        json.dumps({**summary, "scatter": res.scatter}, indent=1, sort_keys=False) + "\n")
    for name, svg in figs.items():
        (out / f"{name}.svg").write_text(svg)
    (out / "uncertainty.html").write_text(_html(summary, figs))
    resumed = f", {res.resumed} from the cache" if res.resumed else ""
    print(f"uncertainty: {args.samples} samples x {summary['evaluations_per_sample']} "
          f"evaluations in {res.seconds:.1f} s{resumed}; wrote {out / 'uncertainty.json'}")
    for c in summary["claims"]:
        p = "n/a" if c["p_holds"] is None else f"{c['p_holds']:.3f}"
        print(f"  {c['id']:<24} p = {p}  95 % [{c['ci95'][0]:.3f}, {c['ci95'][1]:.3f}]")
    return 0
