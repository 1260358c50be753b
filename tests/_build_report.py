"""Build golden sets' reports for the test session in a background process (conftest.py).

    python tests/_build_report.py CACHE NAME OUT DONE FD [NAME OUT DONE FD ...]

It inherits each report's file lock as descriptor ``FD`` (taken by the process that started
it), so the tests that need a report wait for it exactly as for a build by another xdist
worker; the reports are built in the order given, ``DONE`` touched when a build succeeded and
its lock released as soon as it ends (a failed build leaves no ``DONE``: a test then builds
the report itself and reports the error).  It runs in the test process's folder, as the
fixture's own build would (the provenance of the report reads it).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parent


def main(cache: str, *jobs: str) -> int:
    from hsea_analysis.params import load_params
    from hsea_analysis.report import build_report

    sys.path.insert(0, str(TESTS))
    from golden.capture import GOLDEN_SETS

    failed = 0
    for i in range(0, len(jobs), 4):
        name, out, done, fd = jobs[i:i + 4]
        try:
            cwd = os.getcwd()  # the test process's: the report's provenance reads it
            os.chdir(TESTS.parent)  # the sets are named relative to the repository root
            try:
                params = load_params(GOLDEN_SETS[name])
            finally:
                os.chdir(cwd)
            build_report(params, Path(out), quiet=True, cache_dir=Path(cache))
            Path(done).touch()
        except Exception as exc:  # noqa: BLE001 - the fixture rebuilds it and shows the error
            print(f"{name}: {type(exc).__name__}: {exc}", file=sys.stderr)
            failed += 1
        finally:
            os.close(int(fd))  # the waiting tests go on
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
