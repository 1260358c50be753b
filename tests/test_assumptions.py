"""Assumption envelopes of the parameter files: declarations, loader errors, evaluation points."""

from __future__ import annotations

import json
import math
import re
import tomllib
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hsea_analysis.cli import main
from hsea_analysis.params import (
    Assumption,
    ParameterError,
    envelope_points,
    load_params,
    paper_params,
    stroke_force_bound,
)

ROOT = Path(__file__).parents[1]
PAPER_TOML = (ROOT / "hsea_analysis" / "paper.toml").read_text()
RAW = tomllib.loads(PAPER_TOML)


def _claims_files() -> list[Path]:
    return [p for p in (ROOT / "hsea_analysis" / "claims.toml",
                        ROOT / "hsea_analysis" / "ledger" / "claims.toml") if p.exists()]


def _raw_entries():
    """(key, table) of every inline-table entry of paper.toml, read by tomllib independently."""
    for section, table in RAW.items():
        if isinstance(table, dict):
            for name, entry in table.items():
                if isinstance(entry, dict):
                    yield f"{section}.{name}", entry


# ------------------------------------------------------------------ paper.toml declarations


def test_every_assumed_entry_declares_an_envelope_with_a_reason():
    declared = {a.key: a for a in paper_params().assumptions()}
    assumed = [k for k, e in _raw_entries() if "assumed" in e]
    assert len(assumed) >= 17
    for key in assumed:
        assert key in declared, f"{key} is assumed but declares no range or readings"
        assert declared[key].range_reason.strip(), key
        assert declared[key].reason == dict(_raw_entries())[key]["assumed"]


def test_required_envelopes_are_declared():
    keys = {a.key for a in paper_params().assumptions()}
    required = {"plant.D_p", "plant.beta_e", "reference.F_max", "reference.t_start",
                "reference.t_rise", "environment.K_e_rigid", "environment.B_e_rigid",
                "environment.x_e", "adaptation.K_e_hat0", "adaptation.B_e_hat0",
                "plant.x_lim1", "plant.x_lim2", "pid_position.sign", "pid_force.sign",
                "adaptation.gain_K", "adaptation.gain_B", "plant.K_s", "environment.t_switch",
                "reading.stiffness_change", "reading.force_error"}
    assert required <= keys, sorted(required - keys)


def test_every_claim_assumption_is_declared():
    declared = {a.key for a in paper_params().assumptions()}
    files = _claims_files()
    assert files
    n = 0
    for f in files:
        for claim in tomllib.loads(f.read_text())["claim"]:
            for key in claim["assumptions"]:
                n += 1
                assert key in declared, f"{f.name}: claim {claim['id']!r} reads {key!r}, " \
                                        "which declares no envelope"
    assert n > 100


def test_ranges_hold_the_chosen_value_and_ends_match_the_text():
    """Ends against values computed by hand from the strings written in paper.toml."""
    by_key = {a.key: a for a in paper_params().assumptions()}
    for a in by_key.values():
        if a.range is not None:
            lo, hi = a.range
            assert lo < hi and lo <= a.value <= hi, a.key
        else:
            assert a.value in a.readings and len(set(a.readings)) == len(a.readings), a.key
    rev = 2 * math.pi
    assert by_key["plant.D_p"].range == pytest.approx((0.5e-6 / rev, 10e-6 / rev), rel=1e-12)
    assert by_key["plant.D_p"].scale == "log"  # 20x: log by default
    assert by_key["plant.beta_e"].range == pytest.approx((0.6e9, 1.8e9), rel=1e-12)
    assert by_key["plant.beta_e"].scale == "linear"  # 3x: linear by default
    assert by_key["plant.K_s"].readings == pytest.approx((1e4, 1e7), rel=1e-12)
    assert by_key["adaptation.gain_B"].readings == pytest.approx((66.0, 1 / 66), rel=1e-12)
    assert by_key["adaptation.gain_K"].group == by_key["adaptation.gain_B"].group == "gamma"
    assert by_key["pid_position.sign"].readings == (-1.0, 1.0)
    assert by_key["reading.force_error"].readings == ("F_s", "F_e")
    assert by_key["reading.stiffness_change"].readings == ("step", "ramp")


def test_F_max_range_is_under_the_stroke_bound():
    p = paper_params()
    # by hand: K_es = 1e4*1e4/2e4 = 5e3 N/m; 0.9 * 0.05 m * 5e3 N/m = 225 N
    assert stroke_force_bound(p) == pytest.approx(225.0, rel=1e-12)
    lo, hi = next(a for a in p.assumptions() if a.key == "reference.F_max").range
    assert (lo, hi) == (10.0, 200.0) and hi <= 225.0


