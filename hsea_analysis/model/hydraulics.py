"""The hydraulic coefficients alpha, beta, phi of eq. (2), written once, and the series stiffness K_es (29).

:func:`derived` (chamber continuity) and :func:`printed` (the paper's (3)-(5)) are the one written
form of ``(alpha, beta, phi)``.  They use only ``+ - * /`` on ``x_cyl``, ``beta`` and the slots
``P[...]`` of the packed vector (:mod:`hsea_analysis.model.layout`), so the same text serves

* the compiled code: numba compiles them for ``P`` a float64 array (the control laws, the
  printed plant, ``model.equilibrium.pump_speed``) or a tuple of its values (the fused plant
  rate ``model.plant._f5``, whose constant products ``beta D_p A1`` and so on LLVM hoists out of
  the time loop: the derived form is written in that order for it);
* the sympy model of the linearisation (:mod:`hsea_analysis._linearize_codegen`) and the tests,
  through :func:`coefficients_of`, which runs the same Python text (``derived.py_func``) on any
  values that have ``+ - * /`` (sympy symbols), read by slot name.

A parameter added to the flow equation is a new ``Plant`` field (its slot is derived) read here.
"""

from __future__ import annotations

from numba import njit

from .layout import A1, A2, D_P, FORM_P, L_P, P_NAMES, V_A0, V_B0

__all__ = ["derived", "printed", "hydraulics", "coefficients_of", "series_stiffness"]


@njit(cache=True, inline="always")
def derived(x_cyl, beta, P):
    """``(alpha [N/rad], beta [N/m], phi [1/s])`` of eq. (2) from chamber continuity, at ``x_cyl``
    [m] for bulk modulus ``beta`` (``phi``: the leakage over ``F_1``, exact for ``A1 = A2``).

    ``alpha = beta D_p (A1/V1 + A2/V2)``, ``beta = -beta (A1^2/V1 + A2^2/V2)``,
    ``phi = -beta L_p (1/V1 + 1/V2)`` with ``V1 = V_A0 + A1 x_cyl``, ``V2 = V_B0 - A2 x_cyl``.
    """
    iv1 = 1 / (P[V_A0] + P[A1] * x_cyl)
    iv2 = 1 / (P[V_B0] - P[A2] * x_cyl)
    a = beta * P[D_P] * P[A1] * iv1 + beta * P[D_P] * P[A2] * iv2
    b = -(beta * P[A1] * P[A1] * iv1 + beta * P[A2] * P[A2] * iv2)
    f = -(beta * P[L_P] * (iv1 + iv2))
    return a, b, f


@njit(cache=True, inline="always")
def printed(x_cyl, beta, P):
    """``(alpha, beta, phi)`` of eq. (2) as printed, (3)-(5), at ``x_cyl`` [m] for bulk modulus ``beta``."""
    V1 = P[V_A0] + P[A1] * x_cyl
    V2 = P[V_B0] - P[A2] * x_cyl
    a = (V1 / P[A1] + V2 / P[A2]) * beta * P[D_P]
    b = (P[A1] * P[A1] / V1 + P[A2] * P[A2] / V2) * beta
    f = (1 / V1 + 1 / V2) * P[L_P] * beta
    return a, b, f


@njit(cache=True, inline="always")
def hydraulics(x_cyl, beta, P):
    """:func:`derived` when ``P[form_p] == 0``, :func:`printed` otherwise.

    Same formulas as the test oracle ``tests/oracles/plant_python.py``.
    """
    if P[FORM_P] == 0:
        return derived(x_cyl, beta, P)
    return printed(x_cyl, beta, P)


class _ByName:
    """``P[i]`` -> ``values[P_NAMES[i]]``: the packed vector's slots read from a mapping by name."""

    def __init__(self, values):
        self._values = values

    def __getitem__(self, i):
        return self._values[P_NAMES[i]]


def coefficients_of(x_cyl, beta, values, form="derived"):
    """``(alpha, beta, phi)`` of :func:`derived` or :func:`printed` (``form``), run as Python on
    ``x_cyl``, ``beta`` and ``values`` (slot name -> value; e.g. sympy symbols): the same text
    numba compiles.  A slot the formulas read and ``values`` lacks raises ``KeyError`` naming it."""
    if form not in ("derived", "printed"):
        raise ValueError(f"form must be 'derived' or 'printed'; got {form!r}")
    f = derived if form == "derived" else printed
    return f.py_func(x_cyl, beta, _ByName(values))


@njit(cache=True, inline="always")
def series_stiffness(K_e, K_s):
    """``K_es = K_e K_s / (K_e + K_s)`` [N/m], eq. (29) (the controller passes its estimate ``K_e_hat``)."""
    return K_e * K_s / (K_e + K_s)
