"""Tests of hsea_analysis.symbolic against hand derivations and numeric evaluation."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings, strategies as st

from hsea_analysis import symbolic as sy
from hsea_analysis import symbols as S

pos = st.floats(min_value=1e-2, max_value=1e5, allow_nan=False, allow_infinity=False)


def test_F_s_matches_hand_derivation():
    L = sy.derive_impedance_loop()
    Ze = S.m_load * S.s**2 + S.B_e * S.s + S.K_e
    hand = Ze * S.K_s / (Ze + S.K_s) * S.X_c - S.K_s * S.K_e / (Ze + S.K_s) * S.X_e
    assert sp.simplify(L.F_s - hand) == 0


def test_e_ss_hand_and_zero_under_28():
    L = sy.derive_impedance_loop()
    K_es = S.K_e * S.K_s / (S.K_e + S.K_s)
    hand = S.K_t / (S.K_t + K_es) * (S.F_r - K_es * S.X_r + K_es * S.X_e)
    assert sp.simplify(L.e_ss - hand) == 0
    assert L.e_ss_under_28 == 0


def test_char_poly_coeffs_match_numpy_product():
    rng = np.random.default_rng(3)
    for _ in range(5):
        K_e, B_e, M_t, B_t, K_t, K_s, m = rng.uniform(0.5, 50, 7)
        Zt, Ze = np.array([M_t, B_t, K_t]), np.array([m, B_e, K_e])
        ref = np.polyadd(np.polymul(Zt, Ze), K_s * np.polyadd(Zt, Ze))
        got = sy.ideal_loop_char_poly_coeffs(K_e, B_e, M_t, B_t, K_t, K_s, m)
        np.testing.assert_allclose(got, ref, rtol=1e-12)


def test_routh_numeric_agrees_with_roots():
    # hurwitz_3 changes sign exactly when a root pair crosses the imaginary axis
    rng = np.random.default_rng(4)
    for _ in range(20):
        K_e, B_e, M_t, B_t, K_t, K_s, m = rng.uniform(0.1, 100, 7)
        B_t = -B_t if rng.uniform() < 0.5 else B_t  # negative damping: may be unstable
        c = sy.routh_conditions_numeric(K_e, B_e, M_t, B_t, K_t, K_s, m)
        roots = np.roots(sy.ideal_loop_char_poly_coeffs(K_e, B_e, M_t, B_t, K_t, K_s, m))
        assert all(v > 0 for v in c.values()) == bool(np.all(roots.real < 0))


def test_delta3_certificate():
    square, rem, ok = sy.hurwitz_delta3_certificate()
    assert ok
    d3 = sy.routh_hurwitz_conditions()["hurwitz_3"]
    assert sp.expand(square + rem - d3) == 0


@settings(max_examples=60, deadline=None)
@given(pos, pos, pos, pos, pos, pos, pos)
def test_ideal_loop_stable_for_all_positive_parameters(K_e, B_e, M_t, B_t, K_t, K_s, m):
    c = sy.routh_conditions_numeric(K_e, B_e, M_t, B_t, K_t, K_s, m)
    assert all(v > 0 for v in c.values()), c


def test_routh_numeric_rejects_bad_input():
    with pytest.raises(ValueError, match="K_e"):
        sy.routh_conditions_numeric("x", 1, 1, 1, 1, 1, 1)
