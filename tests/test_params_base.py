"""``base`` files, ``--set`` overrides, where each value was set, and the short example file."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from types import SimpleNamespace

import pytest

from hsea_analysis.cli import main
from hsea_analysis.params import (
    PAPER_PARAMS_PATH,
    Origin,
    ParameterError,
    load_params,
    paper_params,
    parse_set,
)

ROOT = Path(__file__).parents[1]
DATA = Path(__file__).parent / "data"


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def _cli_error(capsys, *args) -> str:
    code = main(list(args))
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err
    return err


def test_three_line_file_changes_one_key_and_inherits_the_rest(tmp_path):
    f = _write(tmp_path / "mine.toml", 'base = "paper"\n[plant]\nK_s = "20 N/mm"\n')
    p, paper = load_params(f), paper_params()
    assert p.plant.K_s == 2e4
    expected = paper.as_dict()
    expected["plant"]["K_s"] = 2e4
    assert p.as_dict() == expected
    by_key = {f"{e.section}.{e.name}": e for e in p.entries}
    assert len(by_key) == len(paper.entries)
    ks = by_key.pop("plant.K_s")
    assert ks.set_by is Origin.FILE and ks.origin == str(f) and ks.source is None
    for e0 in paper.entries:
        key = f"{e0.section}.{e0.name}"
        if key == "plant.K_s":
            continue
        e = by_key[key]
        assert e.set_by is Origin.INHERITED and e.origin == PAPER_PARAMS_PATH
        assert (e.source, e.assumed, e.value) == (e0.source, e0.assumed, e0.value)
    assert p.title == paper.title  # no title of its own: inherited


def test_bases_chain_relative_to_the_file_naming_them(tmp_path):
    mid = _write(tmp_path / "shared" / "mid.toml",
                 'base = "paper"\ntitle = "mid"\n[plant]\nK_s = { value = "20 N/mm", '
                 'source = "spring sheet" }\n')
    top = _write(tmp_path / "proj" / "top.toml",
                 'base = "../shared/mid.toml"\n[plant]\nD_p = "4 cc/rev"\n'
                 '[run]\nsubsteps = 20\n')
    p = load_params(top)
    assert p.plant.K_s == 2e4 and p.run.substeps == 20 and p.title == "mid"
    assert p.plant.D_p == pytest.approx(4e-6 / (2 * math.pi), rel=1e-12)
    e = {f"{x.section}.{x.name}": x for x in p.entries}
    assert e["plant.K_s"].set_by is Origin.INHERITED and e["plant.K_s"].origin == str(
        tmp_path / "proj" / "../shared/mid.toml")
    assert e["plant.K_s"].source == "spring sheet"
    assert e["plant.D_p"].set_by is Origin.FILE and e["run.substeps"].set_by is Origin.FILE
    assert e["plant.m_cyl"].origin == PAPER_PARAMS_PATH
    assert p.source_path == str(top)
    # the digest covers the chain: changing the middle file changes it
    before = p.source_sha256
    mid.write_text(mid.read_text().replace("20 N/mm", "21 N/mm"))
    assert load_params(top).source_sha256 != before


@pytest.mark.parametrize("case", ["cycle", "self", "missing", "not-text", "empty"])
def test_bad_base_exits_2_naming_file_and_key(tmp_path, capsys, case):
    a = tmp_path / "a.toml"
    if case == "cycle":
        _write(tmp_path / "b.toml", 'base = "a.toml"\n')
        _write(a, 'base = "b.toml"\n')
        pattern = r"a\.toml: base 'b\.toml' makes a cycle|b\.toml: base 'a\.toml' makes a cycle"
    elif case == "self":
        _write(a, 'base = "a.toml"\n')
        pattern = r"a\.toml: base 'a\.toml' makes a cycle"
    elif case == "missing":
        _write(a, 'base = "nowhere.toml"\n')
        pattern = r"a\.toml: base 'nowhere\.toml' not found"
    elif case == "not-text":
        _write(a, "base = 3\n")
        pattern = r"a\.toml: 'base' must be text.*got 3"
    else:
        _write(a, 'base = ""\n')
        pattern = r"a\.toml: 'base' must be text"
    with pytest.raises(ParameterError, match=pattern):
        load_params(a)
    err = _cli_error(capsys, "params", "--params", str(a))
    assert re.search(pattern, err)


def test_errors_in_a_derived_file_name_that_file_and_the_key(tmp_path, capsys):
    cases = {
        "unknown-key": ('[plant]\nK_ss = "20 N/mm"\n', r"unknown key 'plant\.K_ss'.*did you mean 'K_s'"),
        "wrong-unit": ('[plant]\nK_s = "20 kg"\n', r"plant\.K_s expects a stiffness \(N/m\); got '20 kg'"),
        "out-of-range": ("[environment]\nK_e = 1e300\n", r"environment\.K_e = 1e\+300 N/m lies outside the plausible range \[0\.001, 1e\+13\]"),
        "base-in-table": ('[plant]\nbase = "paper"\n', r"unknown key 'plant\.base'"),
    }
    for name, (body, pattern) in cases.items():
        f = _write(tmp_path / f"{name}.toml", 'base = "paper"\n' + body)
        with pytest.raises(ParameterError, match=pattern) as info:
            load_params(f)
        assert str(info.value).startswith(str(f)), name
        err = _cli_error(capsys, "params", "--params", str(f))
        assert re.search(pattern, err) and str(f) in err


def test_an_error_in_a_base_names_the_base_file(tmp_path):
    _write(tmp_path / "base.toml", 'base = "paper"\n[plant]\nD_p = "2 cm^3"\n')
    top = _write(tmp_path / "top.toml", 'base = "base.toml"\n[plant]\nK_s = "20 N/mm"\n')
    with pytest.raises(ParameterError, match=r"base\.toml: plant\.D_p expects a displacement "
                                             r"per radian .*lacks the angle"):
        load_params(top)


def test_without_base_every_key_is_required(tmp_path):
    f = _write(tmp_path / "short.toml", '[plant]\nK_s = "20 N/mm"\n')
    with pytest.raises(ParameterError, match=r"missing key 'plant\.m_cyl'.*base = \"paper\""):
        load_params(f)
    g = _write(tmp_path / "no-controller.toml",
               (ROOT / "hsea_analysis" / "paper.toml").read_text().replace("[controller]\n"
                                                                          "beta_e", "#"))
    with pytest.raises(ParameterError, match=r"missing section \[controller\]"):
        load_params(g)


# ------------------------------------------------------------------ --set and overrides


def test_set_gives_the_same_result_as_the_equivalent_base_file(tmp_path):
    f = _write(tmp_path / "mine.toml",
               'base = "paper"\n[plant]\nD_p = "4 cm^3/revolution"\nK_s = "20 N/mm"\n')
    by_file = load_params(f)
    sets = [parse_set('plant.D_p=4 cm^3/revolution'), parse_set('plant.K_s="20 N/mm"')]
    by_set = load_params(None, overrides=dict(sets))
    assert by_set.as_dict() == by_file.as_dict()
    assert [(e.section, e.name, e.value) for e in by_set.entries] == \
           [(e.section, e.name, e.value) for e in by_file.entries]
    changed = {e.name for e in by_set.entries if e.set_by is Origin.SET}
    assert changed == {"D_p", "K_s"}
    assert all(e.origin == "--set" for e in by_set.entries if e.set_by is Origin.SET)
    # on top of a file, --set wins over the file's own value
    p = load_params(f, overrides={"plant.K_s": 3e4})
    assert p.plant.K_s == 3e4 and p.plant.D_p == by_file.plant.D_p


@pytest.mark.parametrize("text, key, value", [
    ("plant.K_s=20 N/mm", "plant.K_s", "20 N/mm"),
    ('plant.K_s="20 N/mm"', "plant.K_s", "20 N/mm"),
    ("plant.K_s=2e4", "plant.K_s", 2e4),
    ("run.substeps=20", "run.substeps", 20),
    ("plant.K_s=true", "plant.K_s", True),
    ("plant.K_s=[1, 2]", "plant.K_s", "[1, 2]"),
])
def test_parse_set_reads_toml_scalars_else_unit_strings(text, key, value):
    assert parse_set(text) == (key, value)


def test_set_on_the_command_line(capsys):
    assert main(["params", "--set", "plant.D_p=4 cm^3/revolution",
                 "--set", "plant.K_s=20 N/mm"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"plant\.K_s\s+20000\s+N/m\s+-\s+\[--set\]", out)
    assert re.search(r"plant\.D_p\s+6\.3662e-07\s+m\^3/rad\s+-\s+\[--set\]", out)
    assert re.search(r"plant\.m_cyl\s+20\s+kg\s+source: Table 1\s+\[this file\]", out)


@pytest.mark.parametrize("args, pattern", [
    (["--set", "plant.K_ss=20 N/mm"], r"--set: unknown key 'plant\.K_ss'.*did you mean 'K_s'"),
    (["--set", "plant.K_s=20 kg"], r"--set: plant\.K_s expects a stiffness \(N/m\); got '20 kg'"),
    (["--set", "plant.K_s=1,5 N/mm"], r"--set: plant\.K_s .*character ','"),
    (["--set", "plant.D_p=2 cm^3"], r"--set: plant\.D_p .*lacks the angle"),
    (["--set", "run.substeps=2000"],
     r"--set: run\.substeps = 2000 lies outside the plausible range \[1, 200\]"),
    (["--set", "plant.K_s=true"], r"--set: plant\.K_s expects a stiffness.*boolean"),
    (["--set", "K_s=2e4"], r"--set: 'K_s' must be written section\.key"),
    (["--set", "plant.K_s"], r"--set 'plant\.K_s': expected section\.key=value"),
])
def test_bad_set_exits_2_naming_set_and_key(capsys, args, pattern):
    for cmd in (["params"], ["check"], []):
        err = _cli_error(capsys, *cmd, *args)
        assert re.search(pattern, err), (cmd, err)


# ------------------------------------------------------------------ the example file


def test_short_example_equals_the_long_form_bit_for_bit():
    short = load_params(ROOT / "reports" / "my_actuator.toml")
    long = load_params(DATA / "my_actuator_long.toml")
    before = json.loads((DATA / "params_si_before.json").read_text())
    assert short.as_dict() == long.as_dict() == before["my_actuator"]
    assert paper_params().as_dict() == before["paper"]
    # bit-identical, not merely equal within rounding
    for sec, vals in before["my_actuator"].items():
        for k, v in vals.items():
            assert repr(getattr(getattr(short, sec), k)) == repr(v), (sec, k)
    text = (ROOT / "reports" / "my_actuator.toml").read_text()
    # the values: everything before the optional [uncertainty] declarations (issue 15)
    values = text.split("\n[uncertainty]")[0]
    body = [ln for ln in values.splitlines() if ln.strip() and not ln.startswith("#")]
    assert len(body) <= 6 and body[0] == 'base = "paper"'
    assert re.search(r"(?m)^#.*hsea-report --params reports/my_actuator\.toml --out \S+", text)
    assert "--out hsea_report_out" not in text
    own = {e.name for e in short.entries if e.set_by is Origin.FILE}
    assert own == {"D_p", "K_s"}


def test_report_parameter_table_marks_where_each_value_was_set():
    from hsea_analysis.report.sections import section_parameters

    p = load_params(ROOT / "reports" / "my_actuator.toml", overrides={"run.substeps": 20})
    sec = section_parameters(SimpleNamespace(params=p))
    table = next(b for b in sec.blocks if hasattr(b, "header"))
    assert table.header[-1] == "from"
    col = {row[0].text: row[-1].text for row in table.rows}
    assert col["plant.D_p"] == col["plant.K_s"] == "this file"
    assert col["run.substeps"] == "--set"
    assert col["plant.m_cyl"] == f"inherited: {PAPER_PARAMS_PATH}"
    assert sum(v.startswith("inherited") for v in col.values()) == len(col) - 3
    assert f"{len(col) - 3} inherited" in table.caption
    q = p.replace("environment", K_e=2e4)
    table2 = next(b for b in section_parameters(SimpleNamespace(params=q)).blocks
                  if hasattr(b, "header"))
    row = next(r for r in table2.rows if r[0].text == "environment.K_e")
    assert row[1].text == "20000" and row[-1].text == "replace"


def test_symlink_loop_and_folder_as_params_exit_2(tmp_path, capsys):
    loop = tmp_path / "loop.toml"
    loop.symlink_to(tmp_path / "loop.toml")
    err = _cli_error(capsys, "params", "--params", str(loop))
    assert "loop.toml: cannot read parameter file" in err
    err = _cli_error(capsys, "params", "--params", str(tmp_path))
    assert "is a folder, not a parameter file" in err
    base_loop = _write(tmp_path / "uses-loop.toml", 'base = "loop.toml"\n')
    err = _cli_error(capsys, "params", "--params", str(base_loop))
    assert "uses-loop.toml: base 'loop.toml' cannot be resolved" in err
