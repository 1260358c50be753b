"""``hsea-report compare``: the claims whose verdict differs between two summary.json files
(against a dict comparison written here), the parameters that differ and cause it, the numbers
that moved, a synthetic pair whose one flip and one parameter are known, a set compared with
itself, and bad input (exit 2 naming the file and the key)."""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import pytest

from hsea_analysis.cli import main
from hsea_analysis.ledger.register import Claim, Register
from hsea_analysis.params import load_params
from hsea_analysis.report.compare import CHECK_READS, compare_summaries, moved_numbers

REPO = Path(__file__).resolve().parents[1]
PAPER = str(REPO / "hsea_analysis" / "paper.toml")
MINE = str(REPO / "reports" / "my_actuator.toml")
_NUM = re.compile(r"-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")


def _load(folder: Path) -> dict:
    return json.loads((folder / "summary.json").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def pair(report, my_report) -> tuple[dict, dict]:
    return _load(report), _load(my_report)


def _verdicts(summary: dict) -> dict[str, str]:
    return {c["id"]: c["verdict"] for c in summary["claims"]}


def test_paper_vs_my_actuator_lists_exactly_the_claims_whose_verdicts_differ(pair):
    a, b = pair
    va, vb = _verdicts(a), _verdicts(b)
    want = sorted(k for k in va if k in vb and va[k] != vb[k])
    got = compare_summaries(a, b)
    assert sorted(c.id for c in got.claims) == want
    for c in got.claims:
        assert (c.verdict_a, c.verdict_b) == (va[c.id], vb[c.id])
    assert got.n_claims == len(va) == 80


def test_paper_vs_my_actuator_parameters(pair):
    a, b = pair
    got = {p.key: p for p in compare_summaries(a, b).parameters}
    want = {f"{s}.{k}" for s in a["parameters"] for k in a["parameters"][s]
            if a["parameters"][s][k] != b["parameters"][s][k]}
    assert set(got) == want
    assert {"plant.D_p", "plant.K_s"} <= set(got)
    mine = load_params(MINE)
    paper = load_params(PAPER)
    for key, new, old in (("plant.D_p", mine.plant.D_p, paper.plant.D_p),
                          ("plant.K_s", mine.plant.K_s, paper.plant.K_s)):
        assert got[key].a == pytest.approx(old, rel=1e-12)
        assert got[key].b == pytest.approx(new, rel=1e-12)
        assert got[key].rel_change == pytest.approx((new - old) / old, rel=1e-12)
    assert got["plant.D_p"].unit == "m^3/rad" and got["plant.K_s"].unit == "N/m"
    # 4 cm^3/rev and 20 N/mm (the file's own words), in SI
    assert got["plant.D_p"].b == pytest.approx(4e-6 / (2 * 3.141592653589793), rel=1e-12)
    assert got["plant.K_s"].b == pytest.approx(2e4, rel=1e-12)


def test_moved_numbers_are_numbers_of_the_two_evidence_texts(pair):
    a, b = pair
    got = compare_summaries(a, b)
    seen = 0
    for c in got.claims + got.held_moved:
        assert {k for k, _ in c.causes} <= {p.key for p in got.parameters}
        for x in c.checks:
            for n in x.numbers:
                assert n.a != n.b
                if n.where == "evidence":
                    assert n.a in {float(t) for t in _NUM.findall(x.evidence_a)}
                    assert n.b in {float(t) for t in _NUM.findall(x.evidence_b)}
                    seen += 1
    assert seen > 0
    # alpha of (3) at x_cyl = 0 is proportional to D_p (K_s does not enter): it doubles
    eq3 = next(c for c in got.held_moved + got.claims if c.id == "eq3-alpha")
    moved = {n.label: n for x in eq3.checks for n in x.numbers if n.where == "extra"}
    printed = moved["extra.printed_at_x0 = #"]
    ratio = load_params(MINE).plant.D_p / load_params(PAPER).plant.D_p
    assert printed.b / printed.a == pytest.approx(ratio, rel=1e-9)


def test_a_summary_compared_with_itself_has_no_differences(pair):
    a, _ = pair
    got = compare_summaries(a, copy.deepcopy(a))
    assert got.parameters == () and got.claims == () and got.held_moved == ()
    assert got.checks_changed == () and got.only_in == {}


def _check(cid, section, verdict, evidence, extra=None):
    return {"id": cid, "section": section, "verdict": verdict, "evidence": evidence,
            "extra": extra or {}, "error": ""}


def _claim(cid, checks, verdict):
    return {"id": cid, "where": "eq. (1)", "quote": "q", "verdict": verdict, "checks": checks,
            "decided_by": checks, "reason": verdict, "supporting": []}


def _synthetic() -> tuple[dict, dict]:
    a = {"parameters": {"plant": {"D_p": 1e-6, "K_s": 1e4}, "environment": {"K_e": 1e4}},
         "checks": [_check("f1", "frequency", "confirmed",
                           "phase margin 31.5 deg at K_e = 1e+04 N/m, C1 stable",
                           {"margin": 31.5, "K_e": 1e4}),
                    _check("u1", "units", "confirmed", "dimensions agree: 1 of 1 terms")],
         "claims": [_claim("flips", ["f1"], "confirmed"), _claim("stays", ["u1"], "confirmed")]}
    b = copy.deepcopy(a)
    b["parameters"]["plant"]["K_s"] = 2e4
    b["checks"][0].update(verdict="gap", evidence="phase margin 12 deg at K_e = 1e+04 N/m, "
                                                  "C1 stable", extra={"margin": 12.0, "K_e": 1e4})
    b["claims"][0]["verdict"] = "gap"
    return a, b


def test_synthetic_pair_one_flip_one_parameter():
    a, b = _synthetic()
    got = compare_summaries(a, b, register=Register((), ()))
    assert [p.key for p in got.parameters] == ["plant.K_s"]
    assert got.parameters[0].rel_change == pytest.approx(1.0)
    assert [c.id for c in got.claims] == ["flips"]
    flip = got.claims[0]
    assert [k for k, _ in flip.causes] == ["plant.K_s"]
    assert "frequency" in flip.causes[0][1] and "approximate" in flip.causes[0][1]
    (chk,) = flip.checks
    assert (chk.id, chk.verdict_a, chk.verdict_b, chk.decides_a, chk.decides_b) == \
        ("f1", "confirmed", "gap", True, True)
    assert sorted((n.where, n.a, n.b) for n in chk.numbers) == \
        [("evidence", 31.5, 12.0), ("extra", 31.5, 12.0)]  # K_e, C1 and 1e+04 did not move
    assert [c.id for c in got.checks_changed] == ["f1"]
    assert got.held_moved == ()
    data = got.to_json()
    assert data["counts"]["claims_changed"] == 1 and data["counts"]["parameters_changed"] == 1
    assert json.loads(json.dumps(data)) == data


def test_synthetic_cause_from_register_assumptions_and_units_read_no_parameter():
    a, b = _synthetic()
    b["claims"][1]["verdict"] = "erratum"  # a flip whose only check is a units check
    reg = Register((Claim("flips", "q", "eq. (1)", "stability", "m", ("f1",), ("plant.K_s",)),),
                   ())
    got = {c.id: c for c in compare_summaries(a, b, register=reg).claims}
    assert got["flips"].causes == (("plant.K_s", "assumed by the claim (claims register)"),)
    assert CHECK_READS["units"] == () and got["stays"].causes == ()


def test_evidence_numbers_pairing():
    a = "C1 at x_lim1 = 0.05 m (m^3/rad): 3 of 7 stable, largest |z| 1.02; K_e 1e3-1e7 N/m"
    b = "C1 at x_lim1 = 0.05 m (m^3/rad): 5 of 7 stable, largest |z| 0.98; K_e 1e3-1e7 N/m"
    got = moved_numbers(a, b)
    assert [(n.a, n.b) for n in got] == [(3.0, 5.0), (1.02, 0.98)]
    assert got[1].label.endswith("largest |z| #")
    assert moved_numbers(a, a) == []


def test_bad_input_exits_2_naming_file_and_key(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('base = "paper"\n[plant]\nK_ss = 3\n', encoding="utf-8")
    out = tmp_path / "cmp"
    assert main(["compare", PAPER, str(bad), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "K_ss" in err and "Traceback" not in err
    assert not out.exists()  # B was checked before A was built
    missing = tmp_path / "nope.toml"
    assert main(["compare", str(missing), PAPER, "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert str(missing) in err and "not found" in err
    with pytest.raises(SystemExit) as exc:
        main(["compare", PAPER, "--out", str(out)])
    assert exc.value.code == 2


def test_cli_end_to_end(tmp_path, cache_dir, pair, capsys, monkeypatch):
    out = tmp_path / "cmp"
    assert main(["compare", PAPER, MINE, "--out", str(out), "--quiet",
                 "--cache-dir", str(cache_dir)]) == 0
    a, b = _load(out / "A"), _load(out / "B")
    assert _verdicts(a) == _verdicts(pair[0]) and _verdicts(b) == _verdicts(pair[1])
    data = json.loads((out / "compare.json").read_text(encoding="utf-8"))
    va, vb = _verdicts(a), _verdicts(b)
    assert sorted(c["id"] for c in data["claims_changed"]) == \
        sorted(k for k in va if va[k] != vb[k])
    assert {p["key"] for p in data["parameters"]} >= {"plant.D_p", "plant.K_s"}
    html = (out / "compare.html").read_text(encoding="utf-8")
    assert data["compare_id"] in html and "plant.D_p" in html
    n = len(data["claims_changed"])
    lead = (f"{n} of 80 claims of the paper change verdict" if n else
            "No claim of the paper changes verdict between A and B")
    assert lead in html
    assert f"{n} of 80 claims change verdict" in capsys.readouterr().out
    assert (out / "compare.pdf").read_bytes().startswith(b"%PDF-")
    # the same file twice: nothing differs, and B is A's report, built once
    same = tmp_path / "same"
    import hsea_analysis.report as rep

    built, real = [], rep.build_report
    monkeypatch.setattr(rep, "build_report", lambda p, where, **k: built.append(where) or
                        real(p, where, **k))
    assert main(["compare", PAPER, PAPER, "--out", str(same), "--quiet",
                 "--cache-dir", str(cache_dir)]) == 0
    assert len(built) == 1
    files = sorted(p.name for p in (same / "A").iterdir())
    assert "summary.json" in files and files == sorted(p.name for p in (same / "B").iterdir())
    assert all((same / "A" / f).read_bytes() == (same / "B" / f).read_bytes() for f in files)
    data = json.loads((same / "compare.json").read_text(encoding="utf-8"))
    assert data["counts"]["claims_changed"] == 0 and data["parameters"] == []
    assert data["counts"]["checks_changed"] == 0


def test_same_set_counts_what_params_equality_leaves_out(tmp_path):
    """compare copies A's report for B only for the same set: a file that differs in its
    [uncertainty] section alone (or names another file) is another report, although
    ``Params.__eq__`` (the values) calls the two equal."""
    from hsea_analysis.report.compare_render import _same_set

    text = Path(MINE).read_text(encoding="utf-8")
    assert 'plusminus = "5 %"' in text
    f = tmp_path / "mine.toml"
    f.write_text(text, encoding="utf-8")
    a = load_params(f)
    assert _same_set(a, load_params(f))
    f.write_text(text.replace('plusminus = "5 %"', 'plusminus = "20 %"', 1), encoding="utf-8")
    b = load_params(f)
    assert a == b and a.uncertain != b.uncertain  # what made compare copy A for B
    assert not _same_set(a, b)
    g = tmp_path / "copy.toml"
    g.write_text(text, encoding="utf-8")
    assert not _same_set(a, load_params(g))  # B's report names its own file
