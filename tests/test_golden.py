"""Nothing changes for a user: summary.json and ``check --json`` of both parameter sets match
their golden files (tests/golden/, written by tests/golden/capture.py).

Every verdict, text, key and structure is identical; every number agrees to 1e-12 relative,
or to the looser tolerance listed in ``FD_FIELDS`` where it comes from finite differences.
Provenance (versions, commit, machine, build id) is left out.
"""

from __future__ import annotations

import fnmatch
import json
import math
from pathlib import Path

import pytest
from golden.capture import GOLDEN_SETS, strip_provenance

HERE = Path(__file__).resolve().parent

RTOL = 1e-12
#: JSON-path globs of numbers that come from finite differences, with their tolerance
FD_FIELDS: dict[str, float] = {}
#: JSON-path globs of strings that may differ from the golden, with the reason
TEXT_CHANGED: dict[str, str] = {}
# Both are empty since the goldens were regenerated after the redesign (issue 11): every number
# is deterministic (first and later builds are byte-identical, tests/test_determinism.py), so
# nothing needs a looser tolerance. A change that moves numbers on purpose regenerates the
# goldens in a commit of its own, whose message lists what moved and why.


def _tol(path: str) -> float:
    for pattern, tol in FD_FIELDS.items():
        if fnmatch.fnmatchcase(path, pattern):
            return tol
    return RTOL


def differences(gold, new, path: str = "", out: list | None = None, limit: int = 40) -> list:
    """Where ``new`` departs from ``gold``: [(path, gold, new)], at most ``limit`` rows."""
    out = [] if out is None else out
    if len(out) >= limit:
        return out
    if isinstance(gold, dict) and isinstance(new, dict):
        if set(gold) != set(new):
            out.append((path + "/{keys}", sorted(set(gold) - set(new)),
                        sorted(set(new) - set(gold))))
        for k in sorted(set(gold) & set(new)):
            differences(gold[k], new[k], f"{path}/{k}", out, limit)
    elif isinstance(gold, list) and isinstance(new, list):
        if len(gold) != len(new):
            out.append((path + "/{len}", len(gold), len(new)))
        for i, (a, b) in enumerate(zip(gold, new)):
            differences(a, b, f"{path}/{i}", out, limit)
    elif (isinstance(gold, (int, float)) and isinstance(new, (int, float))
          and not isinstance(gold, bool) and not isinstance(new, bool)):
        scale = max(abs(gold), abs(new))
        if not (gold == new or (math.isfinite(scale)
                                and abs(gold - new) <= _tol(path) * scale)):
            out.append((path, gold, new))
    elif (isinstance(gold, str) and isinstance(new, str)
          and any(fnmatch.fnmatchcase(path, g) for g in TEXT_CHANGED)):
        pass
    elif gold != new or type(gold) is not type(new):
        out.append((path, gold, new))
    return out


def test_differences_sees_a_relative_change_above_the_tolerance():
    gold = {"a": [1.0, "x", {"b": 2.0}], "c": True}
    assert differences(gold, json.loads(json.dumps(gold))) == []
    assert differences(gold, {"a": [1.0 + 1e-14, "x", {"b": 2.0}], "c": True}) == []
    assert differences(gold, {"a": [1.0 + 1e-10, "x", {"b": 2.0}], "c": True})
    assert differences(gold, {"a": [1.0, "y", {"b": 2.0}], "c": True})
    assert differences(gold, {"a": [1.0, "x", {"b": 2.0}], "c": 1})  # bool is not a number
    assert differences(gold, {"a": [1.0, "x"], "c": True})


def _load(name: str, kind: str):
    return json.loads((HERE / "golden" / f"{name}.{kind}.json").read_text(encoding="utf-8"))


def _report(request, name):
    return request.getfixturevalue({"paper": "report", "my_actuator": "my_report"}[name])


@pytest.mark.parametrize("name", sorted(GOLDEN_SETS))
def test_summary_matches_golden(name, request):
    out = _report(request, name)
    new = strip_provenance(json.loads((out / "summary.json").read_text(encoding="utf-8")))
    diff = differences(_load(name, "summary"), new)
    assert not diff, "summary.json moved from tests/golden (regenerate with " \
        "tests/golden/capture.py only on purpose):\n" + "\n".join(map(repr, diff))


@pytest.mark.parametrize("name", sorted(GOLDEN_SETS))
def test_check_json_matches_golden(name, tmp_path, stage_result):
    """``check --json`` writes ``run_checks(params)``: the report's ledger stage of this run."""
    from hsea_analysis.envelopes import enveloped_claims
    from hsea_analysis.ledger import write_ledger_json

    path = tmp_path / "check.json"
    write_ledger_json(stage_result(name, "ledger"), path, enveloped_claims())
    diff = differences(_load(name, "check"), json.loads(path.read_text(encoding="utf-8")))
    assert not diff, "check --json moved from tests/golden:\n" + "\n".join(map(repr, diff))
