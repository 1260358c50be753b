"""Regenerate the golden files of tests/test_golden.py (a script, not a test).

    python tests/golden/capture.py

Builds the full report of each parameter set in GOLDEN_SETS into a temporary folder with an
empty cache, and writes ``<name>.summary.json`` (summary.json without its provenance) and
``<name>.check.json`` (``hsea-report check --json``) next to this file.  A commit that moves a
number on purpose regenerates the goldens in a commit of its own, whose message lists what
moved and why.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]

#: name -> parameter file relative to the repository root (None: the paper's set shipped with
#: the package, as ``hsea-report`` loads it without --params)
GOLDEN_SETS = {"paper": None, "my_actuator": "reports/my_actuator.toml"}

#: top-level summary.json keys that describe the build, not the analysis
PROVENANCE_KEYS = ("reproducibility",)
#: keys of summary["report"] that describe the build
REPORT_PROVENANCE_KEYS = ("build_id",)


def strip_provenance(summary: dict) -> dict:
    """summary.json without the fields that name the machine, versions, commit or build."""
    out = {k: v for k, v in summary.items() if k not in PROVENANCE_KEYS}
    if isinstance(out.get("report"), dict):
        out["report"] = {k: v for k, v in out["report"].items()
                         if k not in REPORT_PROVENANCE_KEYS}
    return out


def dumps(obj) -> str:
    return json.dumps(obj, sort_keys=True, indent=1, ensure_ascii=False) + "\n"


def capture(name: str, param_file: str | None, cache_dir: Path, work: Path) -> None:
    from hsea_analysis.envelopes import enveloped_claims
    from hsea_analysis.ledger import run_checks, write_ledger_json
    from hsea_analysis.params import load_params
    from hsea_analysis.report import build_report

    params = load_params(param_file)  # None: the paper's set
    out = work / name
    build_report(params, out, quiet=True, cache_dir=cache_dir)
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    (HERE / f"{name}.summary.json").write_text(dumps(strip_provenance(summary)),
                                               encoding="utf-8")
    check = work / f"{name}.check.json"
    write_ledger_json(run_checks(params), check, enveloped_claims())
    (HERE / f"{name}.check.json").write_text(
        dumps(json.loads(check.read_text(encoding="utf-8"))), encoding="utf-8")
    print(f"wrote {name}.summary.json and {name}.check.json")


def main() -> int:
    import os

    os.chdir(ROOT)  # the parameter files are named relative to the repository root
    with tempfile.TemporaryDirectory(prefix="hsea-golden-") as tmp:
        work = Path(tmp)
        for name, path in GOLDEN_SETS.items():
            capture(name, path, work / "cache", work)
    return 0


if __name__ == "__main__":
    sys.exit(main())
