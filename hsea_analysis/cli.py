"""The ``hsea-report`` command line: report (default), ``check``, ``params``, ``compare``, ``repair``, ``uncertainty``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .params import Origin, ParameterError, Params, load_params, parse_set

__all__ = ["main", "UserError"]

DEFAULT_OUT = "hsea_report_out"


class UserError(Exception):
    """A mistake of the user's (bad path, bad option): printed without a traceback, exit 2."""


def _params_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", metavar="FILE", default=None,
                   help="TOML parameter file (default: the paper's set shipped with the package)")
    p.add_argument("--set", metavar="KEY=VALUE", action="append", default=[], dest="overrides",
                   help='change one parameter after the file, e.g. --set plant.K_s="20 N/mm" '
                        "(the value is read as TOML if it parses as a scalar, else as a number "
                        "with a unit); repeatable")


def _load(args: argparse.Namespace) -> Params:
    """The parameter set named by ``--params`` with the ``--set`` overrides applied."""
    overrides = dict(parse_set(text) for text in args.overrides)
    return load_params(args.params, overrides=overrides or None)


def _output(path: str, option: str, *, file: bool = False, write: bool = True) -> Path:
    """The output folder (or the file, ``file``) ``path`` checked writable before any work.

    ``write=False``: only the checks that need no writing (the report's own staging
    creates and probes its folder).

    Raises
    ------
    UserError
        Naming ``option``, the path and why it cannot be written.
    """
    from .report.publish import OutputError, check_output_path, writable_folder

    try:
        if file:
            target = check_output_path(path, option, folder=False)
            writable_folder(target.parent, option)
            return target
        return writable_folder(path, option) if write else check_output_path(path, option)
    except OutputError as exc:
        raise UserError(str(exc)) from None


def _printable(text: str, keep: str = "") -> str:
    """``text`` with control and other non-printable characters escaped (``\\x1b``, ``\\r``),
    except those in ``keep``."""
    return "".join(ch if ch.isprintable() or ch in keep else repr(ch)[1:-1] for ch in str(text))


def _error(text) -> None:
    """Print ``hsea-report: error: text`` on stderr, the file's characters escaped (a key or
    value of a parameter file can hold an ESC sequence that would reach the terminal)."""
    print(f"hsea-report: error: {_printable(text, keep=chr(10))}", file=sys.stderr)


def _parser_report() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="hsea-report",
        description="Build the full analysis (HTML, PDF and summary.json) of the HSEA controller. "
                    "Subcommands: 'hsea-report check' runs the derivation checks, "
                    "'hsea-report params' prints the parameter table, "
                    "'hsea-report compare A.toml B.toml --out DIR' compares two parameter sets.",
    )
    _params_arg(p)
    p.add_argument("--out", metavar="DIR", default=DEFAULT_OUT,
                   help=f"output folder (default: ./{DEFAULT_OUT})")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--no-cache", action="store_true", help="recompute every stage")
    p.add_argument("--cache-dir", metavar="DIR", default=None,
                   help="cache folder (default: $HSEA_CACHE_DIR, else the user's cache folder, "
                        "e.g. ~/.cache/hsea_analysis)")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="processes for the uncached analyses (default: number of CPUs)")
    p.add_argument("--summary-only", action="store_true",
                   help="write summary.json only (every analysis and verdict; no figures, "
                        "HTML or PDF); an older report.html/.pdf in --out is removed")
    return p


def _parser_check() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="hsea-report check",
        description="Re-derive the paper's equations and print the verification ledger. "
                    "Exits 0 when every check ran, 1 when any could not be computed.")
    _params_arg(p)
    p.add_argument("--json", metavar="FILE", default=None,
                   help='write {"checks": [...], "claims": [...]} to FILE (claims: those '
                        'the checks bear on, with the verdict they give)')
    return p


def _parser_params() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="hsea-report params",
        description="Print the resolved parameter table: name, SI value, unit, source or assumption.")
    _params_arg(p)
    return p


