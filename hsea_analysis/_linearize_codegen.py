"""Sympy generator of the analytic Jacobians of the closed loops: plant + C1 (DRC), plant + C2 (PID), DRC position loop.

Run ``python -m hsea_analysis._linearize_codegen`` to rewrite :mod:`hsea_analysis.linear._generated`;
``tests/test_linearize.py`` regenerates the text and compares it with the committed file.
Numeric code never imports this module.

The model (continuous control, no disturbance, environment known: ``K_es_hat = K_es``):

* plant (8) with the derived hydraulics and the **plant's** bulk modulus ``beta_p``, driven by
  an independent pump input ``w``;
* impedance filter (26) ``(x_p, v_p)``; for C2 also the PID integrator ``I`` (``I' = x_cyl - x_c``);
* the law ``w_c(X, r)`` with the **controller's** ``beta_c``; ``r = (F_r, F_r', F_r'', F_r''')``.

The loops ``C1pos_<variant>`` are the position loop of Proposition 1: the 5-state plant under the
DRC with the commanded position exogenous, ``r = (x_c, x_c', x_c'', x_c''')``, no impedance filter
(:func:`hsea_analysis.controllers._codegen.drc_expressions` with ``command="exogenous"``), for
all three variants, the printed (11) included.  The robust gain ``ks2`` is an argument.

Generated for each loop: ``J_X = df/dX``, ``J_w = df/dw``, ``J_r = df/dr``, ``L_X = dw_c/dX``,
``L_r = dw_c/dr`` evaluated at a point.  The closed loop is ``A = J_X + J_w L_X``,
``B_k = J_r[:, k] + J_w L_r[k]``; the loop broken at the pump input is ``(J_X, J_w, L_X)``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

from .controllers._codegen import XC_ARGS, drc_expressions
from .model.hydraulics import coefficients_of
from .model.layout import SLOTS
from .params import PositionPID

__all__ = ["LOOPS", "PARAM_ARGS", "loop_model", "generate", "main"]

GENERATED = Path(__file__).parent / "linear" / "_generated.py"

#: sections of the packed vector (``model.layout.SLOTS``) the loops read, and their slots that are
#: not arguments: the stroke limits (no part of the dynamics) and the printed robust gain (the
#: loops take the gain actually applied, ``ks2``)
_LOOP_SECTIONS = ("plant", "environment", "controller", "impedance", "drc")
_NOT_ARGUMENTS = ("x_lim1", "x_lim2", "k3s2")
#: the parameter arguments of every generated function: those slots in P's order, the robust gain
#: ``ks2``, then C2's position PID gains (``params.PositionPID``'s fields)
PARAM_ARGS = (tuple(n for n, src in SLOTS if src is not None and n not in _NOT_ARGUMENTS
                    and src.partition(".")[0] in _LOOP_SECTIONS)
              + ("ks2",) + tuple(f.name for f in dataclasses.fields(PositionPID)))
LOOPS = ("C1_consistent", "C1_backstepping", "C2", "C1pos_consistent", "C1pos_backstepping",
         "C1pos_printed")


def loop_model(loop: str):
    """Sympy ``(X, w, r, f, w_c, symbols)`` of one closed loop (see the module docstring)."""
    if loop not in LOOPS:
        raise ValueError(f"loop must be one of {LOOPS}; got {loop!r}")
    s = {n: sp.Symbol(n, real=True) for n in PARAM_ARGS}
    ctrl, _, variant = loop.partition("_")
    if ctrl in ("C1", "C1pos"):
        command = "impedance" if ctrl == "C1" else "exogenous"
        (z1, z2, x5eq, xdot5eq), d = drc_expressions(variant, command)
        x = [d[f"x{i}"] for i in range(1, 6)]
        xp, vp = d["xp"], d["vp"]
        r = [d[f"Fr{k}"] for k in range(4)] if ctrl == "C1" else [d[k] for k in XC_ARGS]
        # identify the generator's parameter symbols with ours
        sub = {d[n]: s[n] for n in ("m_cyl", "B_cyl", "K_s", "M_t", "B_t", "K_t", "k1", "k2",
                                    "x_e")}
        Kes = s["K_e"] * s["K_s"] / (s["K_e"] + s["K_s"])
        sub[d["Kes"]] = Kes
        z2, x5eq, xdot5eq = (e.subs(sub) for e in (z2, x5eq, xdot5eq))
        alpha, bet, phi = (sp.factor_terms(e) for e in coefficients_of(x[1], s["beta_c"], s))
        z3 = x[4] - x5eq
        wa = -bet * x[3] - phi * x[4] + xdot5eq
        if variant == "backstepping":
            wa = wa - z2 / s["m_cyl"]
        w_c = (wa - s["k3"] * z3 - s["ks2"] * z3) / alpha
        X = x + [xp, vp] if ctrl == "C1" else x
    else:
        x = list(sp.symbols("x1:6", real=True))
        xp, vp, I = sp.symbols("xp vp I", real=True)
        r = list(sp.symbols("Fr0:4", real=True))
        Kes = s["K_e"] * s["K_s"] / (s["K_e"] + s["K_s"])
        xc = s["x_e"] + r[0] / Kes + xp
        xc1 = r[1] / Kes + vp
        e = x[1] - xc
        w_c = s["sign"] * (s["kp"] * e + s["ki"] * I + s["kd"] * (x[3] - xc1))
        X = x + [xp, vp, I]
    w = sp.Symbol("w", real=True)
    alpha_p, beta_p, phi_p = (sp.factor_terms(e) for e in coefficients_of(x[1], s["beta_p"], s))
    Fs = s["K_s"] * (x[1] - x[0])
    E = r[0] - Fs
    f = [x[2], x[3],
         (-s["B_e"] * x[2] - s["K_e"] * (x[0] - s["x_e"]) + Fs) / s["m_load"],
         (-s["B_cyl"] * x[3] - Fs + x[4]) / s["m_cyl"],
         alpha_p * w + beta_p * x[3] + phi_p * x[4]]
    if ctrl != "C1pos":
        f += [vp, (E - s["B_t"] * vp - s["K_t"] * xp) / s["M_t"]]
    if ctrl == "C2":
        f.append(x[1] - (s["x_e"] + r[0] / Kes + xp))
    return X, w, r, f, w_c, s


class _Printer(PythonCodePrinter):
    """Python printer whose integer powers ``b**n`` (``n != -1``) are ``_pow(b, n)``, so that a
    function evaluates on arrays as on floats: numpy's array power does not round as libm's
    ``pow`` (Python's float power), ``_pow`` applies the latter elementwise."""

    def _print_Pow(self, expr, rational=False):
        b, e = expr.as_base_exp()
        if e.is_Integer and e not in (-1, 0, 1):
            return f"_pow({self._print(b)}, {self._print(e)})"
        return super()._print_Pow(expr, rational)


def _function_source(loop: str) -> str:
    X, w, r, f, w_c, s = loop_model(loop)
    fv = sp.Matrix(f)
    JX = fv.jacobian(X)
    Jw = fv.diff(w)
    Jr = fv.jacobian(r)
    LX = sp.Matrix([w_c]).jacobian(X)
    Lr = sp.Matrix([w_c]).jacobian(r)
    n = len(X)
    exprs = list(JX) + list(Jw) + list(Jr) + list(LX) + list(Lr) + [w_c]
    reps, red = sp.cse(exprs, symbols=sp.numbered_symbols("_t"), optimizations="basic")
    pr = _Printer({"standard": "python3"})
    state_args = [str(v) for v in X]
    args = state_args + ["w"] + [str(v) for v in r] + list(PARAM_ARGS)
    lines = [f"def jacobians_{loop}({', '.join(args)}):",
             f'    """(J_X, J_w, J_r, L_X, L_r, w_c) of loop {loop!r}; states {tuple(state_args)}."""']
    for sym, e in reps:
        lines.append(f"    {sym} = {pr.doprint(e)}")
    k = 0

    def take(m):
        nonlocal k
        out = [pr.doprint(e) for e in red[k:k + m]]
        k += m
        return out

    jx = take(n * n)
    jw = take(n)
    jr = take(n * 4)
    lx = take(n)
    lr = take(4)
    wc = take(1)[0]
    lines.append("    J_X = [" + ", ".join("[" + ", ".join(jx[i * n:(i + 1) * n]) + "]"
                                          for i in range(n)) + "]")
    lines.append("    J_w = [" + ", ".join(jw) + "]")
    lines.append("    J_r = [" + ", ".join("[" + ", ".join(jr[i * 4:(i + 1) * 4]) + "]"
                                          for i in range(n)) + "]")
    lines.append("    L_X = [" + ", ".join(lx) + "]")
    lines.append("    L_r = [" + ", ".join(lr) + "]")
    lines.append(f"    w_c = {wc}")
    lines.append("    return J_X, J_w, J_r, L_X, L_r, w_c")
    return "\n".join(lines) + "\n"


def generate() -> str:
    """The text of ``linear/_generated.py`` (deterministic)."""
    head = ('"""GENERATED by hsea_analysis/_linearize_codegen.py -- do not edit.\n\n'
            "Analytic Jacobians of the closed loops (plant + C1 DRC, plant + C2 PID, with the\n"
            "impedance model; C1pos: the DRC position loop, r = x_c^(k)); plain Python.\n"
            "Parameter arguments, after states, w and r (F_r^(k), or x_c^(k) for C1pos):\n"
            f"{', '.join(PARAM_ARGS)}.\n"
            "Every argument is a float or an array of shape (b,) (b points at once, elementwise,\n"
            "rounding as on floats); an entry of the returned lists is a constant or such a value.\n"
            '"""\n\n'
            "import numpy as np\n\n"
            f"__all__ = {['PARAM_ARGS'] + [f'jacobians_{v}' for v in LOOPS]!r}\n\n"
            "#: the parameter arguments of every function, in order\n"
            f"PARAM_ARGS = {PARAM_ARGS!r}\n\n\n"
            "def _pow(x, n):\n"
            '    """``x**n`` by Python\'s float power (libm ``pow``), elementwise on an array: numpy\'s\n'
            '    array power rounds differently (its fast paths and SIMD ``pow``)."""\n'
            "    if isinstance(x, np.ndarray):\n"
            "        return np.array([v ** n for v in x.ravel().tolist()]).reshape(x.shape)\n"
            "    return x ** n\n")
    return head + "\n\n" + "\n\n".join(_function_source(v) for v in LOOPS)


def main() -> None:  # pragma: no cover - exercised through the regeneration test
    GENERATED.write_text(generate(), encoding="utf-8")
    print(f"wrote {GENERATED}")


if __name__ == "__main__":  # pragma: no cover
    main()
