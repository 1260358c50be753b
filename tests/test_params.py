"""Parameter model: loading, units, validation, and the CLI's handling of bad files."""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

from hsea_analysis.cli import main
from hsea_analysis.params import (
    MAX_FILE_BYTES,
    ParameterError,
    Plant,
    load_params,
    paper_params,
    parse_params,
    to_si,
)

PAPER_TOML = (Path(__file__).parents[1] / "hsea_analysis" / "paper.toml").read_text()


def _mutate(old: str, new: str) -> str:
    """The paper's file with one line's text replaced (the old text must be present)."""
    if old not in PAPER_TOML:
        raise KeyError(old)
    return PAPER_TOML.replace(old, new, 1)


# ------------------------------------------------------------------ units against hand values


@pytest.mark.parametrize(
    "raw, unit, expected",
    [
        ("10 N/mm", "N/m", 1.0e4),
        ("7e8 Pa", "Pa", 7.0e8),
        ("700 MPa", "Pa", 7.0e8),
        ("7 bar", "Pa", 7.0e5),
        ("2.3758e-3 m^2", "m^2", 2.3758e-3),
        ("23.758 cm^2", "m^2", 2.3758e-3),
        ("1 cm^3/revolution", "m^3/rad", 1e-6 / (2 * math.pi)),
        ("2.4e-11 m^5/(N*s)", "m^5/(N*s)", 2.4e-11),
        ("50 mm", "m", 0.05),
        ("1 ms", "s", 1e-3),
        (3, "kg", 3.0),
        (2.5e-3, "m^2", 2.5e-3),
    ],
)
def test_unit_conversion_against_hand_values(raw, unit, expected):
    assert to_si(raw, unit, "x") == pytest.approx(expected, rel=1e-12)


def test_paper_values_in_si():
    p = paper_params()
    assert p.plant.K_s == pytest.approx(1.0e4, rel=1e-12)
    assert p.controller.beta_e == pytest.approx(7.0e8, rel=1e-12)
    assert p.plant.D_p == pytest.approx(2e-6 / (2 * math.pi), rel=1e-12)
    assert p.K_es == pytest.approx(1e4 * 1e4 / 2e4, rel=1e-12)
    assert p.run.substeps == 10 and isinstance(p.run.substeps, int)


def test_every_entry_has_source_or_assumption():
    p = paper_params()
    names = {f"{e.section}.{e.name}" for e in p.entries}
    assert len(names) == len(p.entries)
    for e in p.entries:
        assert bool(e.source) != bool(e.assumed), f"{e.section}.{e.name} needs exactly one"
    assumed = {f"{e.section}.{e.name}" for e in p.entries if e.assumed}
    # the values the paper never states must be marked as assumed
    for key in ("plant.D_p", "plant.x_lim1", "plant.x_lim2", "plant.beta_e",
                "environment.K_e_rigid", "reference.F_max", "run.t_final"):
        assert key in assumed


def test_round_trip_through_a_file(tmp_path):
    f = tmp_path / "mine.toml"
    f.write_text(PAPER_TOML)
    a, b = load_params(f), paper_params()
    assert a == b
    assert a.as_dict() == b.as_dict()
    assert a.source_sha256 == b.source_sha256


def test_replace_revalidates():
    p = paper_params()
    q = p.replace("environment", K_e=2e4)
    assert q.environment.K_e == 2e4 and p.environment.K_e == 1e4
    with pytest.raises(ParameterError, match="K_e must be > 0"):
        p.replace("environment", K_e=-1.0)
    with pytest.raises(ParameterError, match="V1"):
        p.replace("plant", x_lim1=0.09)


# ------------------------------------------------------------------ the volume check at both ends


