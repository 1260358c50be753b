"""The report: PDF and HTML contents, self-containment, escaping, atomicity, schema, determinism.

The full report is built once per session (fixture ``report`` of conftest.py, shared with
test_golden.py) with the real analyses that this version contains; its cache lives in pytest's
cache folder, so later sessions are warm.  The cache is content-addressed (parameters, package version, analysis sources), so a
warm build is the same report a cold one gives; ``test_cold_build_is_identical`` checks
that claim itself.
"""

from __future__ import annotations

import json
import re
from html.parser import HTMLParser
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from pypdf import PdfReader

import hsea_analysis.report.stages as stages
from hsea_analysis.cli import main
from hsea_analysis.params import paper_params, parse_params
from hsea_analysis.report import OUTPUT_FILES, ReportError, build_report
from hsea_analysis.report.cache import Cache, module_closure, params_fingerprint
from hsea_analysis.report.jsonout import load_schema, validate_summary
from hsea_analysis.report.progress import Progress
from hsea_analysis.report.sections import SECTION_ORDER
from hsea_analysis.report.typst import typst_string

from _pdf import pdf_pages

PAPER_TOML = (Path(__file__).parents[1] / "hsea_analysis" / "paper.toml").read_text()
HOSTILE = 'Evil </h1><script>alert(1)</script> #set page(width: 1cm) $x^2$ *b* _i_ `r` @ref <l> [c] \\ "q" & end'


# ``cache_dir`` and ``report`` (the paper's report, built once per session) are in conftest.py


@pytest.fixture(scope="session")
def summary(report) -> dict:
    return json.loads((report / "summary.json").read_text(encoding="utf-8"))


class _Collector(HTMLParser):
    VOID = {"meta", "br", "img", "hr", "input", "link", "col", "area", "base", "source",
            "wbr", "embed", "param", "track"}

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict]] = []
        self.stack: list[str] = []
        self.errors: list[str] = []
        self.text: dict[str, list[str]] = {}
        self._in: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))
        if tag not in self.VOID:
            self.stack.append(tag)
        self._in.append(tag)

    def handle_startendtag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))

    def handle_endtag(self, tag):
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"unbalanced </{tag}>, open: {self.stack[-3:]}")
        else:
            self.stack.pop()
        if self._in and self._in[-1] == tag:
            self._in.pop()

    def handle_data(self, data):
        if self.stack:
            self.text.setdefault(self.stack[-1], []).append(data)


def _parse(path: Path) -> _Collector:
    p = _Collector()
    p.feed(path.read_text(encoding="utf-8"))
    p.close()
    return p


def _section_list(summary: dict) -> list[dict]:
    return summary["report"]["sections"]


# ----------------------------------------------------------------------------- outputs


def test_outputs_exist_and_no_temp_left(report):
    for name in OUTPUT_FILES:
        assert (report / name).stat().st_size > 0, name
    leftovers = [p.name for p in report.parent.iterdir() if ".tmp-" in p.name]
    assert leftovers == []


def test_sections_in_order(summary):
    assert [s["id"] for s in _section_list(summary)] == [sid for sid, _ in SECTION_ORDER]


def test_pdf_opens_with_pages_and_headings(report, summary, report_pages):
    reader = PdfReader(str(report / "report.pdf"))
    assert len(reader.pages) >= 3
    # typst turns every level-1 heading into a PDF outline entry, in order, with its page
    outline = [(o.title, reader.get_destination_page_number(o)) for o in reader.outline
               if not isinstance(o, list)]
    titles = [s["title"] for s in _section_list(summary)]
    # the body sections are numbered, the appendix ones (those after the HTML's appendix
    # heading) lettered under an "Appendix" entry
    html = (report / "report.html").read_text(encoding="utf-8")
    cut = html.index('<h2 class="appendix">')
    n_body = sum(html.index(f'<section id="{s["id"]}">') < cut for s in _section_list(summary))
    expected = [f"{i} {t}" for i, t in enumerate(titles[:n_body], 1)]
    expected += ["Appendix: the data behind the claims"]
    expected += [f"{chr(ord('A') + i)} {t}" for i, t in enumerate(titles[n_body:])]
    assert [t for t, _ in outline] == expected
    pages = [p for _, p in outline]
    assert pages == sorted(pages) and pages[-1] < len(reader.pages)
    # and the heading text is on the page the outline points to
    for title, page in outline:
        text = re.sub(r"\s+", " ", report_pages[page])
        assert title.split(" ", 1)[1] in text, title
    flat = " ".join(re.sub(r"\s+", " ", report_pages[p]) for p in set(pages))
    # each section that is not available says so in the PDF as well
    n_unavail = sum(s["status"] == "not-available" for s in _section_list(summary))
    assert flat.count("Not yet available in this version") >= n_unavail


