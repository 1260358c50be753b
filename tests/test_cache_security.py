"""The analysis cache cannot run code and cannot lie (issue 17).

Every entry is authenticated with HMAC-SHA256 under a per-user key before it is unpickled;
a planted pickle (whose ``__reduce__`` would create a marker file), a tampered entry or one
of the wrong shape is a miss, recomputed and reported, never code run or a crash.  Nothing
here touches the real user's cache or config: ``XDG_CACHE_HOME``/``XDG_CONFIG_HOME`` point
into ``tmp_path``.
"""

from __future__ import annotations

import json
import os
import pickle
import stat
from pathlib import Path

import pytest

import hsea_analysis.report.cache as cache_mod
from hsea_analysis.ledger import run_checks
from hsea_analysis.params import paper_params
from hsea_analysis.plots import PlotFigure
from hsea_analysis.report import build_report, stages
from hsea_analysis.report.cache import Cache, default_cache_dir, key_file, secret_key
from hsea_analysis.report.progress import Progress


class _Evil:
    """Unpickling this calls open(marker, "w"): the marker file shows that code ran."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


@pytest.fixture
def private_dirs(tmp_path, monkeypatch):
    """Fresh user config and cache folders; the key cache of this process emptied."""
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg-cache"))
    monkeypatch.delenv("HSEA_CACHE_DIR", raising=False)
    monkeypatch.setattr(cache_mod, "_KEYS", {})
    return tmp_path


@pytest.fixture
def ledger_only(monkeypatch):
    """Only the ledger stage exists (the others 'not part of this version'): a fast build."""
    for name in stages.ANALYSES:
        if name != "ledger":
            monkeypatch.setitem(stages.ANALYSES, name, stages._Analysis(
                name, f"hsea_analysis._absent_{name}_for_test", "analyse", ""))


@pytest.fixture(scope="module")
def ledger_truth():
    """The paper's checks (``to_json``) from :func:`run_checks` itself, outside any analysis
    cache: the truth a recomputed ledger stage is compared with, computed once per module."""
    return [c.to_json() for c in run_checks(paper_params())]


def test_evil_payload_is_live(tmp_path):
    """The planted payload really runs code when unpickled (so its absence below means something)."""
    marker = tmp_path / "ran"
    pickle.loads(pickle.dumps(_Evil(marker))).close()
    assert marker.exists()


def test_key_file_private_and_stable(private_dirs):
    key, note = secret_key()
    path = key_file()
    assert path == private_dirs / "config" / "hsea_analysis" / "cache-hmac.key"
    st = path.stat()
    assert stat.S_IMODE(st.st_mode) == 0o600 and st.st_uid == os.geteuid() and note == ""
    assert len(key) == 32 and path.read_text().strip() == key.hex()
    cache_mod._KEYS.clear()
    assert secret_key() == (key, "")  # read back, not regenerated


@pytest.mark.parametrize("fault", ["group-readable", "world-writable", "other-owner",
                                   "symlink", "garbage"])
def test_bad_key_file_is_replaced(private_dirs, fault):
    path = key_file()
    path.parent.mkdir(parents=True)
    planted = "ab" * 32
    if fault == "symlink":
        target = private_dirs / "elsewhere.key"
        target.write_text(planted)
        target.chmod(0o600)
        path.symlink_to(target)
    else:
        path.write_text("not hex" if fault == "garbage" else planted)
        path.chmod({"group-readable": 0o640, "world-writable": 0o602}.get(fault, 0o600))
        if fault == "other-owner":
            if os.geteuid() != 0:
                pytest.skip("changing a file's owner needs root")
            os.chown(path, 12345, 12345)
    key, note = secret_key()
    assert key != bytes.fromhex(planted) and len(key) == 32
    assert str(path) in note and "replaced it by a new key" in note
    st = os.lstat(path)
    assert stat.S_ISREG(st.st_mode) and stat.S_IMODE(st.st_mode) == 0o600
    assert st.st_uid == os.geteuid() and path.read_text().strip() == key.hex()


def test_default_cache_dir_is_the_users(private_dirs, monkeypatch):
    assert default_cache_dir() == private_dirs / "xdg-cache" / "hsea_analysis"
    monkeypatch.setenv("HSEA_CACHE_DIR", str(private_dirs / "env-cache"))
    assert default_cache_dir() == private_dirs / "env-cache"
    assert cache_mod.prepare_cache_dir(default_cache_dir()) is None
    st = (private_dirs / "env-cache").stat()
    assert stat.S_IMODE(st.st_mode) == 0o700 and st.st_uid == os.geteuid()


def _entry(cache: Cache, key: str, kind: str) -> Path:
    return cache.root / kind / f"{key}.pkl"


def test_tampered_and_foreign_entries_are_misses(private_dirs):
    c = Cache(private_dirs / "c")
    k = c.key("stage", "x")
    value = {"summary": {"e_ss": 1.25, "margin": [0.5, 2.0]}, "checks": []}
    assert c.put(k, value, kind="data") and c.get(k, kind="data") == (True, value)
    blob = _entry(c, k, "data").read_bytes()
    head = len(cache_mod._MAGIC) + cache_mod._MAC_LEN
    # floats altered, still a valid pickle, MAC not updated
    doubled = {"summary": {"e_ss": 2.5, "margin": [1.0, 4.0]}, "checks": []}
    _entry(c, k, "data").write_bytes(blob[:head] + pickle.dumps(doubled))
    assert c.get(k, kind="data") == (False, None)
    assert c.rejected[-1][2].startswith("authentication failed")
    # the right bytes moved to another key (same kind): its MAC binds the key
    k2 = c.key("stage", "y")
    _entry(c, k2, "data").write_bytes(blob)
    assert c.get(k2, kind="data") == (False, None)
    # signed by another user's key
    other = Cache(private_dirs / "c", key=b"k" * 32)
    assert other.get(k, kind="data") == (False, None)
    # a plain pickle, an empty file
    for raw in (pickle.dumps(value), b""):
        _entry(c, k, "data").write_bytes(raw)
        fresh = Cache(private_dirs / "c")
        assert fresh.get(k, kind="data") == (False, None)
        assert fresh.rejected == [("data", k, "not an authenticated entry")]
    assert [r[1] for r in c.rejected] == [k, k2]  # each (kind, key) listed once


def _stage_keys(params, root: Path):
    ctx = stages.Context(params, Cache(root), Progress(quiet=True))
    return ctx.stage_key("ledger")


def test_malicious_pickle_is_never_loaded_context(private_dirs, ledger_only, ledger_truth):
    """A planted pickle under the exact key of the ledger stage: not run, recomputed right."""
    params = paper_params()
    root = private_dirs / "cache"
    key = _stage_keys(params, root)
    marker = private_dirs / "code-ran"
    evil = pickle.dumps(_Evil(marker))
    for kind in ("data", "object"):
        (root / kind).mkdir(parents=True, exist_ok=True)
        _entry(Cache(root), key, kind).write_bytes(evil)
    cache = Cache(root)
    ctx = stages.Context(params, cache, Progress(quiet=True))
    got = ctx.analysis("ledger")
    assert not marker.exists()
    assert not got.cached
    assert sorted(r[0] for r in cache.rejected) == ["data", "object"]
    assert [c.to_json() for c in got.checks] == ledger_truth


def test_wrong_shape_with_valid_mac_is_a_miss(private_dirs, ledger_only, ledger_truth):
    """Entries signed with this user's key but of the wrong shape: recomputed, no crash."""
    params = paper_params()
    root = private_dirs / "cache"
    key = _stage_keys(params, root)
    truth = ledger_truth
    for bad in (3, {"summary": None}, {"summary": None, "checks": "x"},
                {"summary": {"a": 1}, "checks": []}, {"summary": None, "checks": [1.5]}):
        signer = Cache(root)
        assert signer.put(key, bad, kind="data") and signer.put(key, "junk", kind="object")
        cache = Cache(root)
        out = stages.Context(params, cache, Progress(quiet=True)).analysis("ledger")
        assert [c.to_json() for c in out.checks] == truth, bad
        assert any(r[2].startswith("wrong shape") for r in cache.rejected), bad
    fig = PlotFigure("a", "b", "<svg/>", "frequency", (4,))
    assert stages.figures_shape([fig]) is None
    for bad in ([("a", "b", "c")], [fig._replace(figure=3)], [fig._replace(section="")],
                [fig._replace(paper_figures=("4",))], [fig, fig]):  # a stale or malformed entry
        assert stages.figures_shape(bad), bad
    assert stages.result_shape(object()) and stages.result_shape([], ledger=True) is None


