"""Sympy generator of the DRC's virtual controls and their exact time derivatives (eqs. (9)-(13)).

Run ``python -m hsea_analysis.controllers._codegen`` to rewrite
:mod:`hsea_analysis.controllers._drc_generated`; ``tests/test_controllers.py`` regenerates the
text and compares it with the committed file.  Numeric code never imports this module.

What is generated, for each variant of the step-2 virtual control ``x5eq``:

* ``consistent`` -- ``x5eq = B_cyl x4 + K_s (x2 - x1) + m_cyl xdot_4eq - k2 z2`` (the printed (11)
  with its units made consistent; ``k2`` in N s/m), giving ``m_cyl zdot2 = -k2 z2 + z3``;
* ``backstepping`` -- the consistent law minus ``m_cyl z1`` (the standard backstepping term that
  cancels the ``z1 z2`` cross term of ``V3dot``);
* ``printed`` -- (11) exactly as printed, ``x5eqa = m_cyl [B_cyl x4 + K_s (x2 - x1)] + xdot_4eq``.

The command ``x_c = x_r + x_p`` (27) is expanded symbolically:

* ``x_r = x_e + F_r / K_es_hat`` (28) with ``K_es_hat`` **frozen** (piecewise constant within a
  control period: its own derivative, of order ``gain_K phi^2 / K_e_hat ~ 0.1 1/s``, is neglected);
  ``x_r^(k) = F_r^(k) / K_es_hat``;
* ``x_p`` from the impedance filter (26)/(35) ``M_t x_p'' + B_t x_p' + K_t x_p = E`` with state
  ``(x_p, v_p)``, ``E = F_r - K_s (x2 - x1)`` (25) and ``E' = F_r' - K_s (x4 - x3)``.

With ``command="exogenous"`` (:func:`drc_expressions` only; used by the linearisation of the
position loop of Proposition 1, :mod:`hsea_analysis._linearize_codegen`) ``x_c`` and its first
three derivatives are given inputs ``xc0 .. xc3`` instead, with ``xc0' = xc1`` and so on.

``xdot_4eq`` and ``xdot_5eq`` are total time derivatives along the closed-loop flow, computed by the
chain rule with ``x1' = x3``, ``x2' = x4``, ``x4' = (-B_cyl x4 - K_s (x2 - x1) + x5) / m_cyl`` (8),
``x_p' = v_p``, ``v_p' = x_p''`` and ``F_r^(k)' = F_r^(k+1)``.  The generator checks that ``x5eq``
does not depend on ``x3`` or ``x5``, so no unknown quantity (``K_e``, ``d1``, ``beta_e``) enters
``xdot_5eq``: the derivative is exact, not a difference quotient.
"""

from __future__ import annotations

from pathlib import Path

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

__all__ = ["ARGS", "COMMANDS", "VARIANTS", "XC_ARGS", "drc_expressions", "generate", "main"]

VARIANTS = ("consistent", "backstepping", "printed")

ARGS = ("x1", "x2", "x3", "x4", "x5", "xp", "vp", "Fr0", "Fr1", "Fr2", "Fr3", "Kes", "x_e",
        "m_cyl", "B_cyl", "K_s", "M_t", "B_t", "K_t", "k1", "k2")

#: commanded position and its first three derivatives when ``command="exogenous"``
XC_ARGS = ("xc0", "xc1", "xc2", "xc3")

COMMANDS = ("impedance", "exogenous")

GENERATED = Path(__file__).with_name("_drc_generated.py")


def _symbols():
    return {name: sp.Symbol(name, real=True) for name in ARGS + XC_ARGS}


