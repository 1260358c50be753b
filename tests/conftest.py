"""Suite-wide test setup.

* The analysis cache and its signing key live in a private temporary folder, so no test reads
  or writes the user's real cache or config folders.
* The full report of each parameter set is built once per session (fixtures ``report`` for
  the paper's set and ``my_report`` for reports/my_actuator.toml) and shared by every test
  that reads a built report; the text of the paper report's PDF pages is extracted once
  (``report_pages``).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

_ROOT = tempfile.mkdtemp(prefix="hsea-tests-")
os.environ.setdefault("XDG_CONFIG_HOME", os.path.join(_ROOT, "config"))
os.environ.setdefault("XDG_CACHE_HOME", os.path.join(_ROOT, "cache"))

REPO = Path(__file__).resolve().parents[1]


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


@pytest.fixture(scope="session")
def cache_dir(request, tmp_path_factory) -> Path:
    cache = getattr(request.config, "cache", None)  # None under -p no:cacheprovider
    if cache is None:
        return tmp_path_factory.mktemp("hsea_cache")
    return Path(cache.mkdir("hsea_report_cache"))


def _build(params, tmp_path_factory, cache_dir, name: str) -> Path:
    from hsea_analysis.report import build_report

    out = tmp_path_factory.mktemp(name) / "out"
    build_report(params, out, quiet=True, cache_dir=cache_dir)
    return out


@pytest.fixture(scope="session")
def report(tmp_path_factory, cache_dir, golden_params) -> Path:
    """The paper's report, built once per session."""
    return _build(golden_params("paper"), tmp_path_factory, cache_dir, "paper")


@pytest.fixture(scope="session")
def my_report(tmp_path_factory, cache_dir, golden_params) -> Path:
    """The report of reports/my_actuator.toml, built once per session."""
    return _build(golden_params("my_actuator"), tmp_path_factory, cache_dir, "my_actuator")


@pytest.fixture(scope="session")
def report_pages(report) -> list[str]:
    """Text of every page of the paper's report.pdf (pypdf), extracted once per session."""
    from pypdf import PdfReader

    return [p.extract_text() for p in PdfReader(str(report / "report.pdf")).pages]