def _recording_get(monkeypatch, seen: set):
    real = Cache.get

    def get(self, key, kind="stage", expect=None):
        seen.add((kind, key))
        return real(self, key, kind, expect)

    monkeypatch.setattr(Cache, "get", get)


def test_malicious_pickle_everywhere_the_cache_looks(private_dirs, ledger_only, monkeypatch,
                                                     capsys, ledger_truth):
    """Plant a code-running pickle under every key a build reads, in the old
    ``.hsea_cache`` next to --out, in the default cache folder and in --cache-dir: no code
    runs, each is recomputed, and summary.json equals that of a clean build."""
    params = paper_params()
    clean = private_dirs / "clean" / "out"
    seen: set = set()
    _recording_get(monkeypatch, seen)
    build_report(params, clean, quiet=True, cache_dir=private_dirs / "clean-cache")
    assert {k for k, _ in seen} >= {"data", "math"}
    seen |= {("object", key) for kind, key in list(seen) if kind == "data"}  # read by workers
    marker = private_dirs / "code-ran"
    evil = pickle.dumps(_Evil(marker))
    out = private_dirs / "proj" / "out"
    places = [out.parent / ".hsea_cache", default_cache_dir(), private_dirs / "given"]
    for place in places:
        for kind, key in seen:
            (place / kind).mkdir(parents=True, exist_ok=True, mode=0o700)
            (place / kind / f"{key}.pkl").write_bytes(evil)
    for cache_dir in (None, places[2]):
        capsys.readouterr()
        build_report(params, out, quiet=False, cache_dir=cache_dir, jobs=1)
        assert not marker.exists()
        assert (out / "summary.json").read_bytes() == (clean / "summary.json").read_bytes()
        err = capsys.readouterr().err
        line = [x for x in err.splitlines() if "cache: ignored" in x]
        assert len(line) == 1 and "not an authenticated entry" in line[0], err
        # reported once: the recomputed entries are now authentic, a second build is silent
        build_report(params, out, quiet=False, cache_dir=cache_dir, jobs=1)
        assert "cache: ignored" not in capsys.readouterr().err
    # the old folder next to --out is never read: its planted files are all still there
    assert all((places[0] / k / f"{v}.pkl").read_bytes() == evil for k, v in seen)
    summary = json.loads((out / "summary.json").read_text())
    assert [c["id"] for c in summary["checks"]] == [c["id"] for c in ledger_truth]