def drc_expressions(variant: str, command: str = "impedance"):
    """Sympy expressions ``(z1, z2, x5eq, xdot5eq)`` of the DRC for ``variant``, and the symbols.

    Parameters
    ----------
    variant : str
        One of :data:`VARIANTS`.
    command : {"impedance", "exogenous"}
        ``x_c = x_r + x_p`` of (27) (the control law the simulator runs), or ``x_c`` and its
        derivatives given as the symbols :data:`XC_ARGS` (the position loop of Proposition 1).

    Raises
    ------
    ValueError
        If ``variant`` is not one of :data:`VARIANTS` or ``command`` not one of :data:`COMMANDS`,
        or if the generated ``x5eq`` would depend on a state whose derivative the controller
        cannot know (``x3`` or ``x5``).
    """
    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {VARIANTS}; got {variant!r}")
    if command not in COMMANDS:
        raise ValueError(f"command must be one of {COMMANDS}; got {command!r}")
    s = _symbols()
    x1, x2, x3, x4, x5 = (s[k] for k in ("x1", "x2", "x3", "x4", "x5"))
    xp, vp = s["xp"], s["vp"]
    Fr = [s[f"Fr{k}"] for k in range(4)]
    Kes, x_e = s["Kes"], s["x_e"]
    m, B, Ks, Mt, Bt, Kt, k1, k2 = (s[k] for k in ("m_cyl", "B_cyl", "K_s", "M_t", "B_t", "K_t",
                                                   "k1", "k2"))
    # impedance filter (26): M_t xp'' + B_t xp' + K_t xp = E, E = F_r - F_s (25)
    E = Fr[0] - Ks * (x2 - x1)
    xp2 = (E - Bt * vp - Kt * xp) / Mt
    # total derivative along the flow; x3 and x5 are measured states, their own
    # derivatives never needed (checked below)
    flow = {x1: x3, x2: x4, x4: (-B * x4 - Ks * (x2 - x1) + x5) / m}
    if command == "impedance":
        x_r = x_e + Fr[0] / Kes                   # (28), K_es_hat frozen
        xc = x_r + xp                             # (27)
        xc1 = Fr[1] / Kes + vp
        top = Fr[3]
        flow.update({xp: vp, vp: xp2, Fr[0]: Fr[1], Fr[1]: Fr[2], Fr[2]: Fr[3]})
    else:
        c = [s[k] for k in XC_ARGS]
        xc, xc1, top = c[0], c[1], c[3]
        flow.update({c[0]: c[1], c[1]: c[2], c[2]: c[3]})

    def D(expr):
        if expr.has(top):
            raise ValueError(f"expression already contains {top} and cannot be differentiated")
        return sum(sp.diff(expr, v) * vdot for v, vdot in flow.items())

    z1 = x2 - xc                                  # (9)
    x4eq = xc1 - k1 * z1
    z2 = x4 - x4eq
    xdot4eq = D(x4eq)
    if variant == "printed":
        x5eq = m * (B * x4 + Ks * (x2 - x1)) + xdot4eq - k2 * z2          # (11) as printed
    else:
        x5eq = B * x4 + Ks * (x2 - x1) + m * xdot4eq - k2 * z2          # (11), units consistent
        if variant == "backstepping":
            x5eq = x5eq - m * z1
    for v in (x3, x5):
        if sp.diff(x5eq, v) != 0:
            raise ValueError(f"x5eq depends on {v}; its derivative would need unknown dynamics")
    xdot5eq = D(x5eq)
    return (z1, z2, x5eq, xdot5eq), s


def _function_source(variant: str) -> str:
    (z1, z2, x5eq, xdot5eq), s = drc_expressions(variant)
    outs = [sp.expand(e) for e in (z1, z2, x5eq, xdot5eq)]
    reps, reduced = sp.cse(outs, symbols=sp.numbered_symbols("_t"), optimizations="basic")
    printer = PythonCodePrinter({"standard": "python3"})
    lines = [f"def drc_terms_{variant}({', '.join(ARGS)}):",
             f'    """z1 [m], z2 [m/s], x5eq [N], xdot5eq [N/s] of the DRC, variant {variant!r}."""']
    for sym, expr in reps:
        lines.append(f"    {sym} = {printer.doprint(expr)}")
    names = ("z1", "z2", "x5eq", "xdot5eq")
    for name, expr in zip(names, reduced):
        lines.append(f"    {name} = {printer.doprint(expr)}")
    lines.append(f"    return {', '.join(names)}")
    return "\n".join(lines) + "\n"


def generate() -> str:
    """The text of ``_drc_generated.py`` (deterministic)."""
    head = ('"""GENERATED by hsea_analysis/controllers/_codegen.py -- do not edit.\n\n'
            "DRC virtual controls of eqs. (9)-(11) and their exact time derivatives, one plain-Python\n"
            "function per variant (numba-compatible: arithmetic only).  Arguments, in order:\n"
            f"{', '.join(ARGS)}.\n"
            '"""\n\n'
            f"__all__ = {[f'drc_terms_{v}' for v in VARIANTS]!r}\n")
    body = "\n\n".join(_function_source(v) for v in VARIANTS)
    return head + "\n\n" + body


def main() -> None:  # pragma: no cover - exercised through the regeneration test
    GENERATED.write_text(generate(), encoding="utf-8")
    print(f"wrote {GENERATED}")


if __name__ == "__main__":  # pragma: no cover
    main()
