"""The packed parameter vector of model.layout: one declaration (SLOTS), consistent with its readers."""

from __future__ import annotations

import ast
import dataclasses
import math
import operator
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hsea_analysis.model import layout
from hsea_analysis.params import SECTIONS, load_params, paper_params

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "hsea_analysis"
SETS = {"paper": paper_params(), "my_actuator": load_params(ROOT / "reports" / "my_actuator.toml")}


def test_slots_are_unique_and_the_constants_number_them_in_order():
    names = [n for n, _ in layout.SLOTS]
    assert len(set(names)) == len(names) == layout.NP
    assert len({n.upper() for n in names}) == layout.NP  # constants do not collide
    for i, n in enumerate(names):
        assert getattr(layout, n.upper()) == i == layout.idx(n)
    with pytest.raises(ValueError, match="unknown parameter slot 'nope'"):
        layout.idx("nope")


@pytest.mark.parametrize("pset", sorted(SETS))
def test_pack_puts_each_declared_field_in_its_slot(pset):
    p = SETS[pset]
    P = layout.pack(p)
    assert P.shape == (layout.NP,) and P.dtype == np.float64
    for name, src in layout.SLOTS:
        if src is not None:
            assert P[layout.idx(name)] == float(operator.attrgetter(src)(p)), (name, src)
    # scenario knobs at their defaults
    assert P[layout.T_SWITCH] == math.inf and P[layout.K_E_FINAL] == P[layout.K_E]
    assert P[layout.D1_ON] == 1.0 and P[layout.ADAPT] == 0.0 and P[layout.FORM_P] == 0.0


def test_every_plant_field_is_packed():
    """A plant parameter the compiled plant can read must have a slot (adding one = no line here)."""
    sources = {src for _, src in layout.SLOTS if src is not None}
    plant = {f"plant.{f.name}" for f in dataclasses.fields(paper_params().plant)}
    assert plant <= sources, sorted(plant - sources)


def test_the_derived_slots_are_the_params_fields_they_come_from():
    """Each field slot is named after its Params field by its section's rule; nothing else is one."""
    want = {}
    for section, fmt, renamed, unread in layout.PACKED:
        names = [f.name for f in dataclasses.fields(SECTIONS[section])]
        assert set(unread) <= set(names) and set(renamed) <= set(names), section
        for f in names:
            if f not in unread:
                want[renamed.get(f, fmt.format(f))] = f"{section}.{f}"
    got = {n: src for n, src in layout.SLOTS if src is not None}
    assert got == want
    assert [n for n, src in layout.SLOTS if src is None] == [
        n for n in layout.P_NAMES if n in layout.KNOBS] and set(layout.KNOBS) <= set(layout.P_NAMES)
    for pset, p in SETS.items():  # and pack reads each of them from that field
        P = layout.pack(p)
        for n, src in got.items():
            sec, _, f = src.partition(".")
            assert P[layout.idx(n)] == getattr(getattr(p, sec), f), (pset, n)


def test_the_slot_numbers_are_frozen_and_a_new_field_takes_the_next_one(monkeypatch):
    """numba's disk caches keep slot numbers per module: adding a field must not move a slot."""
    before = layout._slots()
    assert before == layout.SLOTS
    grown = dataclasses.make_dataclass(
        "Plant", [("C_new", float, dataclasses.field(default=0.0, metadata={"kind": "float"}))],
        bases=(SECTIONS["plant"],), frozen=True)
    monkeypatch.setitem(SECTIONS, "plant", grown)
    after = layout._slots()
    assert after[:len(before)] == before and after[len(before):] == (("C_new", "plant.C_new"),)
    # a frozen slot whose field went away (renamed) is an error naming it, not a silent shift
    renamed = dataclasses.make_dataclass("Impedance", [("M_target", float), ("B_t", float),
                                                       ("K_t", float)], frozen=True)
    monkeypatch.setitem(SECTIONS, "impedance", renamed)
    with pytest.raises(RuntimeError, match=r"frozen slots \['M_t'\]"):
        layout._slots()