def test_unsafe_cache_folder_is_not_used(private_dirs, capsys):
    """A group/world-writable or foreign-owned --cache-dir: warned once, private cache used."""
    from hsea_analysis.report import _open_cache

    shared = private_dirs / "shared"
    shared.mkdir()
    shared.chmod(0o777)
    cache, private = _open_cache(shared, True, False)
    try:
        assert private is not None and cache.root == private and cache.root != shared
        err = capsys.readouterr().err
        assert err.count("not used") == 1 and str(shared) in err and "drwxrwxrwx" in err
    finally:
        import shutil

        shutil.rmtree(private, ignore_errors=True)
    if os.geteuid() == 0:
        theirs = private_dirs / "theirs"
        theirs.mkdir(mode=0o700)
        os.chown(theirs, 12345, 12345)
        cache, private = _open_cache(theirs, True, False)
        assert cache.root == private and "owned by uid 12345" in capsys.readouterr().err
        import shutil

        shutil.rmtree(private, ignore_errors=True)


def test_full_cache_disk_leaves_no_temp_file(private_dirs, monkeypatch):
    """A write that fails (ENOSPC) stores nothing and leaves no .tmp-* file; dead runs'
    temp files are removed."""
    c = Cache(private_dirs / "c")
    k = c.key("s", "1")
    real_fdopen = os.fdopen

    class Full:
        def __init__(self, fd, mode):
            self.fh = real_fdopen(fd, mode)

        def __enter__(self):
            return self

        def write(self, data):
            raise OSError(28, "No space left on device")

        def __exit__(self, *a):
            self.fh.close()

    monkeypatch.setattr(cache_mod.os, "fdopen", Full)
    assert c.put(k, {"x": 1}) is False
    monkeypatch.setattr(cache_mod.os, "fdopen", real_fdopen)
    assert list((c.root / "stage").iterdir()) == []
    dead = c.root / "stage" / ".tmp-999999999-abc"
    alive = c.root / "stage" / f".tmp-{os.getpid()}-abc"
    dead.write_bytes(b"x")
    alive.write_bytes(b"x")
    assert c.clean_temp() == 1 and not dead.exists() and alive.exists()


def test_fingerprint_covers_the_readings():
    """A run judged on F_r - F_e must not reuse the stages of a run judged on F_r - F_s."""
    from hsea_analysis.params import paper_params
    from hsea_analysis.report.cache import params_fingerprint

    p = paper_params()
    q = p.replace("reading", force_error="F_e")
    assert p.as_dict() == q.as_dict()  # the SI values are the same ...
    assert params_fingerprint(p) != params_fingerprint(q)  # ... the stage keys are not
    assert params_fingerprint(p) == params_fingerprint(paper_params().replace("plant"))
