"""Dimension checker for sympy expressions, with the units of the parameter model.

:func:`check_equation` walks both sides of an equation term by term (pint does the
dimension algebra) and reports whether they share one dimension; when they do not, it
names the failing term and the dimensions it found.  :func:`unit_map` gives the unit of
every symbol: the parameter fields' units (from :mod:`hsea_analysis.params`) plus the
states and derived quantities, each with the equation that fixes it.

Radians are dimensionless (pint's convention), so ``D_p`` in m^3/rad times ``w_p`` in
rad/s is a flow in m^3/s.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import lru_cache

import sympy as sp

from .. import params as P
from . import symbols as S

__all__ = ["DimensionError", "DimensionCheck", "unit_map", "dimension_of", "check_equation",
           "describe"]


class DimensionError(ValueError):
    """An expression adds or compares quantities of different dimension.

    Attributes
    ----------
    term : sympy.Expr
        The term whose dimension disagrees.
    expected, found : str
        Dimensions (pint notation) of the other terms and of the failing term.
    context : sympy.Expr
        The sum or function in which the disagreement sits.
    """

    def __init__(self, message: str, term=None, expected: str = "", found: str = "",
                 context=None):
        super().__init__(message)
        self.term, self.expected, self.found, self.context = term, expected, found, context


@dataclass(frozen=True)
class DimensionCheck:
    """Outcome of :func:`check_equation`.

    ``ok`` is True when every sum is homogeneous and both sides agree; otherwise
    ``failing_term`` names the term (LaTeX-free text) and ``message`` says what was
    expected and found.
    """

    ok: bool
    lhs_dimension: str
    rhs_dimension: str
    failing_term: str
    message: str


@lru_cache(maxsize=1)
def _ureg():
    return P._ureg()


def _q(unit: str):
    ureg = _ureg()
    return ureg.Quantity(1.0, unit) if unit else ureg.Quantity(1.0)


# symbol -> (section, field) of the parameter model
_PARAM_FIELDS = {
    S.m_cyl: ("plant", "m_cyl"), S.m_load: ("plant", "m_load"), S.B_cyl: ("plant", "B_cyl"),
    S.A1: ("plant", "A1"), S.A2: ("plant", "A2"), S.V_A0: ("plant", "V_A0"),
    S.V_B0: ("plant", "V_B0"), S.L_p: ("plant", "L_p"), S.D_p: ("plant", "D_p"),
    S.x_lim1: ("plant", "x_lim1"), S.x_lim2: ("plant", "x_lim2"),
    S.beta_e: ("plant", "beta_e"), S.K_s: ("plant", "K_s"),
    S.K_e: ("environment", "K_e"), S.B_e: ("environment", "B_e"), S.x_e: ("environment", "x_e"),
    S.M_t: ("impedance", "M_t"), S.B_t: ("impedance", "B_t"), S.K_t: ("impedance", "K_t"),
    S.k1: ("drc", "k1"), S.k2: ("drc", "k2"), S.k3: ("drc", "k3"), S.k3s2: ("drc", "k3s2"),
    S.eps3: ("drc", "eps3"),
}

# states and derived quantities: unit and the relation that fixes it
_DERIVED_UNITS: dict[str, tuple[str, str]] = {
    "t": ("s", "time"), "s": ("1/s", "Laplace variable"),
    "x_load": ("m", "(1)"), "x_cyl": ("m", "(1)"), "xdot_load": ("m/s", "(1)"),
    "xdot_cyl": ("m/s", "(1)"), "xddot_load": ("m/s^2", "(1)"), "xddot_cyl": ("m/s^2", "(1)"),
    "x_1": ("m", "(8)"), "x_2": ("m", "(8)"), "x_3": ("m/s", "(8)"), "x_4": ("m/s", "(8)"),
    "x_5": ("N", "(8)"), "F_1": ("N", "(1)"), "Fdot_1": ("N/s", "(2)"),
    "P_1": ("Pa", "(2)"), "P_2": ("Pa", "(2)"), "Pdot_1": ("Pa/s", "continuity"),
    "Pdot_2": ("Pa/s", "continuity"), "V_1": ("m^3", "after (5)"), "V_2": ("m^3", "after (5)"),
    "w_p": ("rad/s", "after (2)"), "d_1": ("N/s", "(8): enters xdot_5"),
    "gamma": ("N/s", "(2): added to Fdot_1"),
    "alpha": ("N/rad", "(2): alpha w_p is a force rate"),
    "beta": ("N/m", "(2): beta xdot_cyl is a force rate"),
    "varphi": ("1/s", "(2): varphi F_1 is a force rate"),
    "x_c": ("m", "(9)"), "xdot_c": ("m/s", "(9)"), "xddot_c": ("m/s^2", "(9)"),
    "xdddot_c": ("m/s^3", "(9)"), "xddddot_c": ("m/s^4", "(9)"),
    "z_1": ("m", "(9)"), "z_2": ("m/s", "(9)"), "z_3": ("N", "z3 = x5 - x5eq"),
    "x_4eq": ("m/s", "(9)"), "xdot_4eq": ("m/s^2", "(10)"), "x_5eq": ("N", "z3 = x5 - x5eq"),
    "xdot_5eq": ("N/s", "(12)"), "x_v": ("m/s", "(12) if it stands for x4"),
    "w_a": ("N/s", "(13): w_p = (w_a + ...)/alpha"), "w_s1": ("N/s", "(13)"),
    "w_s2": ("N/s", "(13)"),
    "lambda": ("1/s", "(17): exp(-2 lambda t)"), "h": ("N/s", "bound on |d1|"),
    "V_3": ("N^2", "(15) read with the z3^2 term"), "V_3(0)": ("N^2", "(17)"),
    "Khat_e": ("N/m", "(19)"), "Bhat_e": ("N*s/m", "(19)"), "F_e": ("N", "(19)"),
    "Fhat_e": ("N", "(19)"), "Fdot_e": ("N/s", "(38)"), "Fdot_r": ("N/s", "(38)"),
    "F_r": ("N", "(25)"), "F_s": ("N", "(25)"), "E": ("N", "(25)"), "x_r": ("m", "(18)"),
    "xdot_r": ("m/s", "(37)"), "x_p": ("m", "(26)"), "x_m": ("m", "(30) if it is x_cyl"),
    "K_es": ("N/m", "(29)"), "k_e": ("N/m", "(31) if it is K_e"),
    "B_load": ("N*s/m", "(8) if it is B_e"),
    "X_c": ("m*s", "Laplace transform of a length"), "X_r": ("m*s", "Laplace transform"),
    "X_e": ("m*s", "Laplace transform"), "X_p": ("m*s", "Laplace transform"),
    "X_l": ("m*s", "Laplace transform"), "Z_e": ("N/m", "(31)"), "Z_t": ("N/m", "(26)"),
    "e_ss": ("N", "(34)"), "u": ("rad/s", "(37): the PID output is w_p"),
}


def unit_map(params: P.Params | None = None) -> dict[sp.Symbol, str]:
    """Unit string of every symbol: parameter fields plus states and derived quantities.

    Parameters
    ----------
    params : Params, optional
        Only its field metadata is used (units do not depend on values); default: the
        paper's set.

    Returns
    -------
    dict
        ``{sympy.Symbol: pint unit string}``; the adaptation gains map to
        ``Gamma_K``, ``Gamma_B`` with the inverse units of ``adaptation.gain_K/gain_B``
        (section 4.3's matrix read as Gamma^-1).
    """
    params = P.paper_params() if params is None else params
    out: dict[sp.Symbol, str] = {}
    for sym, (sec, name) in _PARAM_FIELDS.items():
        f = next(f for f in dataclasses.fields(getattr(params, sec)) if f.name == name)
        out[sym] = f.metadata["unit"]
    for sym, fname in ((S.Gamma_K, "gain_K"), (S.Gamma_B, "gain_B")):
        f = next(f for f in dataclasses.fields(params.adaptation) if f.name == fname)
        inv = (1 / _ureg().parse_units(f.metadata["unit"])).units
        out[sym] = f"{inv:~}".replace(" ", "")
    for name, (unit, _why) in _DERIVED_UNITS.items():
        real = sp.Symbol(name, real=True)
        for sym in (real, sp.Symbol(name), sp.Symbol(name, positive=True),
                    sp.Symbol(name, nonnegative=True)):
            out.setdefault(sym, unit)
    out[S.t] = "s"
    out[S.s] = "1/s"
    return out


def describe(dim) -> str:
    """Readable SI form of a pint dimensionality, e.g. ``kg m / s^2 ([mass] [length] / [time]^2)``."""
    text = str(dim)
    if text in ("dimensionless", ""):
        return "dimensionless"
    base = {"[mass]": "kg", "[length]": "m", "[time]": "s", "[current]": "A",
            "[temperature]": "K", "[substance]": "mol"}
    num, den = [], []
    order = list(base)
    for k, e in sorted(dict(dim).items(), key=lambda kv: (order.index(kv[0]) if kv[0] in order
                                                          else len(order), kv[0])):
        name = base.get(k, k)
        p = f"{name}^{abs(e):g}" if abs(e) != 1 else name
        (num if e > 0 else den).append(p)
    si = " ".join(num) or "1"
    if den:
        si += " / " + (den[0] if len(den) == 1 else "(" + " ".join(den) + ")")
    return si


def _lookup(expr, units):
    if expr in units:
        return _q(units[expr])
    name = getattr(expr, "name", None)
    if name is not None:
        for k, v in units.items():
            if getattr(k, "name", None) == name:
                return _q(v)
    raise DimensionError(f"no unit known for symbol {expr}", term=expr)


def dimension_of(expr, units: dict, prefer=None):
    """pint quantity (magnitude 1) carrying the dimension of ``expr``.

    ``prefer`` (a pint dimensionality, optional) breaks ties in an inhomogeneous top-level
    sum: the terms with that dimension are taken as the expected ones (the other side of an
    equation), so the error names a term that disagrees with it.

    Raises
    ------
    DimensionError
        If a sum is inhomogeneous, a function argument (exp, sin, ...) is not
        dimensionless, or a symbol has no unit; the error names the failing term.
    """
    expr = sp.sympify(expr)
    if expr.is_Number or expr in (sp.pi, sp.E):
        return _q("")
    if expr.is_Symbol:
        return _lookup(expr, units)
    if isinstance(expr, sp.core.function.AppliedUndef):
        if expr in units:
            return _q(units[expr])
        fname = sp.Symbol(expr.func.__name__)
        return _lookup(fname, units)
    if expr.is_Add or isinstance(expr, (sp.Min, sp.Max)):
        terms = list(expr.args)
        dims = [dimension_of(a, units) for a in terms]
        groups: dict = {}
        for a, d in zip(terms, dims):
            groups.setdefault(d.dimensionality, []).append(a)
        if len(groups) > 1:
            # the majority dimension is "expected"; the first term of another group fails
            ordered = sorted(groups.items(), key=lambda kv: (kv[0] != prefer, -len(kv[1]),
                                                             str(kv[1][0])))
            exp_dim, _ = ordered[0]
            bad_dim, bad_terms = ordered[1]
            raise DimensionError(
                f"term {bad_terms[0]} has dimension {describe(bad_dim)} but the other terms of "
                f"{expr} have {describe(exp_dim)}",
                term=bad_terms[0], expected=describe(exp_dim), found=describe(bad_dim),
                context=expr)
        return dims[0]
    if expr.is_Mul:
        q = _q("")
        for a in expr.args:
            q = q * dimension_of(a, units)
        return q
    if expr.is_Pow:
        base, ex = expr.args
        if ex.is_Number:
            return dimension_of(base, units) ** float(ex)
        for part in (base, ex):
            d = dimension_of(part, units)
            if not d.dimensionless:
                raise DimensionError(
                    f"{part} in the power {expr} must be dimensionless; it has "
                    f"{describe(d.dimensionality)}", term=part, expected="dimensionless",
                    found=describe(d.dimensionality), context=expr)
        return _q("")
    if isinstance(expr, sp.Function):  # exp, sin, log, ...
        for a in expr.args:
            d = dimension_of(a, units)
            if not d.dimensionless:
                raise DimensionError(
                    f"the argument {a} of {expr.func.__name__} must be dimensionless; it has "
                    f"{describe(d.dimensionality)}", term=a, expected="dimensionless",
                    found=describe(d.dimensionality), context=expr)
        return _q("")
    raise DimensionError(f"cannot determine the dimension of {expr} ({type(expr).__name__})",
                         term=expr)


def check_equation(lhs, rhs=None, units: dict | None = None) -> DimensionCheck:
    """Check that both sides of ``lhs = rhs`` (or a relational) share one dimension.

    Parameters
    ----------
    lhs : sympy.Expr or sympy.Relational
        Left side, or a whole ``Eq``/``Le``/``Lt`` (then ``rhs`` must be None).
    rhs : sympy.Expr, optional
        Right side.  A bare number 0 is compatible with any dimension.
    units : dict, optional
        Symbol -> unit string; default :func:`unit_map` of the paper's parameters.

    Returns
    -------
    DimensionCheck

    Examples
    --------
    >>> from hsea_analysis.symbolic import symbols as S
    >>> check_equation(S.F_1, S.P1 * S.A1 - S.P2 * S.A2).ok
    True
    >>> r = check_equation(S.F_1, S.P1 * S.A1 - S.P2)
    >>> r.ok, r.failing_term
    (False, '-P_2')
    """
    units = unit_map() if units is None else units
    if isinstance(lhs, sp.core.relational.Relational):
        if rhs is not None:
            raise ValueError("check_equation: pass a relational or two sides, not both")
        lhs, rhs = lhs.lhs, lhs.rhs
    if rhs is None:
        raise ValueError("check_equation: rhs is missing")
    sides, errors = [None, None], [None, None]
    for i, side in enumerate((lhs, rhs)):
        try:
            sides[i] = dimension_of(side, units)
        except DimensionError as exc:
            errors[i] = exc
    for i in (0, 1):  # re-run a failing side preferring the other side's dimension
        if errors[i] is not None and sides[1 - i] is not None:
            try:
                dimension_of((lhs, rhs)[i], units, prefer=sides[1 - i].dimensionality)
            except DimensionError as exc:
                errors[i] = exc
    if any(errors):
        exc = next(e for e in errors if e is not None)
        dims = ["inhomogeneous" if e is not None else describe(d.dimensionality)
                for d, e in zip(sides, errors)]
        return DimensionCheck(False, dims[0], dims[1], str(exc.term), str(exc))
    dl, dr = sides
    zero = [sp.sympify(x) == 0 for x in (lhs, rhs)]
    if any(zero) or dl.dimensionality == dr.dimensionality:
        d = describe((dr if zero[0] else dl).dimensionality)
        return DimensionCheck(True, d, d, "", "both sides have dimension " + d)
    return DimensionCheck(
        False, describe(dl.dimensionality), describe(dr.dimensionality), str(rhs),
        f"left side {lhs} has {describe(dl.dimensionality)}, right side {rhs} has "
        f"{describe(dr.dimensionality)}")
