"""The claims register: every quote is the paper's, every check is attached, every equation,
proposition, theorem, remark and figure of the paper is covered, and bad registers are refused."""

from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path

import pytest

from hsea_analysis.ledger.register import KINDS, READINGS, load_register, parse_register
from hsea_analysis.params import ParameterError

ROOT = Path(__file__).resolve().parents[1]
PAPER_NAME = "hsea_force_tracking_impedance_control.txt"
#: the shared folder sits beside the clone (CI, /work/main) or beside the folder of worktrees
PAPER_CANDIDATES = [ROOT.parent / "shared" / "paper" / PAPER_NAME,
                    ROOT.parent.parent / "shared" / "paper" / PAPER_NAME]
GOLDEN = ROOT / "tests" / "golden" / "paper.summary.json"
#: parameters with a `source` whose reading is ambiguous (issue 12's envelope list), so that a
#: claim may depend on them although paper.toml does not mark them `assumed`
AMBIGUOUS_READINGS = {
    "plant.K_s": "N/mm printed, N/m used",
    "adaptation.gain_K": "the Gamma or Gamma^-1 reading",
    "adaptation.gain_B": "the Gamma or Gamma^-1 reading",
    "drc.k3s2": "the sign and unit of -1/(4 eps3)",
    "environment.t_switch": "'in 5 s': a step at 5 s or a change over 5 s",
}


def _normalise(text: str) -> str:
    return " ".join(text.split())


@pytest.fixture(scope="module")
def register():
    return load_register()


@pytest.fixture(scope="module")
def paper() -> str:
    for path in PAPER_CANDIDATES:
        if path.is_file():
            return path.read_text(encoding="utf-8")
    pytest.skip(f"paper text not found at {[str(p) for p in PAPER_CANDIDATES]}")


@pytest.fixture(scope="module")
def golden_checks() -> dict[str, str]:
    return {c["id"]: c["verdict"] for c in json.loads(GOLDEN.read_text(encoding="utf-8"))["checks"]}


def test_every_quote_is_verbatim_in_the_paper(register, paper):
    text = _normalise(paper)
    missing = [c.id for c in register.claims if _normalise(c.quote) not in text]
    assert not missing, f"quotes not found in the paper (whitespace normalised): {missing}"


def test_the_quote_test_would_see_a_changed_word(register, paper):
    text = _normalise(paper)
    quote = _normalise(register.claim("s42-better-than-ref8").quote)
    assert quote in text and quote.replace("better", "worse") not in text


def test_every_referenced_check_exists_and_every_check_is_placed(register, golden_checks):
    unknown, unattached = register.coverage_of(golden_checks)
    assert not unknown, f"the register names checks the golden summary does not have: {unknown}"
    assert not unattached, ("checks attached to no claim and not in toolkit_validation: "
                            f"{unattached}")


def test_coverage_of_finds_an_unknown_and_an_unattached_check(register, golden_checks):
    ids = set(golden_checks) - {"eq3-alpha"} | {"a-new-check"}
    assert register.coverage_of(ids) == (["eq3-alpha"], ["a-new-check"])


def test_every_numbered_equation_is_in_a_claims_where(register, paper):
    tags = {int(n) for n in re.findall(r"\\tag\{(\d+)\}", paper)}
    assert tags == set(range(1, 40)), "the paper's numbered equations are (1)...(39)"
    covered = {n for c in register.claims for n in c.equations}
    assert not sorted(tags - covered), f"equations in no claim's where: {sorted(tags - covered)}"


def test_every_proposition_theorem_remark_and_figure_is_covered(register, paper):
    wanted = {f"Proposition {n}" for n in re.findall(r"Proposition (\d+)\.", paper)}
    wanted |= {f"Theorem {n}" for n in re.findall(r"Theorem (\d+)\.", paper)}
    wanted |= {f"Remark {n}" for n in re.findall(r"Remark (\d+)\.", paper)}
    wanted |= {f"Fig. {n}" for n in re.findall(r"^Figure (\d+)\.", paper, flags=re.MULTILINE)}
    assert len(wanted) == 2 + 1 + 3 + 10
    wheres = " ".join(c.where for c in register.claims)
    found = {w for w in wanted if re.search(re.escape(w) + r"\b", wheres)}
    found |= {f"Fig. {n}" for a, b in re.findall(r"Figs\. (\d+), (\d+)", wheres) for n in (a, b)}
    assert not sorted(wanted - found), f"not covered: {sorted(wanted - found)}"


def test_ids_are_unique_and_kinds_valid_in_the_file_itself():
    data = tomllib.loads((ROOT / "hsea_analysis" / "ledger" / "claims.toml").read_text(encoding="utf-8"))
    ids = [c["id"] for c in data["claim"]]
    assert len(ids) == len(set(ids))
    assert {c["kind"] for c in data["claim"]} <= set(KINDS)
    tools = [t["id"] for t in data["toolkit_validation"]]
    assert len(tools) == len(set(tools)) and not set(tools) & {k for c in data["claim"]
                                                               for k in c["checks"]}


def test_every_claim_has_evidence_or_says_why_not(register):
    counts = register.counts()
    assert counts["claims"] == len(register.claims) > 0
    for c in register.claims:
        assert c.checks or c.untestable or c.todo, c.id
        assert not (c.checks and c.untestable), c.id
    assert counts["with_checks"] + sum(not c.checks for c in register.claims) == counts["claims"]