def test_each_override_and_knob_moves_only_its_own_slots():
    p = paper_params()
    base = layout.pack(p)
    cases = {("K_e", "K_e_final"): dict(K_e=123.0), ("B_e",): dict(B_e=7.0),
             ("D_p",): dict(D_p=3e-6), ("beta_p",): dict(beta_p=2e9), ("beta_c",): dict(beta_c=3e9),
             ("form_p",): dict(form="printed"), ("d1_on",): dict(d1_on=False),
             ("K_e_final",): dict(K_e_final=9.0), ("t_switch",): dict(t_switch=1.0),
             ("F_div",): dict(F_div=2.0), ("drc_variant",): dict(drc_variant="printed"),
             ("drc_robust",): dict(drc_robust="printed"), ("adapt",): dict(adapt=True)}
    for slots, kw in cases.items():
        moved = {layout.P_NAMES[i] for i in np.flatnonzero(layout.pack(p, **kw) != base)}
        assert moved == set(slots), (kw, moved)


def _slot_reads():
    """Slot constants subscripted as ``P[NAME]`` and slot names passed to ``idx("name")``."""
    subs, idx_names = set(), set()
    for path in PKG.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name)
                    and node.value.id == "P" and isinstance(node.slice, ast.Name)
                    and node.slice.id.isupper()):
                subs.add((node.slice.id, path.relative_to(ROOT).as_posix()))
            elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                  and node.func.id == "idx" and node.args
                  and isinstance(node.args[0], ast.Constant)):
                idx_names.add(node.args[0].value)
    return subs, idx_names


def test_every_slot_read_is_declared_and_every_slot_is_read():
    subs, idx_names = _slot_reads()
    constants = {n.upper() for n in layout.P_NAMES}
    unknown = sorted((c, f) for c, f in subs if c not in constants)
    assert not unknown, f"P[...] with a name that is not a slot: {unknown}"
    assert idx_names <= set(layout.P_NAMES), sorted(idx_names - set(layout.P_NAMES))
    read = {c for c, _ in subs} | {n.upper() for n in idx_names}
    assert len(subs) > 50  # the scan sees the compiled plant and laws
    assert constants <= read, f"slots nothing reads: {sorted(constants - read)}"


@pytest.mark.parametrize("kw, pattern", [
    (dict(F_div=math.nan), r"F_div must be > 0; got nan"),
    (dict(B_e=math.nan), r"B_e must be finite and >= 0; got nan"),
    (dict(B_e=-1.0), r"B_e must be finite and >= 0; got -1.0"),
    (dict(K_e_ramp=math.inf), r"K_e_ramp must be finite and >= 0; got inf"),
    (dict(t_switch=math.nan), r"t_switch must be a time"),
])
def test_pack_rejects_nan_knobs(kw, pattern):
    # round 7 (fuzz): a NaN F_div switched the divergence check off without a word
    with pytest.raises(ValueError, match=pattern):
        layout.pack(paper_params(), **kw)


def test_mode_slots_take_only_their_codes():
    """A per-run value of a mode slot in ``simulate_batch(values=)`` must be one of its codes:
    ``adapt = 5`` or ``ref_kind = 99`` ran as some other mode without a word (fuzz notes).
    Every code pack() writes passes; ref_kind's codes are model.reference.REF_KINDS'."""
    from hsea_analysis.model.reference import REF_KINDS
    from hsea_analysis.sim import simulate_batch

    assert layout._CODES["ref_kind"] == tuple(float(i) for i in range(len(REF_KINDS)))
    P = layout.pack(paper_params())
    for name, codes in layout._CODES.items():
        assert P[layout.idx(name)] in codes, name
        layout.check_slot(name, np.array(codes))  # every code is accepted
        with pytest.raises(ValueError, match=rf"{name} is a mode's code, one of .*got 0\.5"):
            layout.check_slot(name, np.array([codes[0], 0.5]))
    with pytest.raises(ValueError, match=r"adapt is a mode's code, one of 0, 1; got 5\.0 \(run 1\)"):
        simulate_batch(paper_params(), "C2", "rigid", values={"adapt": [0.0, 5.0]}, t_final=0.01)


@settings(max_examples=300, deadline=None)
@given(name=st.sampled_from(layout.P_NAMES),
       value=st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                       st.sampled_from([0.0, -0.0, 1.0, -1.0, 2.0, 0.5, math.inf, -math.inf,
                                        math.nan])))
def test_check_slot_scalar_path_agrees_with_the_array_rules(name, value):
    """check_slot's fast path for a float (every pack) accepts exactly what its array rules
    accept for the same value as a one-run array."""
    def accepted(v) -> bool:
        try:
            layout.check_slot(name, v)
        except ValueError:
            return False
        return True

    assert accepted(value) == accepted(np.array([value]))
