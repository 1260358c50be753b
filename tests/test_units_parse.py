"""The strict unit parser: data-sheet units against hand factors, angles as a dimension,
every malformed or hostile string a quick ParameterError, and a hypothesis property test."""

from __future__ import annotations

import json
import math
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hsea_analysis.params import ParameterError, paper_params, parse_params, to_si

TWO_PI = 2 * math.pi
# seconds of CPU per call: a guard against a parse that hangs or blows up (a huge exponent), in
# CPU time, not wall time, so that a loaded machine (load 7 on 2 cores took 0.64 s of wall) passes
TIME_LIMIT = 1.0

# unit text -> (field unit, SI factor written out by hand, independent of pint)
KNOWN = {
    "N/m": ("N/m", 1.0),
    "N/mm": ("N/m", 1e3),
    "kN/m": ("N/m", 1e3),
    "N/cm": ("N/m", 1e2),
    "Pa": ("Pa", 1.0),
    "bar": ("Pa", 1e5),
    "MPa": ("Pa", 1e6),
    "kPa": ("Pa", 1e3),
    "L/min": ("m^3/s", 1e-3 / 60),
    "l/s": ("m^3/s", 1e-3),
    "cc/rev": ("m^3/rad", 1e-6 / TWO_PI),
    "cm^3/rev": ("m^3/rad", 1e-6 / TWO_PI),
    "cm^3/revolution": ("m^3/rad", 1e-6 / TWO_PI),
    "cm**3/cycle": ("m^3/rad", 1e-6 / TWO_PI),
    "mm^3/rad": ("m^3/rad", 1e-9),
    "m^3/rad": ("m^3/rad", 1.0),
    "Hz": ("rad/s", TWO_PI),
    "kHz": ("rad/s", TWO_PI * 1e3),
    "rpm": ("rad/s", TWO_PI / 60),
    "rev/s": ("rad/s", TWO_PI),
    "cycle/s": ("rad/s", TWO_PI),
    "deg/s": ("rad/s", math.pi / 180),
    "rad/s": ("rad/s", 1.0),
    "mm": ("m", 1e-3),
    "cm": ("m", 1e-2),
    "ms": ("s", 1e-3),
    "min": ("s", 60.0),
    "g": ("kg", 1e-3),
    "kg": ("kg", 1.0),
    "N*s/m": ("N*s/m", 1.0),
    "N s/mm": ("N*s/m", 1e3),
    "kN*s/m": ("N*s/m", 1e3),
    "1/s": ("1/s", 1.0),
    "1/ms": ("1/s", 1e3),
    "m^5/(N*s)": ("m^5/(N*s)", 1.0),
    "mm^2": ("m^2", 1e-6),
    "cm^2": ("m^2", 1e-4),
    "rad/s/mm": ("rad/s/m", 1e3),
    "rad/s^2/m": ("rad/s^2/m", 1.0),
    "rad/kN": ("rad/N", 1e-3),
    "1/(mm^2*s)": ("1/(m^2*s)", 1e6),
    "N^2/s": ("N^2/s", 1.0),
    "": ("", 1.0),
}


@pytest.fixture(scope="module", autouse=True)
def _warm():
    to_si("1 N/m", "N/m", "warm")  # build the registry once, outside the time bound


@pytest.mark.parametrize("unit", sorted(KNOWN))
def test_known_units_against_hand_factors(unit):
    target, factor = KNOWN[unit]
    assert to_si(f"2.5 {unit}", target, "k") == pytest.approx(2.5 * factor, rel=1e-12)


def test_issue_values():
    # 1 Hz for disturbance.omega is 2 pi rad/s; 1 cc/rev for D_p is 1.5915e-7 m^3/rad
    assert to_si("1 Hz", "rad/s", "disturbance.omega") == pytest.approx(6.283185307, rel=1e-9)
    assert to_si("1 cc/rev", "m^3/rad", "plant.D_p") == pytest.approx(1.5915494e-7, rel=1e-7)
    assert to_si("4 cm^3/rev", "m^3/rad", "plant.D_p") == pytest.approx(4e-6 / TWO_PI, rel=1e-12)