def test_assumptions_are_the_unstated_or_ambiguous_values(register):
    """An assumption is a value paper.toml marks `assumed`, an ambiguous reading, or a READING."""
    raw = tomllib.loads((ROOT / "hsea_analysis" / "paper.toml").read_text(encoding="utf-8"))
    assumed = {f"{s}.{k}" for s, tab in raw.items() if isinstance(tab, dict)
               for k, v in tab.items() if isinstance(v, dict) and "assumed" in v}
    allowed = assumed | set(AMBIGUOUS_READINGS) | set(READINGS)
    bad = {c.id: sorted(set(c.assumptions) - allowed) for c in register.claims
           if set(c.assumptions) - allowed}
    assert not bad, f"assumptions that are stated values of the paper: {bad}"


def test_every_assumed_value_is_read_by_some_claim(register):
    """Each `assumed` value of paper.toml drives the envelope of at least one claim."""
    raw = tomllib.loads((ROOT / "hsea_analysis" / "paper.toml").read_text(encoding="utf-8"))
    assumed = {f"{s}.{k}" for s, tab in raw.items() if isinstance(tab, dict)
               for k, v in tab.items() if isinstance(v, dict) and "assumed" in v}
    used = {a for c in register.claims for a in c.assumptions}
    assert not sorted(assumed - used), f"assumed values no claim reads: {sorted(assumed - used)}"


GOOD = '''
[[claim]]
id = "eq3-alpha"
where = "eq. (3)"
kind = "derivation"
quote = "alpha"
judged_on = "symbolic derivation"
checks = ["eq3-alpha"]
assumptions = ["plant.D_p"]
'''


def test_a_minimal_register_loads(tmp_path):
    path = tmp_path / "claims.toml"
    path.write_text(GOOD, encoding="utf-8")
    reg = load_register(path)
    assert [c.id for c in reg.claims] == ["eq3-alpha"] and reg.claim("eq3-alpha").equations == (3,)
    assert reg.claims_of_check("eq3-alpha") == reg.claims and reg.toolkit_validation == ()


@pytest.mark.parametrize("edit, words", [
    (lambda t: t + t, ["'eq3-alpha'", "more than once"]),
    (lambda t: t.replace('"derivation"', '"derivaton"'), ["claim 'eq3-alpha'", "'kind'", "derivaton"]),
    (lambda t: t.replace('checks = ["eq3-alpha"]', 'checks = "eq3-alpha"'),
     ["claim 'eq3-alpha'", "'checks'", "list"]),
    (lambda t: t.replace('checks = ["eq3-alpha"]', "checks = []"),
     ["claim 'eq3-alpha'", "no evidence", "untestable", "todo"]),
    (lambda t: t.replace('"plant.D_p"', '"plant.D_q"'), ["claim 'eq3-alpha'", "plant.D_q", "D_p"]),
    (lambda t: t.replace('"plant.D_p"', '"plnt.D_p"'), ["claim 'eq3-alpha'", "plnt", "plant"]),
    (lambda t: t + 'untestable = "no data"\n', ["claim 'eq3-alpha'", "untestable", "checks"]),
    (lambda t: t.replace('quote = "alpha"\n', ""), ["claim 'eq3-alpha'", "'quote'", "nothing"]),
    (lambda t: t.replace('quote = "alpha"', "quote = 3"), ["claim 'eq3-alpha'", "'quote'", "3"]),
    (lambda t: t + 'verdict = "confirmed"\n', ["claim 'eq3-alpha'", "verdict"]),
    (lambda t: t.replace('id = "eq3-alpha"', 'id = "Eq3 alpha"'), ["'Eq3 alpha'", "kebab-case"]),
    (lambda t: t + '[[toolkit_validation]]\nid = "eq3-alpha"\nreason = "echo"\n',
     ["eq3-alpha", "toolkit_validation", "evidence"]),
    (lambda t: t + '[[toolkit_validation]]\nid = "eq36-values"\n',
     ["toolkit_validation 'eq36-values'", "'reason'"]),
    (lambda t: t + "[claim2]\n", ["claim2", "top-level"]),
    (lambda t: t + 'supporting = ["eq3-alpha"]\n', ["claim 'eq3-alpha'", "both", "supporting"]),
    (lambda t: t.replace('checks = ["eq3-alpha"]', 'checks = []\nsupporting = ["x"]'),
     ["claim 'eq3-alpha'", "'supporting'", "no primary"]),
    (lambda t: t + 'supporting = "units-eq3"\n', ["claim 'eq3-alpha'", "'supporting'", "list"]),
    (lambda t: t + 'supporting = ["u"]\n[[toolkit_validation]]\nid = "u"\nreason = "echo"\n',
     ["'u'", "toolkit_validation", "evidence"]),
    (lambda t: t.replace("[[claim]]", "[claim"), ["not valid TOML"]),
])
def test_a_malformed_register_is_refused_naming_id_and_field(tmp_path, edit, words):
    path = tmp_path / "bad_claims.toml"
    path.write_text(edit(GOOD), encoding="utf-8")
    with pytest.raises(ParameterError) as err:
        load_register(path)
    message = str(err.value)
    assert message.startswith(str(path))
    for word in words:
        assert word in message, (word, message)


def test_a_missing_register_file_is_a_parameter_error(tmp_path):
    with pytest.raises(ParameterError, match="claims register not found"):
        load_register(tmp_path / "nope.toml")
    with pytest.raises(ParameterError, match="no \\[\\[claim\\]\\] tables"):
        parse_register("", "empty.toml")
