"""Suite-wide test setup.

* The analysis cache and its signing key live in a private temporary folder, so no test reads
  or writes the user's real cache or config folders.
* The full report of each parameter set is built once per session (fixtures ``report`` for
  the paper's set and ``my_report`` for reports/my_actuator.toml) and shared by every test
  that reads a built report; the text of the paper report's PDF pages is extracted once
  (``report_pages``, by poppler's pdftotext).
* Under pytest-xdist (``-n 2``) the workers share these: the first worker that needs a report
  builds it under a file lock in the run's common temporary folder, with one analysis cache
  for the run, and the others read the same folder (the signing key is shared because the
  workers inherit ``XDG_CONFIG_HOME`` from the controller, which set it first).
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path

import pytest

# Under xdist with a worker per CPU, the workers already fill the CPUs: BLAS threads (in the
# workers and the processes they start) and numba's threads (set in pytest_configure, so a test
# may still raise them) would only compete.  The report's forked stage children divide the CPUs
# among themselves in any case (hsea_analysis._threads.limit_threads).
if int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1")) >= (os.cpu_count() or 1):
    for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_var, "1")
    _ONE_THREAD = True
else:
    _ONE_THREAD = False

_ROOT = tempfile.mkdtemp(prefix="hsea-tests-")
os.environ.setdefault("XDG_CONFIG_HOME", os.path.join(_ROOT, "config"))
os.environ.setdefault("XDG_CACHE_HOME", os.path.join(_ROOT, "cache"))

REPO = Path(__file__).resolve().parents[1]


def pytest_configure(config):
    if _ONE_THREAD:  # numba's and BLAS's (numpy may have loaded BLAS before the variables)
        from hsea_analysis._threads import limit_threads

        limit_threads(1)
    if (getattr(config.option, "numprocesses", None) and not os.environ.get("PYTEST_XDIST_WORKER")
            and not config.option.collectonly):
        _warm_kernels(config)


def _warm_kernels(config) -> None:
    """In the xdist controller, before its workers start: compile (or load) numba's kernels in
    two processes at once (tests/_warm_kernels.py), so that the workers and the background
    report build load them from the disk cache instead of each compiling them at the same time
    (a fresh checkout).  A failure is left to the tests that use the kernels to show.  A part
    that compiled its kernels records the determinism check's first run
    (tests/_determinism.py)."""
    import subprocess
    import sys

    from _child import child_env

    from _determinism import RECORD_ENV

    # the workers (started after this) inherit the folder of the determinism check's first run:
    # pytest's cache, where a record outlives the session (it is read only while numba's cache
    # holds the kernels it recorded), else this run's own folder
    cache = getattr(config, "cache", None)
    os.environ[RECORD_ENV] = (str(cache.mkdir("hsea_compiled_run")) if cache is not None else
                              tempfile.mkdtemp(prefix="compiled-run-", dir=_ROOT))
    env = child_env(NUMBA_NUM_THREADS="1")
    procs = [subprocess.Popen([sys.executable, str(REPO / "tests" / "_warm_kernels.py"), str(i)],
                              env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL) for i in (0, 1)]
    for proc in procs:
        proc.wait()


@pytest.fixture(scope="session")
def golden_params():
    """Load a parameter set of tests/golden/capture.py by name, with the path it names."""
    from hsea_analysis.params import load_params

    def load(name: str):
        from golden.capture import GOLDEN_SETS

        cwd = os.getcwd()
        os.chdir(REPO)  # the files are named relative to the repository root, as in the goldens
        try:
            return load_params(GOLDEN_SETS[name])
        finally:
            os.chdir(cwd)

    return load


def _run_root(tmp_path_factory) -> Path:
    """A folder of this run shared by all xdist workers (this session's own one without xdist)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


@pytest.fixture(scope="session")
def cache_dir(tmp_path_factory) -> Path:
    """The run's analysis cache (its signing key is new each run, so nothing older is read)."""
    path = _run_root(tmp_path_factory) / "hsea_cache"
    path.mkdir(exist_ok=True)
    return path


def _locked(tmp_path_factory, name: str):
    """The run's file lock ``name``, taken (one holder across xdist workers); closing the
    returned file releases it (use it in a ``with``)."""
    lock = open(_run_root(tmp_path_factory) / f"{name}.lock", "w")
    fcntl.flock(lock, fcntl.LOCK_EX)
    return lock


def _once(tmp_path_factory, name: str, make) -> Path:
    """``make(path)`` run once per run (once across xdist workers) under a file lock; the path."""
    root = _run_root(tmp_path_factory)
    path, done = root / name, root / f"{name}.done"
    with _locked(tmp_path_factory, name):
        if not done.exists():
            make(path)
            done.touch()
    return path


#: the fixtures that read each golden set's full report
_REPORT_FIXTURES = {"paper": {"report", "report_pages"}, "my_actuator": {"my_report"}}
_BUILDERS: list = []


def pytest_collection_finish(session):
    """Start the builds of the reports the selected tests read in one background process at
    once, holding their file locks, so that the tests that do not read them run meanwhile
    instead of a worker waiting at the first one that does (the report fixtures then find
    them built, or wait for them; if a background build fails, the fixture builds it and the
    test shows why).  One process builds them one after the other: the second finds numba's
    kernels compiled by the first (on a fresh checkout they are compiled once, not by every
    process at the same time)."""
    import subprocess
    import sys

    factory = getattr(session.config, "_tmp_path_factory", None)
    if factory is None or session.config.option.collectonly:
        return
    used = set().union(*(getattr(it, "fixturenames", ()) for it in session.items))
    root = _run_root(factory)
    cache = root / "hsea_cache"
    args, fds = [], []
    try:
        for name, fixtures in _REPORT_FIXTURES.items():
            if not fixtures & used:
                continue
            done = root / f"report-{name}.done"
            fd = os.open(root / f"report-{name}.lock", os.O_WRONLY | os.O_CREAT, 0o600)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:  # another worker started it (or a test is building it)
                os.close(fd)
                continue
            fds.append(fd)
            if not done.exists():
                args += [name, str(root / f"report-{name}" / "out"), str(done), str(fd)]
        if args:
            cache.mkdir(exist_ok=True)
            from _child import child_env  # the builder imports what this process imports

            with open(root / "report-builds.log", "w", encoding="utf-8") as log:
                _BUILDERS.append(subprocess.Popen(
                    [sys.executable, str(REPO / "tests" / "_build_report.py"), str(cache),
                     *args], pass_fds=tuple(fds), stdin=subprocess.DEVNULL, stdout=log,
                    stderr=log, env=child_env()))
    finally:
        for fd in fds:
            os.close(fd)  # each lock stays held by the builder's copy until its build ends


def pytest_sessionfinish(session, exitstatus):
    """Wait for the background builds (another worker's tests may still be reading them),
    or kill them when the run was stopped early (``-x``, Ctrl-C)."""
    stopped = session.shouldstop or session.shouldfail or \
        exitstatus == pytest.ExitCode.INTERRUPTED
    for proc in _BUILDERS:
        if stopped and proc.poll() is None:
            proc.kill()
        proc.wait()


def _build(params, tmp_path_factory, cache_dir, name: str) -> Path:
    """Build the report of ``params`` once per run.  (my_actuator's full report, although
    its tests read summary.json only: test_compare's end-to-end ``compare`` draws its figures
    and views from the cache; a summary-only build here would move that work, not save it.)"""
    from hsea_analysis.report import build_report

    return _once(tmp_path_factory, f"report-{name}",
                 lambda d: build_report(params, d / "out", quiet=True, cache_dir=cache_dir)) / "out"


@pytest.fixture(scope="session")
def report(tmp_path_factory, cache_dir, golden_params) -> Path:
    """The paper's report, built once per session."""
    return _build(golden_params("paper"), tmp_path_factory, cache_dir, "paper")


@pytest.fixture(scope="session")
def my_report(tmp_path_factory, cache_dir, golden_params) -> Path:
    """The report of reports/my_actuator.toml, built once per session."""
    return _build(golden_params("my_actuator"), tmp_path_factory, cache_dir, "my_actuator")


@pytest.fixture(scope="session")
def stage_result(tmp_path_factory, cache_dir, golden_params):
    """``stage_result(set_name, stage)``: the result object of one report stage
    (:data:`hsea_analysis.report.stages.ANALYSES`) of a golden set, computed once per run.

    It is the report's own: read from the run's analysis cache when the report of that set
    (or another test) has computed it, else computed here, in this process, and put in the
    cache for the report (a test then reads the report's answer instead of running the
    analysis again).  It takes the report's file lock when it is free, so that a report build
    waits for it; while the report is being built (the lock taken), it does not wait for the
    whole build but computes the stage here: the build's own stage, if it has not started yet,
    then reads this entry (at most one stage computed twice, instead of a worker idle for a
    whole build).  The cache is this run's (new signing key, empty folder), so the result is
    computed by this run's sources.  Kept per process: do not mutate it.
    """
    from hsea_analysis.report.cache import Cache
    from hsea_analysis.report.progress import Progress
    from hsea_analysis.report.stages import Context

    memo: dict = {}

    def get(set_name: str, stage: str):
        if (set_name, stage) not in memo:
            with open(_run_root(tmp_path_factory) / f"report-{set_name}.lock", "w") as lock:
                try:
                    fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    pass  # the report is being built (see above)
                ctx = Context(golden_params(set_name), Cache(cache_dir), Progress(quiet=True))
                memo[set_name, stage] = ctx.analysis(stage).result()
        return memo[set_name, stage]

    return get


@pytest.fixture(scope="session")
def report_pages(report, tmp_path_factory) -> list[str]:
    """Text of every page of the paper's report.pdf (:func:`pdf_pages`), read once per run."""
    import json

    from _pdf import pdf_pages

    def extract(path: Path) -> None:
        path.write_text(json.dumps(pdf_pages(report / "report.pdf")), encoding="utf-8")

    return json.loads(_once(tmp_path_factory, "report-pages.json", extract).read_text("utf-8"))