def test_volume_check_at_both_stroke_ends():
    pl = paper_params().plant
    # V1 = V_A0 - A1 x_lim1 reaches zero at x_lim1 = V_A0/A1 = 81.0 mm
    x1 = pl.V_A0 / pl.A1
    # V2 = V_B0 - A2 x_lim1 reaches zero at x_lim1 = V_B0/A2 = 324 mm
    x2 = pl.V_B0 / pl.A2
    assert x1 == pytest.approx(0.080983, rel=1e-4) and x2 == pytest.approx(0.323977, rel=1e-4)
    ok = _mutate('x_lim1 = { value = "50 mm"', f'x_lim1 = {{ value = "{0.999 * x1 * 1e3} mm"')
    parse_params(ok)
    bad1 = _mutate('x_lim1 = { value = "50 mm"', f'x_lim1 = {{ value = "{1.001 * x1 * 1e3} mm"')
    with pytest.raises(ParameterError, match=r"V1 = V_A0 - A1\*x_lim1 .* not positive"):
        parse_params(bad1)
    # shrink V_B0 so that chamber B is the one that empties, at the +x_lim1 end
    bad2 = _mutate('V_B0   = { value = "5.702e-4 m^3"', 'V_B0   = { value = "0.8e-4 m^3"')
    with pytest.raises(ParameterError, match=r"V2 = V_B0 - A2\*x_lim1 .* not positive"):
        parse_params(bad2)
    assert isinstance(pl, Plant)


# ------------------------------------------------------------------ malformed files

MALFORMED = [
    ("not-toml", _mutate("[impedance]", "[impedance"), r"not valid TOML.*line"),
    ("unknown-key-typo", _mutate("K_s    =", "K_ss   ="), r"unknown key 'plant.K_ss'.*did you mean 'K_s'"),
    ("unknown-section", _mutate("[impedance]", "[impedence]"), r"unknown section or key 'impedence'.*did you mean 'impedance'"),
    ("missing-key", re.sub(r"(?m)^m_load .*\n", "", PAPER_TOML), r"missing key 'plant.m_load'.*mass"),
    ("missing-section", PAPER_TOML.split("[run]")[0], r"missing section \[run\]"),
    ("wrong-dimension", _mutate('"10 N/mm"', '"3 kg"'), r"plant.K_s expects a stiffness \(N/m\); got '3 kg'"),
    ("wrong-dimension-pressure", _mutate('beta_e = { value = "7e8 Pa"', 'beta_e = { value = "7e8 m"'), r"controller.beta_e expects a pressure \(Pa\)"),
    ("unparsable-unit", _mutate('"20 kg"', '"20 kilobananas"'), r"plant.m_cyl expects a mass.*could not read '20 kilobananas'"),
    ("non-finite", _mutate('"100 kg"', '"inf kg"'), r"plant.m_load must be finite"),
    ("nan-number", _mutate('K_t = { value = "250 N/m"', "K_t = { value = nan"), r"impedance.K_t must be finite"),
    ("non-positive", _mutate('"2000 N*s/m"', '"-2000 N*s/m"'), r"plant.B_cyl must be > 0"),
    ("zero-area", _mutate('"1.76e-3 m^2"', '"0 m^2"'), r"plant.A2 must be > 0"),
    ("negative-gain", _mutate('k1   = { value = "100 1/s"', 'k1   = { value = "-100 1/s"'), r"drc.k1 must be > 0"),
    ("volume-nonpositive", _mutate('x_lim1 = { value = "50 mm"', 'x_lim1 = { value = "90 mm"'), r"chamber volume V1"),
    ("wrong-type", _mutate('"10 kg"', "[10]"), r"impedance.M_t expects a mass.*got list"),
    ("boolean", _mutate('"1e4 N/m"', "true"), r"environment.K_e expects a stiffness.*boolean"),
    ("unknown-entry-field", _mutate('source = "eq. (35)" }', 'sorce = "eq. (35)" }'), r"unknown field 'impedance.M_t.sorce'.*did you mean 'source'"),
    ("empty-assumed", _mutate('x_lim2 = { value = "100 mm", assumed = "never stated; load travel larger', 'x_lim2 = { value = "100 mm", assumed = " ", zzz = "never stated; load travel larger').replace(', zzz = "never stated; load travel larger than the piston stroke so that the piston end-stop is the binding limit"', ''), r"'plant.x_lim2.assumed' is empty; say why the value was chosen"),
    ("empty-source", _mutate('{ value = "10 kg", source = "eq. (35)" }', '{ value = "10 kg", source = "" }'), r"'impedance.M_t.source' is empty; say where the value comes from"),
    ("entry-without-value", _mutate('{ value = "10 kg", source = "eq. (35)" }', '{ source = "eq. (35)" }'), r"'impedance.M_t' is a table without 'value'"),
    ("bad-substeps", _mutate("substeps = { value = 10", "substeps = { value = 2.5"), r"run.substeps must be a whole number"),
    ("bad-sign", _mutate("sign = { value = -1, assumed = \"eq. (37)", "sign = { value = 3, assumed = \"eq. (37)"), r"pid_position.sign must be \+1 or -1"),
    ("title-not-text", _mutate('title = "Nie', 'title = 3\n#"Nie'), r"'title' must be text"),
    ("x_e-outside", _mutate('x_e       = { value = "0 m"', 'x_e       = { value = "0.5 m"'), r"environment.x_e .* outside the load travel"),
    # round 7 (fuzz): a RecursionError traceback; a run without a sample; a ramp past the end
    ("nested-too-deep", _mutate('title = "Nie', "title = " + "[" * 3000 + "]" * 3000 + '\n#"Nie'), r"not valid TOML here: arrays or inline tables nested too deeply"),
    ("t_final-below-dt", _mutate('t_final  = { value = "10 s"', 't_final  = { value = "10 ms"').replace('dt       = { value = "1 ms"', 'dt       = { value = "20 ms"'), r"run.t_final = 0.01 s is shorter than one control period run.dt = 0.02 s"),
    # run_checks: eq39-d1 "OverflowError: math range error" (check exited 1), nan in prop1
    ("disturbance-overflows", _mutate('c     = { value = "0.1 1/s"', 'c     = { value = "1e6 1/s"'), r"the decaying disturbance term of \(39\).* = 1000 \* exp\(1e\+06\) N/s at t = 0 .*beyond the plausible range of an amplitude \(1e\+09 N/s\)"),
    ("ramp-after-end", _mutate('t_final  = { value = "10 s"', 't_final  = { value = "2 s"'), r"reference.t_start \+ reference.t_rise = 0.5 s \+ 2 s = 2.5 s, after the end of the run run.t_final = 2 s"),
]