ANGLE_ERRORS = [
    ("2 cm^3", "m^3/rad", r"lacks the angle"),          # no 'per revolution'
    ("100 rad/s", "1/s", r"carry an angle"),            # a rate without rad rejects rad
    ("1 Hz", "1/s", r"carry an angle"),                 # Hz is a cycle per second
    ("3 rev", "", r"carry an angle"),                   # a pure number rejects turns
    ("9200 1/s/m", "rad/s/m", r"lacks the angle"),      # PID gain without rad
    ("1 1/s", "rad/s", r"lacks the angle"),             # omega without rad
]


@pytest.mark.parametrize("raw, unit, pattern", ANGLE_ERRORS)
def test_angle_is_a_checked_dimension(raw, unit, pattern):
    with pytest.raises(ParameterError, match=pattern):
        to_si(raw, unit, "k")


def test_every_rad_field_rejects_a_value_without_angle_and_accepts_rev():
    p = paper_params()
    rad_fields = [(e.section, e.name, e.unit) for e in p.entries if "rad" in e.unit]
    assert {f"{s}.{n}" for s, n, _ in rad_fields} >= {
        "plant.D_p", "pid_position.kp", "pid_position.ki", "pid_position.kd",
        "pid_force.kp", "pid_force.ki", "pid_force.kd", "disturbance.omega"}
    for sec, name, unit in rad_fields:
        without = unit.replace("rad", "1")
        with pytest.raises(ParameterError, match=rf"{sec}\.{name} expects .*lacks the angle"):
            to_si(f"1 {without}", unit, f"f.toml: {sec}.{name}")
        turns = unit.replace("rad", "rev")  # one turn is 2 pi rad: per turn is 1/(2 pi) per rad
        expected = 1 / TWO_PI if "/rad" in unit else TWO_PI
        assert to_si(f"1 {turns}", unit, "k") == pytest.approx(expected, rel=1e-12)


BAD = [
    ("1,5 N/mm", r"character ',' is not allowed.*decimal separator"),
    ("N/m", r"must start with a number"),
    ("", r"must start with a number"),
    ("2 N/m junk", r"unknown unit 'junk'"),
    ("(2 N/m", r"must start with a number"),
    ("2 N/(m", r"unbalanced parentheses"),
    ("2 N/m)", r"unbalanced parentheses"),
    ("2 N/(m))(", r"unbalanced parentheses|unexpected"),
    ("1/0 N/m", r"unexpected '/'"),
    ("2 N/m/0", r"unexpected '0'"),
    ("2 N/(m*0)", r"unexpected '0'"),
    ("1e308*10 N/m", r"unexpected '\*'"),
    ("1e999 N/m", r"must be finite"),
    ("2 " + "(" * 50 + "N" + ")" * 50 + "/m", r"nested deeper"),
    ("__import__('os').system('true') N/m", r"must start with a number"),
    ("2 __import__ N/m", r"unknown unit|not allowed"),
    ("9**9**9 N/m", r"unexpected '\*\*'"),
    ("2 N/m^999999", r"power must be a whole number of at most 12"),
    ("2 (m^12)^12", r"power exceeds 12"),
    ("2 N/m; rm -rf", r"character ';' is not allowed"),
    ("2 N/m\x1b[2J", r"not allowed"),
    ("1" * 1_000_000 + " N/m", r"longer than 200 characters"),
    ("2 N/m" + " " * 300, r"longer than 200 characters"),
    ("0x10 N/m", r"unexpected|unknown unit"),
    ("1.5.3 N/m", r"must start with a number"),
    ("2 kilobananas", r"unknown unit 'kilobananas'"),
    ("2 m^", r"ends too early"),
    ("2 m^1.5", r"unexpected|whole number"),
    ("- 2 N/m", r"must start with a number"),
]


@pytest.mark.parametrize("raw, pattern", BAD, ids=[repr(b[0][:20]) for b in BAD])
def test_bad_strings_raise_parameter_error_quickly(raw, pattern):
    t0 = time.process_time()
    with pytest.raises(ParameterError, match=pattern) as info:
        to_si(raw, "N/m", "f.toml: plant.K_s")
    assert time.process_time() - t0 < TIME_LIMIT
    assert str(info.value).startswith("f.toml: plant.K_s")