def test_html_parses_and_is_self_contained(report, summary):
    p = _parse(report / "report.html")
    assert p.errors == [] and p.stack == []
    tags = {t for t, _ in p.tags}
    assert "script" not in tags and "link" not in tags and "iframe" not in tags
    for tag, attrs in p.tags:
        for name in ("src", "href", "xlink:href", "data", "action", "poster"):
            v = attrs.get(name)
            if v is not None:  # a fragment of this file, or data embedded in it
                assert v.startswith("#") or v.startswith("data:image/"), (tag, name, v[:40])
    raw = (report / "report.html").read_text(encoding="utf-8")
    assert re.findall(r"url\((?!#)", raw) == []
    assert "@import" not in raw
    ids = {attrs.get("id") for tag, attrs in p.tags if tag == "section"}
    assert ids == {s["id"] for s in _section_list(summary)}
    h2 = " ".join(p.text.get("h2", []))
    for s in _section_list(summary):
        assert s["title"] in h2
    # every id is unique across the inlined SVGs (they are prefixed per figure)
    all_ids = [attrs["id"] for _, attrs in p.tags if "id" in attrs]
    assert len(all_ids) == len(set(all_ids))


def test_html_figures_are_inline_svg_and_math_is_mathml(report, summary):
    p = _parse(report / "report.html")
    figures = [a for t, a in p.tags if t == "figure"]
    svgs = [a for t, a in p.tags if t == "svg"]
    assert len(figures) >= 1 and len(svgs) >= len(figures)
    assert any("fig3" in (a.get("id") or "") for a in figures)
    if any(c["printed"] or c["derived"] for c in summary["checks"]):
        assert any(t == "math" for t, _ in p.tags)


def test_summary_matches_schema_and_keys(summary):
    validate_summary(summary)
    for key in ("parameters", "checks", "reproducibility"):
        assert key in summary
    assert summary["parameters"] == json.loads(json.dumps(paper_params().as_dict()))
    status = {s["id"]: s["status"] for s in _section_list(summary)}
    for key, section in (("frequency", "frequency"), ("lmi", "lmi"),
                         ("simulation", "simulation"), ("validation", "validation")):
        assert (key in summary) == (status[section] == "available"), key
    rep = summary["reproducibility"]
    assert rep["parameter_file_sha256"] == paper_params().source_sha256


def test_schema_rejects_malformed_summary(summary):
    bad = json.loads(json.dumps(summary))
    bad["checks"].append({"id": "x", "equations": [1], "claim": "", "verdict": "maybe",
                          "derived": "", "evidence": "", "consequence": "", "printed": "",
                          "section": "", "error": ""})
    with pytest.raises(jsonschema.ValidationError):
        validate_summary(bad)
    bad = json.loads(json.dumps(summary))
    del bad["reproducibility"]["parameter_file_sha256"]
    with pytest.raises(jsonschema.ValidationError):
        validate_summary(bad)
    schema = load_schema()
    jsonschema.Draft202012Validator.check_schema(schema)