@pytest.mark.parametrize("name, text, pattern", MALFORMED, ids=[m[0] for m in MALFORMED])
def test_malformed_file_gives_clear_error(tmp_path, capsys, name, text, pattern):
    f = tmp_path / f"{name}.toml"
    f.write_text(text)
    with pytest.raises(ParameterError, match=pattern) as info:
        load_params(f)
    assert str(f) in str(info.value)  # the message names the file
    # the command line prints the same message, no traceback, and exits 2
    code = main(["params", "--params", str(f)])
    err = capsys.readouterr().err
    assert code == 2
    assert "Traceback" not in err and re.search(pattern, err)


def test_every_malformed_case_is_distinct():
    assert len(MALFORMED) >= 15
    assert len({m[2] for m in MALFORMED}) == len(MALFORMED)


def test_missing_file_is_a_user_error(capsys):
    assert main(["params", "--params", "/nonexistent/hsea.toml"]) == 2
    assert "parameter file not found" in capsys.readouterr().err


def _fifo(tmp_path):
    f = tmp_path / "pipe.toml"
    os.mkfifo(f)
    return f


@pytest.mark.parametrize("make", [lambda tmp: Path("/dev/zero"), _fifo],
                         ids=["dev-zero", "named-pipe"])
def test_device_or_pipe_is_refused_without_reading(tmp_path, capsys, make):
    # round 7 (fuzz): /dev/zero was read for ever (the command never ended), a pipe blocked
    f = make(tmp_path)
    t0 = time.monotonic()
    with pytest.raises(ParameterError, match=rf"^{re.escape(str(f))}: not a regular file"):
        load_params(f)
    base = tmp_path / "uses_it.toml"
    base.write_text(f'base = "{f}"\n')
    with pytest.raises(ParameterError, match=rf"^{re.escape(str(f))}: not a regular file"):
        load_params(base)
    assert main(["params", "--params", str(f)]) == 2
    err = capsys.readouterr().err
    assert "not a regular file" in err and "Traceback" not in err
    assert time.monotonic() - t0 < 5.0


