"""Output faults and the publishing of the three files (issue 17, issue 10 item 3).

Builds here run the ledger only (the other analyses are made 'not part of this version'),
so each takes seconds.  Read-only and full filesystems are real tmpfs mounts (the tests
skip, saying why, where mounting is not permitted).  The analysis cache is the run's
(tests/conftest.py: the user's config and cache folders point into a temporary folder).
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import hsea_analysis.report as rep
from hsea_analysis.cli import main
from hsea_analysis.params import parse_params
from hsea_analysis.report import (
    OUTPUT_FILES,
    OutputError,
    ReportError,
    build_report,
    publish,
    stages,
)

from _pdf import pdf_pages

PAPER_TOML = (Path(__file__).parents[1] / "hsea_analysis" / "paper.toml").read_text()


@pytest.fixture(scope="module")
def env(tmp_path_factory, cache_dir):
    """A private cache home and a ledger-only report, for the whole module.  The analysis
    cache is the run's (conftest: new signing key, this run's sources), so the ledger's
    sympy derivations are read from it instead of derived again for this module."""
    base = tmp_path_factory.mktemp("faults-env")
    with pytest.MonkeyPatch.context() as m:
        m.setenv("XDG_CACHE_HOME", str(base / "xdg-cache"))
        m.setenv("HSEA_CACHE_DIR", str(cache_dir))
        for name in stages.ANALYSES:
            if name != "ledger":
                m.setitem(stages.ANALYSES, name, stages._Analysis(
                    name, f"hsea_analysis._absent_{name}_for_test", "analyse", ""))
        yield base


def _params(title: str):
    return parse_params(PAPER_TOML.replace("title = ", f'title = "{title}" #', 1))


def _ids(out: Path) -> dict:
    """The build id each of the three files carries."""
    summary = json.loads((out / "summary.json").read_text())
    html = (out / "report.html").read_text()
    text = pdf_pages(out / "report.pdf", stop=1)[0]
    import re

    hid = re.search(r"build ([0-9a-f]{16})", html)
    pid = re.search(r"build ([0-9a-f]{16})", text)
    return {"summary.json": summary["report"]["build_id"],
            "report.html": hid.group(1) if hid else None,
            "report.pdf": pid.group(1) if pid else None}


def _consistent(out: Path) -> str:
    ids = _ids(out)
    assert len(set(ids.values())) == 1, ids
    return ids["summary.json"]


def _snapshot(out: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(out.iterdir()) if p.is_file()}


def _leftovers(folder: Path) -> list[str]:
    return [p.name for p in folder.iterdir() if ".tmp-" in p.name or ".old-" in p.name
            or p.name.startswith(".hsea-stage-")]


def _mount_tmpfs(where: Path, size: str) -> None:
    where.mkdir(parents=True, exist_ok=True)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
                       capture_output=True, text=True, check=False)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({r.stderr.strip() or r.returncode})")


def _umount(where: Path) -> None:
    subprocess.run(["umount", "-l", str(where)], check=False)


def _forbid(monkeypatch, *targets) -> None:
    """Make each ``(module, name)`` raise: the work must not start."""
    def boom(*a, **k):
        raise AssertionError("the work ran although the output fault is known up front")

    for module, name in targets:
        monkeypatch.setattr(module, name, boom)


@pytest.fixture
def no_compute(monkeypatch):
    """Fail the test if the analyses start (a fault must be found before computing)."""
    _forbid(monkeypatch, (rep, "prefetch"), (rep, "build_sections"))


# ----------------------------------------------------------------------------- publishing


def test_build_id_in_all_three_and_swap(env, tmp_path):
    out = tmp_path / "out"
    build_report(_params("A"), out, quiet=True)
    a = _consistent(out)
    build_report(_params("B"), out, quiet=True)
    b = _consistent(out)
    assert a != b and _leftovers(tmp_path) == []
    man = publish.read_manifest(out)
    assert man["state"] == "complete" and man["build_id"] == b
    assert sorted(os.listdir(out)) == sorted((*OUTPUT_FILES, publish.MANIFEST))


def test_two_rename_swap_failing_halfway_keeps_old_set(env, tmp_path, monkeypatch):
    out = tmp_path / "out"
    build_report(_params("A"), out, quiet=True)
    a, before = _consistent(out), _snapshot(out)
    monkeypatch.setattr(publish, "exchange", lambda x, y: False)  # the two-rename dance
    real, calls = os.rename, []

    def flaky(src, dst, *args, **kw):
        calls.append((src, dst))
        if len(calls) == 2:
            raise OSError(errno.EIO, "Input/output error (injected)", str(src))
        return real(src, dst, *args, **kw)

    monkeypatch.setattr(publish.os, "rename", flaky)
    with pytest.raises(OutputError, match="injected"):
        build_report(_params("B"), out, quiet=True)
    assert len(calls) == 3  # out -> .old, (new -> out fails), .old -> out
    assert _snapshot(out) == before and _consistent(out) == a
    assert _leftovers(tmp_path) == []
    monkeypatch.setattr(publish.os, "rename", real)
    build_report(_params("B"), out, quiet=True)
    assert _consistent(out) != a and _leftovers(tmp_path) == []


def test_user_files_survive_and_inplace_failure_is_repaired(env, tmp_path, monkeypatch):
    """A notes.txt in --out: replaced in place under the manifest, never deleted.  A failure
    after the first file leaves a set the manifest marks; the next run completes it."""
    out = tmp_path / "out"
    build_report(_params("A"), out, quiet=True)
    a = _consistent(out)
    (out / "notes.txt").write_text("mine")
    real, calls = os.replace, []

    def flaky(src, dst, *args, **kw):
        calls.append(Path(dst).name)
        if Path(dst).name == "report.pdf":
            raise OSError(errno.EIO, "Input/output error (injected)", str(dst))
        return real(src, dst, *args, **kw)

    monkeypatch.setattr(publish.os, "replace", flaky)
    with pytest.raises(OutputError, match="injected"):
        build_report(_params("B"), out, quiet=True)
    monkeypatch.setattr(publish.os, "replace", real)
    ids = _ids(out)
    assert ids["summary.json"] == a and ids["report.html"] != a  # mixed, and it shows:
    man = publish.read_manifest(out)
    assert man["state"] == "replacing" and man["build_id"] == ids["report.html"]
    assert (out / "notes.txt").read_text() == "mine"
    # the next run (its owner is now dead) completes the set from the kept staging folder
    monkeypatch.setattr(publish, "pid_alive", lambda pid: pid != os.getpid())
    st = publish.Staging(out, quiet=True)
    st.create()
    st.discard()
    assert _consistent(out) == man["build_id"] and publish.read_manifest(out)["state"] == "complete"
    assert any("completed the report set" in n for n in st.notes)
    assert _leftovers(tmp_path) == [] and (out / "notes.txt").read_text() == "mine"


def _no_views(monkeypatch):
    """Fail if a figure, report.html or report.pdf is made (a summary-only build)."""
    import hsea_analysis.report.sections as sections

    _forbid(monkeypatch, (stages, "figure_to_svg"), (sections, "figure_to_svg"),
            (rep, "render_html"), (rep, "render_typst"))


@pytest.mark.parametrize("user_file", [False, True], ids=["swap", "in-place"])
def test_summary_only_publishes_summary_json_alone(env, tmp_path, monkeypatch, user_file):
    """--summary-only after a full build: summary.json (the full build's bytes) and the
    manifest are all the tool leaves; the older report.html/.pdf go with the publication
    (folder swap, or in place beside a file of the user's), never a mixed folder."""
    out = tmp_path / "out"
    build_report(_params("A"), out, quiet=True)
    full = (out / "summary.json").read_bytes()
    if user_file:
        (out / "notes.txt").write_text("mine")
    with monkeypatch.context() as m:
        _no_views(m)
        build_report(_params("A"), out, quiet=True, summary_only=True)
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted([publish.MANIFEST, "summary.json", *(["notes.txt"] * user_file)])
    assert (out / "summary.json").read_bytes() == full
    man = publish.read_manifest(out)
    assert man["state"] == "complete" and man["build_id"] == json.loads(full)["report"]["build_id"]
    assert man["files"] == {"summary.json": hashlib.sha256(full).hexdigest(),
                            "report.html": None, "report.pdf": None}
    assert _leftovers(tmp_path) == [] and _leftovers(out) == []
    build_report(_params("B"), out, quiet=True)  # and a full build brings the three back
    assert _consistent(out) and (not user_file or (out / "notes.txt").read_text() == "mine")


def test_summary_only_reaches_the_forked_workers(env, tmp_path, monkeypatch):
    """The stage a summary-only build computes runs in a forked worker told to draw no
    figures (``stages._child``'s last argument)."""
    seen = tmp_path / "figures-arg"
    real = stages._child

    def spy(*args):  # runs in the forked child
        seen.write_text(repr(args[-1]))
        return real(*args)

    monkeypatch.setattr(stages, "_child", spy)
    p = _params("worker flag")
    p = p.replace(**{"plant.K_s": p.plant.K_s * 1.0123})  # a ledger stage no build cached
    build_report(p, tmp_path / "out", quiet=True, summary_only=True)
    assert seen.read_text() == "False"


def test_a_summary_only_run_dying_in_place_is_completed_without_the_older_files(
        env, tmp_path, monkeypatch):
    """Killed (here: an I/O error) after replacing summary.json in place but before removing
    the older report.pdf: the manifest says 'replacing' and lists the views as absent; the
    next run completes the set by removing them, not by keeping a mixed folder."""
    out = tmp_path / "out"
    build_report(_params("A"), out, quiet=True)
    (out / "notes.txt").write_text("mine")
    real = os.unlink

    def flaky(path, *a, **k):
        if Path(path).parent == out and Path(path).name == "report.pdf":
            raise OSError(errno.EIO, "Input/output error (injected)", str(path))
        return real(path, *a, **k)

    monkeypatch.setattr(publish.os, "unlink", flaky)
    with pytest.raises(OutputError, match="injected"):
        build_report(_params("B"), out, quiet=True, summary_only=True)
    monkeypatch.setattr(publish.os, "unlink", real)
    assert (out / "report.pdf").exists() and not (out / "report.html").exists()
    man = publish.read_manifest(out)
    assert man["state"] == "replacing" and man["files"]["report.pdf"] is None
    monkeypatch.setattr(publish, "pid_alive", lambda pid: pid != os.getpid())
    st = publish.Staging(out, quiet=True)
    st.create()
    st.discard()
    assert sorted(p.name for p in out.iterdir()) == [publish.MANIFEST, "notes.txt",
                                                     "summary.json"]
    assert publish.read_manifest(out)["state"] == "complete"
    assert json.loads((out / "summary.json").read_text())["report"]["build_id"] == \
        man["build_id"]


def _dead_set(tmp_path, out_files: dict, staged: dict, manifest_files: dict) -> Path:
    """--out as a run that died replacing it in place left it: ``out_files`` in --out, a
    'replacing' manifest of a dead pid listing ``manifest_files`` (name: bytes, or None for
    a file absent from that set), and its staging folder holding ``staged`` (none: gone)."""
    out = tmp_path / "out"
    out.mkdir()
    for n, data in out_files.items():
        (out / n).write_bytes(data)
    stage = tmp_path / ".out.tmp-999999999-dead"
    if staged:
        stage.mkdir()
        for n, data in staged.items():
            (stage / n).write_bytes(data)
    man = {"build_id": "dead", "pid": 999999999, "stage": str(stage), "state": "replacing",
           "files": {n: None if d is None else hashlib.sha256(d).hexdigest()
                     for n, d in manifest_files.items()}}
    (out / publish.MANIFEST).write_text(json.dumps(man), encoding="utf-8")
    return out


def test_a_summary_only_run_completes_a_dead_full_set_with_all_its_files(env, tmp_path):
    """A summary-only run that finds a dead full build's half-replaced set completes all
    three of its files (not summary.json alone, calling a mixed html/pdf pair complete)."""
    new = {n: f"new {n}".encode() for n in OUTPUT_FILES}
    out = _dead_set(tmp_path, {"report.html": new["report.html"], "report.pdf": b"old pdf",
                               "summary.json": b"old summary", "notes.txt": b"mine"},
                    {"report.pdf": new["report.pdf"], "summary.json": new["summary.json"]},
                    new)
    st = publish.Staging(out, quiet=True, files=("summary.json",),
                         drops=("report.html", "report.pdf"))
    st.recover()
    assert {n: (out / n).read_bytes() for n in OUTPUT_FILES} == new
    assert publish.read_manifest(out)["state"] == "complete"
    assert (out / "notes.txt").read_bytes() == b"mine"


def test_a_dead_summary_only_set_that_cannot_be_completed_keeps_the_older_files(env, tmp_path):
    """A dead summary-only run whose summary.json never reached --out and whose staging
    folder is gone: the older report.html/.pdf are kept (the run replaces the set), not
    removed before the set is known to be completable."""
    out = _dead_set(tmp_path, {"report.html": b"old html", "report.pdf": b"old pdf",
                               "summary.json": b"old summary"}, {},
                    {"summary.json": b"new summary", "report.html": None, "report.pdf": None})
    st = publish.Staging(out, quiet=True)
    st.recover()
    assert (out / "report.html").read_bytes() == b"old html"
    assert (out / "report.pdf").read_bytes() == b"old pdf"
    assert any("mixed set" in n for n in st.notes), st.notes
    # a folder where a dropped file was: a mixed set too, not a raw OSError at start-up
    (out / "report.pdf").unlink()
    (out / "report.pdf").mkdir()
    (out / "summary.json").write_bytes(b"new summary")
    st = publish.Staging(out, quiet=True)
    st.recover()
    assert any("mixed set" in n for n in st.notes), st.notes


def test_dead_runs_are_cleaned_and_a_lost_folder_restored(env, tmp_path):
    out = tmp_path / "out"
    build_report(_params("A"), out, quiet=True)
    a, before = _consistent(out), _snapshot(out)
    dead_tmp = tmp_path / ".out.tmp-999999999-abc"
    dead_tmp.mkdir()
    (dead_tmp / "report.html").write_text("half")
    live_tmp = tmp_path / ".out.tmp-1-abc"  # pid 1 is alive: not ours to remove
    live_tmp.mkdir()
    publish.Staging(out, quiet=True).recover()
    assert not dead_tmp.exists() and live_tmp.exists()
    live_tmp.rmdir()
    # killed between the two renames: --out missing, the old set under .out.old-<pid>-*
    os.rename(out, tmp_path / ".out.old-999999999-xyz")
    st = publish.Staging(out, quiet=True)
    st.recover()
    assert _snapshot(out) == before and _consistent(out) == a and _leftovers(tmp_path) == []


# ----------------------------------------------------------------------------- faults


def test_out_under_a_file_and_pseudo_fs(env, tmp_path, capsys, no_compute):
    (tmp_path / "file").write_text("x")
    cases = [(tmp_path / "file" / "out", "a part of the path is a file"),
             (tmp_path / "file", "exists and is not a folder"),
             (Path("/proc/hsea_out"), "pseudo-filesystem"),
             (Path("/sys/kernel/hsea_out"), "pseudo-filesystem")]
    for out, why in cases:
        if why == "pseudo-filesystem" and publish.fs_type(out) not in publish.PSEUDO_FS:
            continue  # not Linux, or /proc not mounted
        assert main(["--out", str(out), "--quiet"]) == 2, out
        err = capsys.readouterr().err
        assert why in err and "Traceback" not in err, err


def test_read_only_out_and_parent(env, tmp_path, capsys, no_compute):
    mnt = tmp_path / "ro"
    _mount_tmpfs(mnt, "4m")
    try:
        (mnt / "out").mkdir()
        for n in OUTPUT_FILES:
            (mnt / "out" / n).write_text(f"old {n}")
        subprocess.run(["mount", "-o", "remount,ro", str(mnt)], check=True)
        before = _snapshot(mnt / "out")
        for out in (mnt / "out", mnt / "new" / "out"):
            assert main(["--out", str(out), "--quiet"]) == 2
            err = capsys.readouterr().err
            assert "read-only" in err and str(mnt) in err and "Traceback" not in err, err
        assert _snapshot(mnt / "out") == before
    finally:
        _umount(mnt)


def test_full_disk_up_front(env, tmp_path, capsys, no_compute):
    mnt = tmp_path / "small"
    _mount_tmpfs(mnt, "64k")
    try:
        assert main(["--out", str(mnt / "out"), "--quiet"]) == 2
        err = capsys.readouterr().err
        assert "MB free" in err and "Traceback" not in err, err
        assert os.listdir(mnt) == []
    finally:
        _umount(mnt)


def test_full_disk_while_writing_keeps_old_report(env, tmp_path, capsys, monkeypatch):
    """The free-space estimate passes (set to 0) but the disk fills while writing: exit 2,
    the previous report byte-identical, no temporary file left on the small filesystem."""
    mnt = tmp_path / "small"
    _mount_tmpfs(mnt, "256k")
    try:
        out = mnt / "out"
        out.mkdir()
        for n in OUTPUT_FILES:
            (out / n).write_text(f"old {n}")
        before = _snapshot(out)
        monkeypatch.setattr(publish, "MIN_FREE_BYTES", 0)
        assert main(["--out", str(out), "--quiet"]) == 2
        err = capsys.readouterr().err
        assert "the filesystem is full" in err and "Traceback" not in err, err
        assert _snapshot(out) == before and sorted(os.listdir(mnt)) == ["out"]
    finally:
        _umount(mnt)


def test_out_is_a_mount_point(env, tmp_path):
    """--out on another filesystem than its parent: replaced inside under the manifest."""
    out = tmp_path / "parent" / "out"
    _mount_tmpfs(out, "64m")
    try:
        (out / "notes.txt").write_text("mine")
        build_report(_params("A"), out, quiet=True)
        a = _consistent(out)
        build_report(_params("B"), out, quiet=True)
        assert _consistent(out) != a and publish.read_manifest(out)["state"] == "complete"
        assert (out / "notes.txt").read_text() == "mine"
        assert _leftovers(out) == [] and _leftovers(out.parent) == []
    finally:
        _umount(out)


def test_check_json_folder_and_symlink_loop_params(env, tmp_path, capsys, monkeypatch):
    from hsea_analysis import ledger

    monkeypatch.setattr(ledger, "run_checks", lambda p: pytest.fail("checks ran"))
    assert main(["check", "--json", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "is a folder" in err and str(tmp_path) in err and "Traceback" not in err
    loop = tmp_path / "loop.toml"
    loop.symlink_to(tmp_path / "loop2.toml")
    (tmp_path / "loop2.toml").symlink_to(loop)
    for argv in (["--params", str(loop), "--quiet", "--out", str(tmp_path / "o")],
                 ["params", "--params", str(loop)], ["check", "--params", str(loop)]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert "loop.toml" in err and "Traceback" not in err, err


# ----------------------------------------------------------------------------- issue 10.3


def test_schema_machinery_failure_is_not_a_schema_mismatch(monkeypatch):
    summary = {"report": {}}
    monkeypatch.setitem(sys.modules, "jsonschema", None)  # import jsonschema -> ImportError
    with pytest.raises(ReportError) as exc:
        rep._validated(summary)
    msg = str(exc.value)
    assert "jsonschema" in msg and "importing" in msg and "does not match" not in msg
    monkeypatch.delitem(sys.modules, "jsonschema")
    from hsea_analysis.report import jsonout

    def broken():
        raise KeyError("synthetic bug")

    monkeypatch.setattr(jsonout, "load_schema", broken)
    with pytest.raises(ReportError) as exc:
        rep._validated(summary)
    msg = str(exc.value)
    assert "KeyError" in msg and "internal error" in msg and "does not match" not in msg


def test_schema_violation_names_the_json_path():
    with pytest.raises(ReportError, match=r"does not match .*schema.json at '/reproducibility':"
                                          r" 'package_version' is a required property"):
        rep._validated({"parameters": {"plant": {"K_s": 1.0}}, "checks": [], "claims": [],
                        "toolkit_validation": [], "reproducibility": {},
                        "report": {"title": "t", "sections": []}})


# ----------------------------------------------------------------------------- compare set


def _compare(out: Path, a: str = "A", b: str = "B"):
    from hsea_analysis.report.compare_render import build_compare

    return build_compare([_params(a), _params(b)], [a, b], out, quiet=True)


def _tree(out: Path) -> dict:
    """Every file under ``out`` (relative path -> bytes)."""
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*"))
            if p.is_file()}


def _compare_consistent(out: Path) -> str:
    """The compare id the three files carry (asserted equal), and A/ and B/ are whole sets."""
    import re

    text = "\n".join(pdf_pages(out / "compare.pdf"))
    hid = re.search(r"compare ([0-9a-f]{16})", (out / "compare.html").read_text())
    pid = re.search(r"compare ([0-9a-f]{16})", text)
    ids = {"compare.json": json.loads((out / "compare.json").read_text())["compare_id"],
           "compare.html": hid and hid.group(1), "compare.pdf": pid and pid.group(1)}
    assert len(set(ids.values())) == 1, ids
    _consistent(out / "A")
    _consistent(out / "B")
    return ids["compare.json"]


def test_compare_set_carries_one_id_and_is_published_by_one_folder_swap(env, tmp_path,
                                                                         monkeypatch):
    from hsea_analysis.report.compare_render import COMPARE_FILES

    out = tmp_path / "out"
    _compare(out, "A1", "B1")
    first = _compare_consistent(out)
    real, swaps = publish.exchange, []
    monkeypatch.setattr(publish, "exchange", lambda x, y: swaps.append((x, y)) or real(x, y))
    _compare(out, "A2", "B2")
    second = _compare_consistent(out)
    assert first != second
    assert [Path(y) for _x, y in swaps] == [out]  # the reports A/, B/ came in with that swap
    man = publish.read_manifest(out)
    assert man["state"] == "complete" and man["build_id"] == second
    assert set(man["files"]) == set(COMPARE_FILES)
    assert sorted(os.listdir(out)) == sorted((*COMPARE_FILES, "A", "B", publish.MANIFEST))
    title = json.loads((out / "A" / "summary.json").read_text())["report"]["title"]
    assert title == "A2" and _leftovers(tmp_path) == [] and _leftovers(out) == []


def test_compare_failure_mid_write_or_mid_swap_keeps_the_old_set(env, tmp_path, monkeypatch):
    from hsea_analysis.report import typst as typst_mod

    out = tmp_path / "out"
    _compare(out, "A1", "B1")
    old, before = _compare_consistent(out), _tree(out)
    real_pdf = typst_mod.compile_pdf

    def failing_pdf(source, build, *a, **k):  # compare.json and .html are written by now
        if Path(build).name == ".compare-typst":
            raise OSError(errno.EIO, "Input/output error (injected)", str(build))
        return real_pdf(source, build, *a, **k)

    monkeypatch.setattr(typst_mod, "compile_pdf", failing_pdf)
    with pytest.raises(OutputError, match="injected"):
        _compare(out, "A2", "B2")
    assert _tree(out) == before and _compare_consistent(out) == old
    assert _leftovers(tmp_path) == []
    monkeypatch.setattr(typst_mod, "compile_pdf", real_pdf)
    # the two-rename swap failing at its second rename rolls back
    monkeypatch.setattr(publish, "exchange", lambda x, y: False)
    real_rename = os.rename

    def flaky(src, dst, *args, **kw):
        if Path(dst) == out and Path(src).name.startswith(".out.tmp-"):
            raise OSError(errno.EIO, "Input/output error (injected)", str(src))
        return real_rename(src, dst, *args, **kw)

    monkeypatch.setattr(publish.os, "rename", flaky)
    with pytest.raises(OutputError, match="injected"):
        _compare(out, "A2", "B2")
    assert _tree(out) == before and _leftovers(tmp_path) == []


def test_compare_keeps_user_files_and_cleans_dead_runs(env, tmp_path):
    out = tmp_path / "out"
    _compare(out, "A1", "B1")
    old = _compare_consistent(out)
    (out / "notes.txt").write_text("mine")
    (out / "A" / "mine.txt").write_text("also mine")
    dead = tmp_path / ".out.tmp-999999999-abc"
    dead.mkdir()
    (dead / "compare.html").write_text("half")
    _compare(out, "A2", "B2")
    assert _compare_consistent(out) != old and publish.read_manifest(out)["state"] == "complete"
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / "A" / "mine.txt").read_text() == "also mine"
    assert not dead.exists() and _leftovers(tmp_path) == [] and _leftovers(out) == []


def test_compare_into_read_only_out(env, tmp_path, capsys, no_compute):
    mnt = tmp_path / "ro"
    _mount_tmpfs(mnt, "4m")
    try:
        (mnt / "out" / "A").mkdir(parents=True)
        (mnt / "out" / "compare.html").write_text("old")
        subprocess.run(["mount", "-o", "remount,ro", str(mnt)], check=True)
        before = _tree(mnt / "out")
        for out in (mnt / "out", mnt / "new" / "out"):
            assert main(["compare", "paper", "paper", "--out", str(out), "--quiet"]) == 2
            err = capsys.readouterr().err
            assert "read-only" in err and str(mnt) in err and "Traceback" not in err, err
        assert _tree(mnt / "out") == before
    finally:
        _umount(mnt)


# ------------------------------------------------------- the other commands' output paths
# round 7 (fuzz): repair --out and uncertainty --out in a read-only place, under a file or on
# /proc failed only after the computation (23 s for repair, the whole study for uncertainty)
# with "Not a directory" and no option named; check --json under a file failed after the
# checks with "File exists"; check --json "" wrote nothing and exited 0; --out "" built the
# report into the current folder


@pytest.fixture
def no_command_work(monkeypatch):
    """Fail the test if check's ledger, repair's search or the study starts."""
    import hsea_analysis.ledger as ledger
    import hsea_analysis.repair.run as repair_run
    import hsea_analysis.uncertainty.command as unc_cmd

    _forbid(monkeypatch, (ledger, "run_checks"), (repair_run, "repair_all"),
            (unc_cmd, "run_study"), (rep, "build_report"))


_COMMANDS = {
    "check": lambda p: ["check", "--json", str(p) if p == "" else str(p / "ledger.json")],
    "repair": lambda p: ["repair", "--out", str(p)],
    "uncertainty": lambda p: ["uncertainty", "--out", str(p), "--samples", "2", "--no-cache"],
    "report": lambda p: ["--out", str(p), "--quiet"],
}


@pytest.mark.parametrize("command", sorted(_COMMANDS))
@pytest.mark.parametrize("where, expect", [
    ("under-a-file", r"a part of the path is a file, not a folder \(.*afile\)"),
    ("proc", r"is on the proc pseudo-filesystem"),
    ("empty", r"the path is empty"),
])
def test_bad_output_path_fails_before_the_work(tmp_path, capsys, no_command_work, command,
                                               where, expect):
    (tmp_path / "afile").write_text("x")
    path = {"under-a-file": tmp_path / "afile" / "sub", "proc": Path("/proc/hsea-out"),
            "empty": ""}[where]
    argv = _COMMANDS[command](path)
    option = {"check": "check --json", "repair": "repair --out"}.get(command, "--out")
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert re.search(rf"error: {re.escape(option)}\b.*{expect}", err), err
    assert "Traceback" not in err


@pytest.mark.parametrize("command", ["check", "repair", "uncertainty"])
def test_read_only_output_fails_before_the_work(tmp_path, capsys, no_command_work, command):
    mnt = tmp_path / "ro"
    _mount_tmpfs(mnt, "1m")
    try:
        subprocess.run(["mount", "-o", "remount,ro", str(mnt)], check=True)
        assert main(_COMMANDS[command](mnt / "out")) == 2
        err = capsys.readouterr().err
        assert "read-only" in err and str(mnt) in err and "Traceback" not in err, err
    finally:
        _umount(mnt)