def _parser_compare() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="hsea-report compare",
        description="Build the reports of two parameter sets (into DIR/A and DIR/B) and write "
                    "DIR/compare.html, compare.pdf and compare.json: the claims whose verdict "
                    "differs, the parameters that cause it, the numbers that moved.")
    p.add_argument("a", metavar="A.toml", help="first parameter file ('paper' for the paper's set)")
    p.add_argument("b", metavar="B.toml", help="second parameter file")
    p.add_argument("--out", metavar="DIR", required=True, help="output folder")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--no-cache", action="store_true", help="recompute every stage")
    p.add_argument("--cache-dir", metavar="DIR", default=None, help="cache folder")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="processes for the uncached analyses (default: number of CPUs)")
    return p


def format_params_table(params: Params) -> str:
    """Plain-text parameter table (one row per entry), non-printable characters escaped.

    When some values were not set in the loaded file itself, each row ends with where
    it was set: ``[this file]``, ``[inherited: base.toml]``, ``[--set]`` or ``[replace]``.
    """
    rows = [("name", "value (SI)", "unit", "source / assumed")]
    mixed = any(e.set_by is not Origin.FILE for e in params.entries)
    for e in params.entries:
        origin = f"source: {e.source}" if e.source else f"ASSUMED: {e.assumed}" if e.assumed else "-"
        if mixed:
            origin += ("  [this file]" if e.set_by is Origin.FILE else
                       f"  [inherited: {e.origin}]" if e.set_by is Origin.INHERITED else
                       f"  [{e.set_by.value}]")
        rows.append((f"{e.section}.{e.name}", f"{e.value:.6g}", e.unit or "1",
                     _printable(origin)))
    w = [max(len(r[i]) for r in rows) for i in range(3)]
    lines = [f"{r[0]:<{w[0]}}  {r[1]:>{w[1]}}  {r[2]:<{w[2]}}  {r[3]}" for r in rows]
    lines.insert(1, "-" * (sum(w) + 6 + 16))
    head = f"{_printable(params.title)}\n({_printable(params.source_path)})\n"
    return head + "\n".join(lines)


def _cmd_params(argv: list[str]) -> int:
    args = _parser_params().parse_args(argv)
    params = _load(args)
    print(format_params_table(params))
    return 0


def _cmd_check(argv: list[str]) -> int:
    args = _parser_check().parse_args(argv)
    params = _load(args)
    if args.json is not None:  # before the checks run: a bad path costs no time
        _output(args.json, "check --json", file=True)
    from .ledger import run_checks, format_ledger, write_ledger_json

    checks = run_checks(params)
    print(format_ledger(checks))
    if args.json:
        try:
            from .envelopes import enveloped_claims

            write_ledger_json(checks, Path(args.json), enveloped_claims())
        except OSError as exc:
            raise UserError(f"check --json {args.json}: cannot write the file: "
                            f"{exc.strerror or exc}") from exc
    failed = [c for c in checks if c.error]
    return 1 if failed else 0


def _cmd_report(argv: list[str]) -> int:
    args = _parser_report().parse_args(argv)
    if args.jobs is not None and args.jobs < 1:
        raise UserError(f"--jobs must be a whole number >= 1; got {args.jobs}")
    _output(args.out, "--out", write=False)  # an empty --out is not the current folder
    params = _load(args)
    from .report import OutputError, ReportError, build_report

    extra = {"cache_dir": Path(args.cache_dir)} if args.cache_dir else {}
    try:
        out = build_report(params, Path(args.out), quiet=args.quiet,
                           use_cache=not args.no_cache, jobs=args.jobs,
                           summary_only=args.summary_only, **extra)
    except OutputError as exc:
        _error(exc)
        return 2
    except ReportError as exc:
        _error(f"{exc}\nhsea-report: the previous report in {args.out} (if any) was left "
               "unchanged")
        return 1
    print(finished_message(out))
    return 0