def test_oversized_file_is_refused(tmp_path):
    f = tmp_path / "huge.toml"
    f.write_bytes(b'base = "paper"\n#' + b"x" * MAX_FILE_BYTES + b"\n")
    with pytest.raises(ParameterError, match=rf"{re.escape(str(f))}: larger than 10 MB"):
        load_params(f)
    # one just under the bound loads (the bound is on the file, not on its comments)
    f.write_bytes(b'base = "paper"\n#' + b"x" * (MAX_FILE_BYTES - 100) + b"\n")
    assert load_params(f).plant.K_s == paper_params().plant.K_s


def test_crlf_file_reads_as_its_text(tmp_path):
    # the bounded reader translates newlines as Path.read_text did: same values, same digest
    f = tmp_path / "crlf.toml"
    f.write_bytes(b'base = "paper"\r\n[plant]\r\nK_s = "20 N/mm"\r\n')
    g = tmp_path / "lf.toml"
    g.write_bytes(b'base = "paper"\n[plant]\nK_s = "20 N/mm"\n')
    a, b = load_params(f), load_params(g)
    assert a.plant.K_s == 2e4 and a.source_sha256 == b.source_sha256


def test_empty_params_path_is_named(capsys):
    # round 7 (fuzz): --params "" said ".: is a folder, not a parameter file"
    with pytest.raises(ParameterError, match=r"parameter file '': the path is empty"):
        load_params("")
    assert main(["params", "--params", ""]) == 2
    assert "the path is empty" in capsys.readouterr().err


