"""Build one golden set's report for the test session in a background process (conftest.py).

    python tests/_build_report.py NAME OUT CACHE DONE

It inherits, as file descriptor 3 onwards, the run's file lock of that report (taken by the
process that started it), so the tests that need the report wait for it exactly as for a
build by another xdist worker; ``DONE`` is touched only when the build succeeded (else a test
builds the report itself and reports the error).  It runs in the test process's folder, as
the fixture's own build would (the provenance of the report reads it).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parent


def main(name: str, out: str, cache: str, done: str) -> None:
    sys.path.insert(0, str(TESTS))
    from golden.capture import GOLDEN_SETS

    from hsea_analysis.params import load_params
    from hsea_analysis.report import build_report

    cwd = os.getcwd()  # the test process's: the report's provenance reads it
    os.chdir(TESTS.parent)  # the sets are named relative to the repository root
    try:
        params = load_params(GOLDEN_SETS[name])
    finally:
        os.chdir(cwd)
    build_report(params, Path(out), quiet=True, cache_dir=Path(cache))
    Path(done).touch()


if __name__ == "__main__":
    main(*sys.argv[1:5])