def test_readings_section_does_not_change_the_analyses_inputs():
    p = paper_params()
    assert set(p.as_dict()) == {"plant", "controller", "environment", "impedance", "drc",
                                "pid_position", "pid_force", "adaptation", "disturbance",
                                "reference", "run"}
    assert all(e.section != "reading" for e in p.entries)
    # the snapshot of SI values taken before any envelope existed (params helper)
    before = json.loads((ROOT / "tests" / "data" / "params_si_before.json").read_text())
    assert json.dumps(p.as_dict(), sort_keys=True) == json.dumps(before["paper"],
                                                                 sort_keys=True)
    mine = load_params(ROOT / "reports" / "my_actuator.toml")
    assert json.dumps(mine.as_dict(), sort_keys=True) == json.dumps(before["my_actuator"],
                                                                    sort_keys=True)
    assert (p.reading.force_error, p.reading.stiffness_change) == ("F_s", "step")


def test_replace_sweeps_every_envelope():
    p = paper_params()
    for a in p.assumptions():
        for v in envelope_points(a, 5):
            if a.group is None:
                q = p.replace(**{a.key: v})
                section, name = a.key.split(".")
                assert getattr(getattr(q, section), name) == v, a.key
    gamma = [a for a in p.assumptions() if a.group == "gamma"]
    q = p.replace(**{a.key: a.readings[1] for a in gamma})
    assert q.adaptation.gain_K == pytest.approx(1e-3) and q.adaptation.gain_B == 1 / 66
    with pytest.raises(ParameterError, match=r"reading\.force_error must be one of 'F_s', "
                                             r"'F_e'; got 'F_x'"):
        p.replace(**{"reading.force_error": "F_x"})


# ------------------------------------------------------------------ malformed declarations

D_P_LINE = next(line for line in PAPER_TOML.splitlines() if line.startswith("D_p "))
D_P_HEAD = 'D_p    = { value = "2 cm^3/revolution", assumed = "never stated"'


def _paper_with(line_for_dp: str) -> str:
    return PAPER_TOML.replace(D_P_LINE, line_for_dp, 1)


def _dp(fields: str) -> str:
    return _paper_with(D_P_HEAD + (", " + fields if fields else "") + " }")


MALFORMED = [
    ("not-a-2-list", _dp('range = ["1 cm^3/rev"], range_reason = "r"'),
     r"'plant\.D_p\.range' must be a list of two values \[lo, hi\].*got \['1 cm\^3/rev'\]"),
    ("wrong-unit", _dp('range = ["1 cm^3", "5 cm^3/rev"], range_reason = "r"'),
     r"plant\.D_p\.range\[0\] expects .*m\^3/rad.*got"),
    ("lo-ge-hi", _dp('range = ["5 cm^3/rev", "1 cm^3/rev"], range_reason = "r"'),
     r"'plant\.D_p\.range' must have lo < hi; got \[7\.95775e-07, 1\.59155e-07\] m\^3/rad"),
    ("outside-own-range", _dp('range = ["3 cm^3/rev", "5 cm^3/rev"], range_reason = "r"'),
     r"'plant\.D_p' = 3\.1831e-07 m\^3/rad lies outside its own range"),
    ("no-reason", _dp('range = ["1 cm^3/rev", "5 cm^3/rev"]'),
     r"'plant\.D_p' declares range without 'range_reason'"),
    ("reason-only", _dp('range_reason = "r"'),
     r"'plant\.D_p' gives 'range_reason' without 'range' or 'readings'"),
    ("unknown-field", _dp('range = ["1 cm^3/rev", "5 cm^3/rev"], range_resaon = "r"'),
     r"unknown field 'plant\.D_p\.range_resaon'; did you mean 'range_reason'\?"),
    ("bad-scale", _dp('range = ["1 cm^3/rev", "5 cm^3/rev"], range_reason = "r", scale = "ln"'),
     r"'plant\.D_p\.scale' must be 'log' or 'linear'; got 'ln'"),
    ("both", _dp('range = ["1 cm^3/rev", "5 cm^3/rev"], readings = ["2 cm^3/rev"], '
                 'range_reason = "r"'),
     r"'plant\.D_p' declares both 'range' and 'readings'"),
    ("readings-without-value", _dp('readings = ["1 cm^3/rev", "5 cm^3/rev"], range_reason = "r"'),
     r"'plant\.D_p\.readings' = .* do not include the chosen value 3\.18\d*e-07"),
    ("implausible-end", _dp('range = ["1e-9 cm^3/rev", "5 cm^3/rev"], range_reason = "r"'),
     r"plant\.D_p\.range\[0\] = 1\.59155e-16 m\^3/rad lies outside the plausible range"),
    ("sign-range", PAPER_TOML.replace('readings = [-1, 1], range_reason = "+1 is (37)',
                                      'range = [-1, 1], range_reason = "+1 is (37)', 1),
     r"'pid_position\.sign' is a sign key: declare its alternatives as readings"),
    ("choice-not-allowed", PAPER_TOML.replace('readings = ["F_s", "F_e"]',
                                              'readings = ["F_s", "F_r"]', 1),
     r"reading\.force_error\.readings\[1\] must be one of 'F_s', 'F_e'; got 'F_r'"),
    ("infeasible-F_max", PAPER_TOML.replace('range = ["10 N", "200 N"]',
                                            'range = ["10 N", "300 N"]', 1),
     (r"'reference\.F_max' range end 300\.0 N is infeasible for this file: reference\.F_max = "
     r"300 N exceeds the stroke bound 225 N")),
    ("infeasible-x_lim1", PAPER_TOML.replace('range = ["25 mm", "80.95 mm"]',
                                             'range = ["25 mm", "90 mm"]', 1),
     r"'plant\.x_lim1' range end 0\.09 m is infeasible for this file: chamber volume V1"),
    ("group-mismatch", PAPER_TOML.replace('"0.015151515151515152 s/m^2"], group',
                                          '"0.015151515151515152 s/m^2", "1 s/m^2"], group', 1),
     (r"group 'gamma': 'adaptation\.gain_B\.readings' has 3 values, "
     r"'adaptation\.gain_K\.readings' 2")),
]