def test_params_command_prints_sources_and_assumptions(capsys):
    assert main(["params"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"plant\.K_s\s+10000\s+N/m\s+source: Table 1", out)
    assert re.search(r"plant\.D_p\s+3\.1831e-07\s+m\^3/rad\s+ASSUMED", out)
    assert out.count("\n") > len(paper_params().entries)


def test_console_script_help_for_every_subcommand():
    for args in ([], ["check"], ["params"]):
        r = subprocess.run([sys.executable, "-m", "hsea_analysis.cli", *args, "--help"],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        assert "--params" in r.stdout


def test_example_user_file_in_reports_loads():
    f = Path(__file__).parents[1] / "reports" / "my_actuator.toml"
    p = load_params(f)
    assert p.plant.D_p != paper_params().plant.D_p  # it really is a different actuator


def test_readme_lists_every_assumed_value():
    readme = (Path(__file__).parents[1] / "README.md").read_text()
    for e in paper_params().entries:
        if e.assumed:
            assert f"`{e.section}.{e.name}`" in readme, f"README does not list {e.section}.{e.name}"
    # and its table shows each declared envelope as paper.toml writes it
    raw = tomllib.loads(PAPER_TOML)
    rows = {line.split("|")[1].strip(): line for line in readme.splitlines()
            if line.startswith("| `")}
    declared = paper_params().assumptions()
    assert len(declared) >= 20
    for a in declared:
        section, name = a.key.split(".")
        e = raw[section][name]
        want = (f"[{e['range'][0]}, {e['range'][1]}] ({a.scale})" if "range" in e
                else "{" + ", ".join(str(v) for v in e["readings"]) + "}")
        row = rows.get(f"`{a.key}`")
        assert row is not None, f"README's table has no row for {a.key}"
        assert row.split("|")[3].strip() == want, f"README's range for {a.key}: want {want}"


# ------------------------------------------------------------------ replace runs the file's checks


@pytest.mark.parametrize("section, changes, pattern", [
    ("pid_position", {"sign": 0.5}, r"pid_position\.sign must be \+1 or -1; got 0\.5"),
    ("pid_force", {"sign": 0.0}, r"pid_force\.sign must be \+1 or -1"),
    ("environment", {"x_e": 0.2}, r"environment\.x_e = 0\.2 m lies outside the load travel"),
    ("plant", {"K_s": True}, r"plant\.K_s expects a stiffness \(N/m\); got the boolean True"),
    ("plant", {"K_s": None}, r"plant\.K_s expects a stiffness.*got NoneType"),
    ("plant", {"K_s": "20 kg"}, r"plant\.K_s expects a stiffness \(N/m\); got '20 kg'"),
    ("run", {"substeps": 2.5}, r"run\.substeps must be a whole number"),
    ("run", {"substeps": 2000}, r"run\.substeps = 2000 lies outside the plausible range \[1, 200\]"),
    ("environment", {"K_e": 1e300}, r"plausible range \[0\.001, 1e\+13\] N/m"),
    ("plant", {"m_cyl": 1e-300}, r"plant\.m_cyl = 1e-300 kg lies outside the plausible range"),
    ("plant", {"x_lim1": 0.09}, r"chamber volume V1"),
    ("plant", {"K_ss": 1.0}, r"unknown key 'plant\.K_ss'.*did you mean 'K_s'"),
    ("plantt", {"K_s": 1.0}, r"unknown section 'plantt'"),
])
def test_replace_runs_the_checks_of_a_file(section, changes, pattern):
    with pytest.raises(ParameterError, match=pattern) as info:
        paper_params().replace(section, **changes)
    assert str(info.value).startswith("<replace>:")


def test_replace_updates_entries_and_accepts_dotted_keys_and_units():
    p = paper_params()
    q = p.replace(**{"plant.K_s": "20 N/mm", "run.substeps": 20.0})
    assert q.plant.K_s == 2e4 and q.run.substeps == 20 and isinstance(q.run.substeps, int)
    e = {f"{x.section}.{x.name}": x for x in q.entries}
    assert e["plant.K_s"].value == 2e4 and e["plant.K_s"].set_by.value == "replace"
    assert e["plant.K_s"].origin == "replace" and e["plant.K_s"].source is None
    assert e["plant.m_cyl"] == {f"{x.section}.{x.name}": x for x in p.entries}["plant.m_cyl"]
    assert q.replace(**{"plant.K_s": 1e4, "run.substeps": 10}) == p  # equal values again
    with pytest.raises(ParameterError, match=r"'K_s' must be written section\.key"):
        p.replace(K_s=1.0)


def test_work_per_simulation_is_bounded_up_front():
    with pytest.raises(ParameterError, match=r"run\.t_final / run\.dt \* run\.substeps = .*"
                                             r"6e\+07 plant steps.*at most 5e\+06"):
        paper_params().replace("run", dt=1e-5, t_final=600.0, substeps=1)


def test_every_field_declares_a_range_holding_the_paper_value():
    import dataclasses

    p = paper_params()
    for sec in p.as_dict():
        for f in dataclasses.fields(getattr(p, sec)):
            md = f.metadata
            assert md["lo"] < md["hi"], f"{sec}.{f.name}"
            assert md["lo"] <= getattr(getattr(p, sec), f.name) <= md["hi"], f"{sec}.{f.name}"


def test_params_command_escapes_control_characters(tmp_path, capsys):
    text = PAPER_TOML.replace('title = "Nie', 'title = "\\u001b]0;pwned\\u0007\\u001b[31mNie', 1)
    text = text.replace('source = "Table 1" }', 'source = "Table 1\\r\\u001b[2K99999 N/m" }', 1)
    f = tmp_path / "esc.toml"
    f.write_text(text)
    assert "\x1b" in load_params(f).title  # the value itself is kept
    assert main(["params", "--params", str(f)]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\r" not in out and "\x07" not in out
    assert "\\x1b]0;pwned\\x07\\x1b[31mNie" in out
    assert re.search(r"plant\.m_cyl\s+20\s+kg\s+source: Table 1\\r\\x1b\[2K99999 N/m", out)


@pytest.mark.parametrize("text, shown", [
    ('base = "paper"\n[plant]\n"\\u001b[31mK_s\\u0007" = 1\n',
     r"unknown key 'plant.\x1b[31mK_s\x07'; did you mean 'K_s'?"),
    ('base = "\\u001b]0;pwned\\u0007.toml"\n', r"base '\x1b]0;pwned\x07.toml' not found"),
])
def test_error_messages_escape_control_characters(tmp_path, capsys, text, shown):
    # round 7 (fuzz): an error quoting a key or a base of the file sent its ESC/BEL
    # characters to the terminal raw (the parameter table already escaped them)
    f = tmp_path / "esc.toml"
    f.write_text(text)
    assert main(["params", "--params", str(f)]) == 2
    err = capsys.readouterr().err
    assert "\x1b" not in err and "\x07" not in err and shown in err, err