BASE = 'base = "paper"\n[plant]\nK_s = {}\n'


def test_toml_integers_too_big():
    with pytest.raises(ParameterError, match=r"plant.K_s expects .*too large for a float"):
        parse_params(BASE.format("1" + "0" * 400), "big.toml")
    t0 = time.process_time()
    with pytest.raises(ParameterError, match=r"big.toml: cannot read the file's numbers"):
        parse_params(BASE.format("1" * 5000), "big.toml")
    assert time.process_time() - t0 < TIME_LIMIT


# ------------------------------------------------------------------ property tests

_numbers = st.floats(min_value=1e-30, max_value=1e30, allow_nan=False, allow_infinity=False)
_signs = st.sampled_from(["", "-", "+"])
_formats = st.sampled_from(["{!r}", "{:e}", "{:.3f}", "{:g}"])


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(x=_numbers, sign=_signs, fmt=_formats, unit=st.sampled_from(sorted(KNOWN)),
       space=st.sampled_from([" ", "  ", "\t"]))
def test_property_number_and_unit_give_the_hand_si_value(x, sign, fmt, unit, space):
    target, factor = KNOWN[unit]
    number = sign + fmt.format(x)
    expected = float(number) * factor
    t0 = time.process_time()
    try:
        got = to_si(f"{number}{space}{unit}", target, "k")
    except ParameterError as exc:
        # only the finite check may refuse a well-formed value (an overflow of the product)
        assert "must be finite" in str(exc) and not math.isfinite(expected)
    else:
        assert got == pytest.approx(expected, rel=1e-12, abs=0.0)
    assert time.process_time() - t0 < TIME_LIMIT


_PIECES = (list("0123456789.,eE+-*/^() _NmsrdaHzcvbkgPl\x1b\r\n;'\"")
           + ["**", "rev", "rad", "cm", "Hz", "__import__", "9**9**9", "1e308", "inf", "nan"])
_hostile = st.lists(st.sampled_from(_PIECES), max_size=40).map("".join)


@settings(max_examples=600, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=st.one_of(_hostile, st.text(max_size=300)),
       unit=st.sampled_from(["N/m", "m^3/rad", "rad/s", "", "1/s", "m^5/(N*s)"]))
def test_property_any_text_is_a_finite_value_or_parameter_error(text, unit):
    t0 = time.process_time()
    try:
        value = to_si(text, unit, "k")
    except ParameterError:
        pass
    else:
        assert isinstance(value, float) and math.isfinite(value)
    assert time.process_time() - t0 < TIME_LIMIT


def _toml_scalar(kind_value) -> str:
    kind, v = kind_value
    if kind == "digits":
        return v
    if kind == "float":
        return {math.inf: "inf", -math.inf: "-inf"}.get(v, "nan" if math.isnan(v) else repr(v))
    if kind == "bool":
        return "true" if v else "false"
    return json.dumps(v)


_toml_values = st.one_of(
    st.tuples(st.just("digits"), st.from_regex(r"\A-?[1-9][0-9]{0,5000}\Z", fullmatch=True)),
    st.tuples(st.just("float"), st.floats()),
    st.tuples(st.just("bool"), st.booleans()),
    st.tuples(st.just("str"), st.one_of(_hostile, st.text(max_size=250))),
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(value=_toml_values)
def test_property_toml_values_load_or_raise_parameter_error(value):
    text = BASE.format(_toml_scalar(value))
    t0 = time.process_time()
    try:
        p = parse_params(text, "prop.toml")
    except ParameterError as exc:
        assert "prop.toml" in str(exc)
    else:
        # accepted only inside the plausible range, and equal to the independent reading
        kind, v = value
        assert 1e-1 <= p.plant.K_s <= 1e10
        if kind in ("digits", "float"):
            assert p.plant.K_s == float(v)
    assert time.process_time() - t0 < TIME_LIMIT