def _cmd_compare(argv: list[str]) -> int:
    args = _parser_compare().parse_args(argv)
    if args.jobs is not None and args.jobs < 1:
        raise UserError(f"--jobs must be a whole number >= 1; got {args.jobs}")
    _output(args.out, "--out", write=False)
    # both files are checked before anything is built: a mistake in B costs no time
    sets = [load_params(None if f == "paper" and not Path(f).exists() else f)
            for f in (args.a, args.b)]
    from .report import OutputError, ReportError
    from .report.compare_render import build_compare

    out = Path(args.out)
    extra = {"cache_dir": Path(args.cache_dir)} if args.cache_dir else {}
    try:
        cmp = build_compare(sets, [f"{f} ({s.title})" for f, s in zip((args.a, args.b), sets)],
                            out, quiet=args.quiet, use_cache=not args.no_cache, jobs=args.jobs,
                            **extra)
    except OutputError as exc:
        _error(exc)
        return 2
    except ReportError as exc:
        _error(exc)
        return 1
    n = len(cmp.claims)
    print(f"wrote {out}/compare.html, compare.pdf, compare.json (reports in {out}/A, {out}/B)\n"
          f"{n} of {cmp.n_claims} claims change verdict"
          + (": " + ", ".join(f"{c.id} ({c.verdict_a} -> {c.verdict_b})" for c in cmp.claims)
             if n else "")
          + f"; {len(cmp.parameters)} parameters differ"
          + (": " + ", ".join(p.key for p in cmp.parameters) if cmp.parameters else ""))
    return 0


def _cmd_repair(argv: list[str]) -> int:
    p = argparse.ArgumentParser(
        prog="hsea-report repair",
        description="For each failing claim, the nearest change of the designer's choices "
                    "that makes it hold, verified; writes DIR/repairs.json and one TOML per repair.")
    _params_arg(p)
    p.add_argument("--out", metavar="DIR", required=True, help="output folder")
    args = p.parse_args(argv)
    _output(args.out, "repair --out")  # a repair run takes minutes: fail before it
    from .repair.run import main as repair_main

    return repair_main(args.params, dict(parse_set(t) for t in args.overrides), Path(args.out))


def _size(n: int) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000
    return f"{n} B"  # pragma: no cover


def finished_message(out: Path) -> str:
    """What ``hsea-report`` prints at the end: the three files, their sizes, the headline
    (the claims of the paper by verdict, and the checks behind them)."""
    import json

    from .report import OUTPUT_FILES

    lines = [f"wrote {out}/"]
    for name in OUTPUT_FILES:
        if (out / name).exists():  # summary.json alone after --summary-only
            lines.append(f"  {name:<13} {_size((out / name).stat().st_size):>9}")
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    claims = summary.get("claims", [])
    counts: dict[str, int] = {}
    for c in claims:
        counts[c["verdict"]] = counts.get(c["verdict"], 0) + 1
    others = ", ".join(f"{n} {v}" for v, n in sorted(counts.items()) if v != "confirmed")
    tools = summary.get("toolkit_validation", [])
    lines.append(f"{len(claims)} claims of the paper: {counts.get('confirmed', 0)} confirmed, "
                 f"{len(claims) - counts.get('confirmed', 0)} not ({others or 'none'}); "
                 f"from {len(summary.get('checks', []))} checks, of which {len(tools)} toolkit "
                 f"validations ({sum(t['passed'] for t in tools)} passed)")
    return "\n".join(lines)


def _cmd_uncertainty(argv: list[str]) -> int:
    from .uncertainty.command import parser, run

    args = parser(_params_arg).parse_args(argv)
    return run(args, _load(args), UserError)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hsea-report``; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    commands = {"check": _cmd_check, "params": _cmd_params, "compare": _cmd_compare,
                "repair": _cmd_repair, "uncertainty": _cmd_uncertainty}
    try:
        if argv and argv[0] in commands:
            return commands[argv[0]](argv[1:])
        return _cmd_report(argv)
    except (ParameterError, UserError) as exc:
        _error(exc)
        return 2
    except OSError as exc:  # reading --params (a symlink loop, a folder, no permission)
        _error(f"{exc.filename or ''}: {exc.strerror or exc}")
        return 2
    except KeyboardInterrupt as exc:  # SIGINT, or SIGTERM (report.Interrupted)
        print("hsea-report: interrupted; the previous report (if any) was left unchanged",
              file=sys.stderr)
        return 128 + getattr(exc, "signum", 2)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