def test_summary_counts_agree_with_html(report, summary):
    """The [Re]/[¬Re] marks of the summary's claims table are the claims of summary.json."""
    html = (report / "report.html").read_text(encoding="utf-8")
    sect = html[html.index('<section id="summary">'):html.index('<section id="parameters">')]
    claims = summary["claims"]
    n_re = sum(c["verdict"] == "confirmed" for c in claims)
    n_nre = sum(c["verdict"] in ("erratum", "gap", "not-reproduced") for c in claims)
    # one mark per claim row, plus the legend rows of the counts table
    assert sect.count('<td class="re">[Re]</td>') == n_re + 1
    assert sect.count('<td class="nre">[¬Re]</td>') == n_nre + 3


def test_assumed_parameters_highlighted(report):
    p = _parse(report / "report.html")
    assumed_rows = [a for t, a in p.tags if t == "tr" and a.get("class") == "assumed"]
    n_assumed = sum(1 for e in paper_params().entries if e.assumed)
    assert n_assumed > 0 and len(assumed_rows) == n_assumed


# ----------------------------------------------------------------------------- behaviour


def test_two_runs_byte_identical(report, tmp_path, cache_dir):
    out = tmp_path / "again"
    build_report(paper_params(), out, quiet=True, cache_dir=cache_dir)
    for name in ("report.html", "summary.json"):
        assert (out / name).read_bytes() == (report / name).read_bytes(), name