@pytest.mark.parametrize("name, text, pattern", MALFORMED, ids=[m[0] for m in MALFORMED])
def test_malformed_declaration_raises_parameter_error(tmp_path, name, text, pattern):
    assert text != PAPER_TOML
    f = tmp_path / f"{name}.toml"
    f.write_text(text)
    with pytest.raises(ParameterError, match=pattern) as exc:
        load_params(f)
    assert str(exc.value).startswith(str(f)), str(exc.value)


@pytest.mark.parametrize("name, text, pattern", MALFORMED, ids=[m[0] for m in MALFORMED])
def test_malformed_declaration_exits_2(tmp_path, capsys, name, text, pattern):
    f = tmp_path / f"{name}.toml"
    f.write_text(text)
    assert main(["params", "--params", str(f)]) == 2
    err = capsys.readouterr().err
    assert re.search(pattern, err), err
    assert str(f) in err and "Traceback" not in err


def test_a_derived_file_loses_the_envelope_of_a_key_it_sets(tmp_path):
    f = tmp_path / "mine.toml"
    f.write_text('base = "paper"\n[plant]\nD_p = "20 cm^3/rev"\n')
    p = load_params(f)  # outside the paper's D_p range: the file's own value, no envelope
    assert "plant.D_p" not in {a.key for a in p.assumptions()}
    assert "plant.beta_e" in {a.key for a in p.assumptions()}


def test_an_inherited_envelope_that_no_longer_fits_raises_when_asked(tmp_path):
    f = tmp_path / "short.toml"
    # x_lim1 = 30 mm: the bound is 0.9*0.03*5e3 = 135 N < the paper's 200 N end
    f.write_text('base = "paper"\n[plant]\nx_lim1 = "30 mm"\n')
    p = load_params(f)  # the file loads: its values are fine
    assert p.plant.x_lim1 == pytest.approx(0.03)
    with pytest.raises(ParameterError, match=r"short\.toml: the envelope of 'reference\.F_max' "
                                             r"inherited from hsea_analysis/paper\.toml does not "
                                             r"fit this file.*exceeds the stroke bound 135 N"):
        p.assumptions()


# ------------------------------------------------------------------ evaluation points


def test_envelope_points_on_a_log_range_closed_form():
    rev = 2 * math.pi
    a = next(a for a in paper_params().assumptions() if a.key == "plant.D_p")
    lo, hi = 0.5e-6 / rev, 10e-6 / rev
    pts = envelope_points(a, 6)
    # ends, the chosen 2 cm^3/rev and lo * 20**(k/4), k = 1..3
    want = sorted([lo, hi, 2e-6 / rev] + [lo * 20 ** (k / 4) for k in (1, 2, 3)])
    assert pts == pytest.approx(want, rel=1e-12)
    assert envelope_points(a, 3) == pytest.approx((lo, 2e-6 / rev, hi), rel=1e-12)
    b = Assumption("x.y", 5.0, "", (1.0, 9.0), None, "linear", "", "")
    assert envelope_points(b, 5) == pytest.approx((1.0, 11 / 3, 5.0, 19 / 3, 9.0))
    # K_e_rigid: 1e5 * 1e3**(1/3) rounds to 999999.99...: that interior point is the chosen 1e6
    r = next(a for a in paper_params().assumptions() if a.key == "environment.K_e_rigid")
    assert envelope_points(r, 5) == pytest.approx((1e5, 1e6, 1e7, 1e8), rel=1e-12)
    k = next(a for a in paper_params().assumptions() if a.key == "plant.K_s")
    assert envelope_points(k, 7) == k.readings
    with pytest.raises(ValueError, match="n >= 3"):
        envelope_points(a, 2)


@settings(max_examples=300, deadline=None)
@given(lo=st.floats(1e-12, 1e12), f1=st.floats(1e-6, 1 - 1e-6), span=st.floats(1.001, 1e8),
       n=st.integers(3, 40), log=st.booleans())
def test_envelope_points_property(lo, f1, span, n, log):
    hi = lo * span
    v = lo * span ** f1 if log else lo + (hi - lo) * f1
    v = min(max(v, lo), hi)
    a = Assumption("x.y", v, "", (lo, hi), None, "log" if log else "linear", "", "")
    pts = envelope_points(a, n)
    assert list(pts) == sorted(pts) and len(set(pts)) == len(pts)
    assert lo in pts and v in pts and hi in pts
    assert all(lo <= x <= hi for x in pts)
    assert n - 1 <= len(pts) <= n  # the chosen value may coincide with one interior point
