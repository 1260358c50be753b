"""Derived formulas of the frequency checks are sympy.latex of the computed expressions:
equal to an independent closed form, and a changed derivation changes the printed formula."""

from __future__ import annotations

import sympy as sp

from hsea_analysis import symbolic as sy
from hsea_analysis.frequency import derived as D
from hsea_analysis.symbolic import symbols as S


def test_dc_error_is_the_closed_form_and_zero_with_29():
    e0, true = D.dc_error()
    Kt, Ke, Ks, Kes = S.K_t, S.K_e, S.K_s, S.K_es
    chi0 = Ke * Ks + Ke * Kt + Ks * Kt          # Z_t Z_e + K_s (Z_t + Z_e) at s = 0
    closed = Kt * (Kes * Ks + Ke * (Kes - Ks)) / (Kes * chi0)
    assert sp.simplify(e0 - closed) == 0 and true == 0
    assert D.dc_error_latex() == r"\frac{E}{F_r}(0) = " + sp.latex(e0) + " = 0"


def test_port_impedance_real_part_by_hand():
    Z, re = D.port_impedance()
    w = sp.Symbol("omega", positive=True)
    Zt = S.M_t * (sp.I * w) ** 2 + S.B_t * sp.I * w + S.K_t
    hand = S.B_t * S.K_s ** 2 * w ** -2 / sp.Abs((S.K_s + Zt) / (sp.I * w)) ** 2
    assert sp.simplify(re - hand) == 0
    assert D.port_impedance_latex().endswith(sp.latex(re))


def test_changed_derivation_changes_the_printed_formula(monkeypatch):
    """The printed formula follows the derivation: scale the derived E(s) and Z_e."""
    real = sy.derive_impedance_loop()
    before = (D.dc_error_latex(), D.loop_gain_latex())

    class Changed:
        E = 2 * real.E
        Z_t, Z_e = real.Z_t, real.Z_e + S.s ** 3

    monkeypatch.setattr(sy, "derive_impedance_loop", lambda: Changed)
    e0, _ = D.dc_error()
    assert D.dc_error_latex() != before[0] and sp.latex(e0) in D.dc_error_latex()
    assert D.loop_gain_latex() == "L(s) = " + sp.latex(S.K_s * Changed.Z_e /
                                                        (Changed.Z_t * (Changed.Z_e + S.K_s)))
    assert D.loop_gain_latex() != before[1]


def test_checks_print_the_derived_formulas(report):
    import json

    checks = {c["id"]: c for c in json.loads((report / "summary.json").read_text())["checks"]}
    assert checks["freq-eq33-dc-error"]["derived"] == D.dc_error_latex()
    assert checks["freq-robust-stiffness-margins"]["derived"] == D.loop_gain_latex()
    assert checks["freq-thm1-ideal-stability"]["derived"] == D.char_poly_latex()
    assert checks["freq-port-passivity-ideal"]["derived"] == D.port_impedance_latex()
