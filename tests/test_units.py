"""Tests of the dimension checker on known-good and known-bad expressions."""

from __future__ import annotations

import pytest
import sympy as sp

from hsea_analysis.symbolic import paper_eqs as pe
from hsea_analysis import symbolic as sy
from hsea_analysis.symbolic import symbols as S
from hsea_analysis.symbolic import units as U
from hsea_analysis.params import paper_params


@pytest.fixture(scope="module")
def um():
    return U.unit_map(paper_params())


def test_unit_map_takes_parameter_units(um):
    assert um[S.K_s] == "N/m"
    assert um[S.k2] == "N*s/m"
    assert um[S.L_p] == "m^5/(N*s)"
    assert um[S.Gamma_K] == "m**2*s"


@pytest.mark.parametrize("lhs, rhs", [
    (S.F_1, S.P1 * S.A1 - S.P2 * S.A2),
    (S.m_cyl * S.xddot_cyl, S.F_1 - S.B_cyl * S.xdot_cyl - S.K_s * (S.x_cyl - S.x_load)),
    (S.E, S.F_r - S.F_s),
    (S.x_r, S.x_e + S.F_r / S.K_es),
])
def test_known_good(um, lhs, rhs):
    r = U.check_equation(lhs, rhs, um)
    assert r.ok, r.message
    assert r.failing_term == ""


def test_derived_coefficients_are_consistent(um):
    H = sy.derive_hydraulics()
    assert U.check_equation(S.alpha, H.alpha, um).ok
    assert U.check_equation(S.beta, H.beta, um).ok
    assert U.check_equation(S.varphi, H.varphi_equal_area, um).ok
    assert U.check_equation(S.Fdot_1, H.Fdot1, um).ok


def test_sum_of_length_and_velocity_names_the_term(um):
    r = U.check_equation(S.x_r, S.x_e + S.xdot_load, um)
    assert not r.ok
    assert r.failing_term in ("xdot_load", "x_e")
    assert "m / s" in r.message


def test_printed_alpha_fails_with_volume_over_area(um):
    r = U.check_equation(S.alpha, pe.eq3_alpha, um)
    assert not r.ok
    assert r.lhs_dimension != r.rhs_dimension
    assert "m^3" in r.rhs_dimension


def test_printed_x5eq_names_the_mass_times_force_term(um):
    r = U.check_equation(pe.x_5eq, pe.eq11_x5eqa + pe.eq11_x5eqs1, um)
    assert not r.ok
    assert "m_cyl" in r.failing_term and "B_cyl" in r.failing_term
    assert "kg^2" in r.message


def test_function_argument_must_be_dimensionless(um):
    r = U.check_equation(S.d1, S.d1 * sp.exp(S.t), um)
    assert not r.ok and r.failing_term == "t"
    assert U.check_equation(S.d1, S.d1 * sp.exp(-S.lam * S.t), um).ok


def test_min_of_different_units_fails(um):
    r = U.check_equation(S.lam, sp.Min(S.k1, S.k2, S.k3), um)
    assert not r.ok and r.failing_term == "k_2"
    assert U.check_equation(S.lam, sp.Min(S.k1, S.k2 / S.m_cyl, S.k3), um).ok


def test_zero_side_and_relational(um):
    assert U.check_equation(pe.eq1_cyl, units=um).ok
    assert not U.check_equation(pe.eq14_i, units=um).ok
    with pytest.raises(ValueError, match="relational"):
        U.check_equation(pe.eq1_cyl, S.F_1, um)


def test_unknown_symbol_is_reported(um):
    r = U.check_equation(S.F_1, sp.Symbol("mystery") * S.A1, um)
    assert not r.ok and "no unit known" in r.message


def test_k3s2_relation_of_36(um):
    assert not U.check_equation(S.k3s2, pe.eq36_k3s2, um).ok
    assert U.check_equation(S.k3s2, S.h_d**2 / (4 * S.eps3), um).ok


def test_describe():
    d = U.dimension_of(S.K_s, U.unit_map()).dimensionality
    assert U.describe(d) == "kg / s^2"