def test_summary_only_writes_the_full_builds_summary_json_and_no_view(report, tmp_path,
                                                                      cache_dir, monkeypatch,
                                                                      capsys):
    """``hsea-report --summary-only``: every stage, summary.json byte-identical to the full
    build's, and no figure, report.html or report.pdf made."""
    import hsea_analysis.report as rep
    from hsea_analysis.report import publish

    def boom(*a, **k):
        raise AssertionError("a summary-only build made a figure or a view")

    import hsea_analysis.report.sections as sections

    for module, name in ((stages.Context, "_figures"), (stages, "figure_to_svg"),
                         (sections, "figure_to_svg"), (rep, "render_html"),
                         (rep, "render_typst")):
        monkeypatch.setattr(module, name, boom)
    out = tmp_path / "only"
    assert main(["--summary-only", "--out", str(out), "--quiet", "--cache-dir",
                 str(cache_dir)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [publish.MANIFEST, "summary.json"]
    assert (out / "summary.json").read_bytes() == (report / "summary.json").read_bytes()
    printed = capsys.readouterr().out
    assert "summary.json" in printed and "report.html" not in printed


def test_missing_counts_undrawn_figures_only_when_the_build_draws_them(report, cache_dir):
    """After a summary-only build (stage results cached, figures not drawn) a full build
    computes the figures in its worker processes: ``Context.missing`` lists the stages whose
    figures are not cached, and a summary-only build does not."""
    cache = Cache(cache_dir)
    full = stages.Context(paper_params(), cache, Progress(quiet=True))
    assert full.missing() == []  # the session's report drew everything
    keys = {full._figures_key(spec, full.stage_key(name))
            for name, spec in stages.ANALYSES.items()} - {None}
    assert keys
    real = cache.has
    cache.has = lambda key, kind="stage": key not in keys and real(key, kind)  # figures gone
    with_plots = {name for name, spec in stages.ANALYSES.items() if spec.plots}
    assert set(stages.Context(paper_params(), cache, Progress(quiet=True)).missing()) == \
        with_plots
    assert stages.Context(paper_params(), cache, Progress(quiet=True),
                          figures=False).missing() == []


def test_hostile_title_escaped(tmp_path, cache_dir, report):
    # ``report`` first: the title and the reworded assumption are not part of any stage key
    # but the uncertainty study's, so the other stages come from the session's cache
    text = PAPER_TOML.replace(
        'title = "Nie et al. HSEA force-tracking impedance control: the paper\'s parameters"',
        "title = " + json.dumps(HOSTILE), 1)
    # t_start's assumption: a parameter outside [uncertainty], whose study quotes its reasons
    text = text.replace('assumed = "Fig. 3 gives no numbers",',
                        "assumed = " + json.dumps("half of it </td><img src=x> #pagebreak() $")
                        + ",", 1)
    assert HOSTILE in parse_params(text).title
    path = tmp_path / "hostile.toml"
    path.write_text(text, encoding="utf-8")
    params = parse_params(text, str(path))
    out = tmp_path / "out"
    build_report(params, out, quiet=True, cache_dir=cache_dir)
    raw = (out / "report.html").read_text(encoding="utf-8")
    assert "<script>" not in raw and "<img src=x>" not in raw
    p = _parse(out / "report.html")
    assert p.errors == []
    assert "".join(p.text.get("h1", [])) == HOSTILE
    assert "".join(p.text.get("title", [])) == HOSTILE
    assert not any(t in ("script", "img") for t, _ in p.tags)
    # Typst: the title is shown literally (no #set took effect, no math from $...$)
    reader = PdfReader(str(out / "report.pdf"))
    text = pdf_pages(out / "report.pdf")
    first = re.sub(r"\s+", " ", text[0])
    for piece in ("</h1><script>alert(1)</script>", "#set page(width: 1cm)", "$x^2$",
                  "*b* _i_", "@ref <l> [c]", '"q" & end'):
        assert piece in first, piece
    assert float(reader.pages[0].mediabox.width) > 500  # A4, not 1 cm wide
    # the parameter table (the appendix section "Parameters and assumptions", from its first
    # page to the first page of the next section) shows the hostile assumption literally: it
    # was text, not a Typst #pagebreak() call
    top = [(o.title, reader.get_destination_page_number(o)) for o in reader.outline
           if not isinstance(o, list)]
    i = next(k for k, (t, _) in enumerate(top) if t.endswith(" Parameters and assumptions"))
    table = " ".join(text[top[i][1]:top[i + 1][1] + 1])
    assert "#pagebreak() $" in re.sub(r"\s+", " ", table)
    assert json.loads((out / "summary.json").read_text())["report"]["title"] == HOSTILE


def test_typst_string_roundtrip():
    import typst

    samples = ['a"b', "back\\slash", "#let x = 1", "$", "line\nbreak", "]) ["]
    src = "\n\n".join(f"#text({typst_string(s)})" for s in samples).encode()
    pdf = typst.compile(src, ignore_system_fonts=True)
    assert pdf.startswith(b"%PDF")


def _snapshot(out: Path) -> dict[str, bytes]:
    return {name: (out / name).read_bytes() for name in OUTPUT_FILES}


def _copy_report(report: Path, dest: Path) -> Path:
    dest.mkdir()
    for name in OUTPUT_FILES:
        (dest / name).write_bytes((report / name).read_bytes())
    return dest


def test_failing_stage_leaves_old_report(report, tmp_path, cache_dir, monkeypatch):
    """A stage raising mid-run: ReportError, old files byte-identical, no temp folder left."""
    out = _copy_report(report, tmp_path / "out")
    before = _snapshot(out)
    import hsea_analysis.report as rep

    def boom(*a, **k):
        raise ValueError("synthetic failure in the middle of the run")

    # after every analysis ran and summary.json was written to the temporary folder
    monkeypatch.setattr(rep, "render_html", boom)
    with pytest.raises(ValueError, match="synthetic failure"):
        build_report(paper_params(), out, quiet=True, cache_dir=cache_dir)
    assert _snapshot(out) == before
    assert [p for p in tmp_path.iterdir() if ".tmp-" in p.name] == []


def _available_analyses(summary):
    """Stages whose section says available; a stage without a section of its own (envelopes:
    shown inside the claims) is available when its summary.json key is there."""
    status = {s["id"]: s["status"] for s in _section_list(summary)}
    return [name for name in stages.ANALYSES
            if status.get(name, "available" if name in summary else "absent") == "available"]


def test_failing_analysis_leaves_old_report(report, summary, tmp_path, cache_dir, monkeypatch):
    """Each analysis present in this version, made to raise: clear ReportError, report kept."""
    names = _available_analyses(summary)
    # every analysis module ships in this version: none may be reported as missing
    assert sorted(names) == sorted(stages.ANALYSES)
    import importlib

    for name in names:
        spec = stages.ANALYSES[name]
        out = _copy_report(report, tmp_path / f"out-{name}")
        before = _snapshot(out)
        mod = importlib.import_module(spec.module)
        real_hash = stages.module_source_hash

        def forced_miss(*mods, _target=spec.module, _real=real_hash):
            return "forced-miss" if _target in mods else _real(*mods)

        def boom(*a, **k):
            raise RuntimeError(f"synthetic failure in {name}")

        with monkeypatch.context() as m:
            m.setattr(stages, "module_source_hash", forced_miss)
            m.setattr(mod, spec.call, boom)
            with pytest.raises(ReportError, match=f"'{name}' analysis failed.*synthetic"):
                build_report(paper_params(), out, quiet=True, cache_dir=cache_dir)
        assert _snapshot(out) == before, name
    # Ctrl-C inside analyses, in this process (jobs=1) and in worker processes (jobs=2: two
    # uncached analyses, so two workers)
    targets = [stages.ANALYSES[n] for n in names[:2]]
    out = tmp_path / f"out-{names[0]}"
    before = _snapshot(out)

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    for jobs in (1, 2):
        with monkeypatch.context() as m:
            m.setattr(stages, "module_source_hash",
                      lambda *mods, _r=stages.module_source_hash:
                      "forced-miss" if any(t.module in mods for t in targets) else _r(*mods))
            for t in targets:
                m.setattr(importlib.import_module(t.module), t.call, interrupted)
            with pytest.raises(KeyboardInterrupt):
                build_report(paper_params(), out, quiet=True, cache_dir=cache_dir, jobs=jobs)
        assert _snapshot(out) == before
    assert [p for p in tmp_path.iterdir() if ".tmp-" in p.name] == []


def test_keyboard_interrupt_during_pdf_leaves_old_report(report, tmp_path, cache_dir,
                                                         monkeypatch):
    out = _copy_report(report, tmp_path / "out")
    before = _snapshot(out)
    import hsea_analysis.report as rep

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(rep, "render_typst", interrupted)
    with pytest.raises(KeyboardInterrupt):
        build_report(paper_params(), out, quiet=True, cache_dir=cache_dir)
    assert _snapshot(out) == before
    assert [p for p in tmp_path.iterdir() if ".tmp-" in p.name] == []


def test_cli_reports_failure_cleanly(report, tmp_path, cache_dir, monkeypatch, capsys):
    out = _copy_report(report, tmp_path / "out")
    before = _snapshot(out)
    import hsea_analysis.report as rep

    def failing(*a, **k):
        raise ReportError("the 'frequency' analysis failed: synthetic")

    monkeypatch.setattr(rep, "build_report", failing)
    assert main(["--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "synthetic" in err and "left unchanged" in err and "Traceback" not in err
    assert _snapshot(out) == before
    seen = {}
    monkeypatch.setattr(rep, "build_report", lambda params, out, **kw: seen.update(kw) or out)
    assert main(["--out", str(out), "--quiet", "--no-cache", "--jobs", "1"]) == 0
    assert seen == {"quiet": True, "use_cache": False, "jobs": 1, "summary_only": False}
    assert main(["--out", str(out), "--quiet", "--summary-only"]) == 0
    assert seen["summary_only"] is True
    assert main(["--out", str(out), "--jobs", "0"]) == 2
    assert "--jobs must be" in capsys.readouterr().err


def test_absent_module_is_labelled_not_available(report, cache_dir, monkeypatch):
    """A stage whose module is absent becomes a labelled 'not yet available' section.

    lmi, whose declared input is the simulation, is absent too; the other stages the sections
    read (ledger, envelopes) come from the session's cache, which the ``report`` build filled."""
    for name, mod in (("frequency", "frequency"), ("simulation", "simulate"),
                      ("validation", "validate"), ("lmi", "lmi")):
        fake = stages._Analysis(name, f"hsea_analysis._absent_{mod}_for_test", "analyse",
                                f"hsea_analysis.plots._absent_{mod}_too")
        monkeypatch.setitem(stages.ANALYSES, name, fake)
    ctx = stages.Context(paper_params(), Cache(cache_dir), Progress(quiet=True))
    for name in ("frequency", "lmi"):
        o = ctx.analysis(name)
        assert not o.available and f"_absent_{name}_for_test" in o.reason
    from hsea_analysis.report import sections as S

    for fn in (S.section_frequency, S.section_robustness, S.section_simulation,
               S.section_validation):
        s = fn(ctx)
        assert s.status == "not-available" and s.json_key == ""
        notices = [b.text for b in s.blocks if isinstance(b, S.Notice)]
        assert notices and all("Not yet available in this version" in t for t in notices)


def test_broken_module_is_an_error(tmp_path, monkeypatch):
    """A module that exists but fails to import is not 'absent': the run stops."""
    pkg = tmp_path / "hsea_broken_pkg_for_test"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "mod.py").write_text("import a_module_that_does_not_exist_xyz\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ReportError, match="a_module_that_does_not_exist_xyz"):
        stages.import_optional("hsea_broken_pkg_for_test.mod")
    assert stages.import_optional("hsea_broken_pkg_for_test.nothing_here") is None


# ----------------------------------------------------------------------------- cache


def test_cache_key_depends_on_values_not_title():
    p = paper_params()
    base = params_fingerprint(p)
    assert params_fingerprint(p.replace("environment", K_e=2e4)) != base
    text = PAPER_TOML.replace("title = ", 'title = "other" #', 1)
    assert params_fingerprint(parse_params(text)) == base


def test_cache_key_ignores_reasons_except_for_the_stage_that_quotes_them():
    """Rewording a reason keeps every stage's key, but the uncertainty study's when one of its
    laws quotes that reason."""
    p = paper_params()
    old = p.envelopes[0].range_reason
    q = parse_params(PAPER_TOML.replace(json.dumps(old)[1:-1], "reworded", 1))
    assert q.envelopes[0].range_reason == "reworded" and q.as_dict() == p.as_dict()
    assert params_fingerprint(q) == params_fingerprint(p)
    assert params_fingerprint(q, text=True) != params_fingerprint(p, text=True)  # D_p's law
    # t_start's assumption is not quoted by any law of [uncertainty]: no key moves
    t = parse_params(PAPER_TOML.replace('assumed = "Fig. 3 gives no numbers"', 'assumed = "x"', 1))
    assert t.envelopes != p.envelopes
    assert params_fingerprint(t, text=True) == params_fingerprint(p, text=True)
    # a value change moves both
    r = p.replace("plant", D_p=2 * p.plant.D_p)
    assert params_fingerprint(r) != params_fingerprint(p)
    assert params_fingerprint(r, text=True) != params_fingerprint(p, text=True)


def test_stages_keyed_without_reasons_do_not_quote_them(report):
    """A stage whose key leaves the reasons out (``text=False``) must not copy them into its
    result, or a reworded reason would be served stale from the cache."""
    p = paper_params()
    reasons = {t for e in p.envelopes for t in (e.reason, e.range_reason) if t}
    reasons |= {u.as_dict()["reason"] for u in p.uncertain if u.as_dict().get("reason")}
    assert len(reasons) > 10
    summary = json.loads((report / "summary.json").read_text(encoding="utf-8"))
    quoting = {name for name, spec in stages.ANALYSES.items() if spec.text}
    assert quoting == {"uncertainty"}
    for name in set(stages.ANALYSES) - quoting:
        blob = json.dumps(summary.get(name), ensure_ascii=False)
        assert not [r for r in reasons if r in blob], name
    checks = json.dumps(summary["checks"], ensure_ascii=False)
    assert not [r for r in reasons if r in checks]


def test_module_closure_follows_imports():
    # model.reference imports params and model.layout; importing it runs hsea_analysis/__init__
    # (which imports _jitcache and its _sources, and params, a package whose __init__ imports
    # its five modules) and model/__init__ (which imports nothing)
    assert module_closure("hsea_analysis.model.reference") == (
        "hsea_analysis", "hsea_analysis._jitcache", "hsea_analysis._sources",
        "hsea_analysis.model", "hsea_analysis.model.layout",
        "hsea_analysis.model.reference", "hsea_analysis.params", "hsea_analysis.params.envelope",
        "hsea_analysis.params.files", "hsea_analysis.params.model",
        "hsea_analysis.params.quantity", "hsea_analysis.params.uncertainty")
    closure = module_closure("hsea_analysis.report.stages")
    for name in ("hsea_analysis.checks", "hsea_analysis.report.cache",
                 "hsea_analysis.report.figures", "hsea_analysis.report",
                 "hsea_analysis.report.html"):  # the parent package's __init__ imports html
        assert name in closure


def test_cache_roundtrip_and_disabled(tmp_path):
    c = Cache(tmp_path)
    k = c.key("stage", "a")
    assert c.get(k) == (False, None)
    assert c.put(k, {"x": [1.0, 2.0]})
    assert c.get(k) == (True, {"x": [1.0, 2.0]})
    assert c.key("stage", "b") != k
    off = Cache(tmp_path, enabled=False)
    assert off.get(k) == (False, None) and not off.has(k)
    # --no-cache: only entries written during this run (e.g. by a worker process) are read
    k2 = off.key("stage", "fresh")
    assert off.put(k2, 3) and off.written == [("stage", k2)]
    assert off.get(k2) == (False, None)
    off.trust(off.written)
    assert off.get(k2) == (True, 3) and off.get(k) == (False, None)
    (tmp_path / "stage" / f"{k}.pkl").write_bytes(b"not a pickle")
    assert c.get(k) == (False, None)  # corrupt entry: recomputed, not trusted


# ----------------------------------------------------------------------------- math


LEDGER_LIKE = [
    (r"\left(\frac{V_{1}}{A_{1}} + \frac{V_{2}}{A_{2}}\right) \beta_{e} D_{p}",
     "( frac(V_(1), A_(1)) + frac(V_(2), A_(2)) ) beta_(e) D_(p)"),
    (r"\dot{x}_{cyl} \leq \epsilon_3", 'dot(x)_("cyl") <= epsilon.alt_(3)'),
    (r"\left[\begin{matrix}x_{load} - x_{e}\\\dot{x}_{load}\end{matrix}\right]",
     '[ mat(delim: #none, x_("load") - x_(e); dot(x)_("load")) ]'),
    (r"K_sx_{cyl}", 'K_(s) x_("cyl")'),
    (r"a/b < c", "a \\/ b lt c"),
    (r"\tilde{\theta}^{T} \Gamma^{-1}", "tilde(theta)^(T) Gamma^(- 1)"),
]


@pytest.mark.parametrize("latex, expected", LEDGER_LIKE)
def test_latex_to_typst_against_hand_translation(latex, expected):
    import typst

    from hsea_analysis.report.texmath import latex_to_typst

    got = latex_to_typst(latex)
    assert got == expected
    assert typst.compile(f"$ {got} $".encode(), ignore_system_fonts=True).startswith(b"%PDF")


def test_latex_outside_subset_is_refused():
    from hsea_analysis.report.texmath import UnsupportedLatex, latex_to_typst

    for bad in (r"\frobnicate{x}", r"\begin{tikzpicture}x\end{tikzpicture}", r"\frac{a}{b"):
        with pytest.raises(UnsupportedLatex):
            latex_to_typst(bad)


def test_check_blocks_render_in_both_formats(tmp_path):
    """Printed and derived forms are typeset: MathML in HTML; typst math, mathtext or raw."""
    import sympy as sp

    from hsea_analysis.report.document import CheckBlock, Section
    from hsea_analysis.report.html import render_html
    from hsea_analysis.report.typst import compile_pdf, render_typst

    V1, V2, A1, A2, b, D = sp.symbols("V_1 V_2 A_1 A_2 beta_e D_p", positive=True)
    derived = sp.latex(b * D * (A1 / V1 + A2 / V2))
    printed = r"\left(\frac{V_1}{A_1} + \frac{V_2}{A_2}\right)\beta_e D_p"
    blocks = (
        CheckBlock("eq3-alpha", (3,), "alpha = (V1/A1 + V2/A2) beta_e D_p", "erratum", "[¬Re]",
                   printed, derived, "unit of the difference: m^3/rad ≠ N/rad", "survives"),
        CheckBlock("weird", (1,), "a formula no converter knows", "untestable", "[?]",
                   r"\frobnicate{x}", "", "none", ""),
    )
    sec = Section("ledger", "Verification ledger", blocks)
    html = render_html("T", "S", [sec], "F")
    assert html.count("<math") == 2 and "\\frobnicate" in html  # shown as escaped source
    root = tmp_path / "typ"
    root.mkdir()
    src = render_typst("T", "S", [sec], root, "F")
    assert "frac(A_(1), V_(1))" in src.replace(" ", "").replace("frac(A_(1),V_(1))",
                                                                "frac(A_(1), V_(1))")
    assert 'raw("\\\\frobnicate{x}")' in src or "math-" in src
    text = re.sub(r"\s+", " ", "".join(p.extract_text() for p in PdfReader(
        __import__("io").BytesIO(compile_pdf(src, root))).pages))
    assert "eq3-alpha" in text and "alpha = (V1/A1 + V2/A2) beta_e D_p" in text


def test_json_blocks_tables_follow_the_data():
    """Row lists, columnar sweeps (with their axis) and decimation, against hand counts."""
    from hsea_analysis.report.datatables import MAX_FULL_ROWS, MAX_TABLE_ROWS, json_blocks
    from hsea_analysis.report.document import Heading, Para, Table

    rows = [{"K_e": float(i), "stable": i % 2 == 0, "poles": {"a": 1}} for i in range(100)]
    sweep = {"values": [1.0, 2.0, 3.0], "unit": "kg",
             "phase_margin_deg": {"ideal": [10.0, 20.0, 30.0], "C1": [1.0, 2.0, 3.0]}}
    blocks = json_blocks({"rows": rows, "few": rows[:MAX_FULL_ROWS], "m_load": sweep},
                         path="x")
    tables = [b for b in blocks if isinstance(b, Table)]
    assert len(tables[0].rows) == MAX_TABLE_ROWS and tables[0].header == ("K_e (N/m)", "stable")
    assert tables[0].rows[0][0].text == "0" and tables[0].rows[-1][0].text == "99"
    assert f"({MAX_TABLE_ROWS} of 100 rows shown, evenly spaced" in tables[0].caption
    assert tables[0].caption.startswith("summary.json: x.rows")
    assert len(tables[1].rows) == MAX_FULL_ROWS
    notes = " ".join(b.text for b in blocks if isinstance(b, Para))
    assert "poles" in notes
    pm = tables[-1]
    assert pm.header == ("m_load (kg)", "Ideal inner loop", "C1")
    assert [[c.text for c in r] for r in pm.rows] == [["1", "10", "1"], ["2", "20", "2"],
                                                        ["3", "30", "3"]]
    assert [b.text for b in blocks if isinstance(b, Heading)] == [
        "rows", "few", "Sweep of m_load (kg)", "phase margin (deg)"]


def test_non_json_summary_value_is_named():
    from hsea_analysis.report.jsonout import to_jsonable

    assert to_jsonable({"a": (1, np.float64("inf"), np.int64(2))}) == {"a": [1, None, 2]}
    with pytest.raises(TypeError, match="at '/lmi/P/1'"):
        to_jsonable({"lmi": {"P": [0, object()]}})
