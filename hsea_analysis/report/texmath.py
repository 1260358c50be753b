"""A small LaTeX -> Typst-math converter for the subset the ledger uses (sympy's ``latex()``).

It covers fractions, roots, sub/superscripts, accents (dot, ddot, dddot, hat, tilde, bar),
Greek letters, the usual operators and relations, ``\\left``/``\\right``, ``\\text``,
``\\mathrm``, ``\\operatorname``, and the matrix, cases and aligned environments.  Anything
else raises :class:`UnsupportedLatex`; the caller then falls back to mathtext or to the
source in monospace.  Every conversion is also test-compiled by the caller, so a formula
the converter gets wrong can never break the PDF.
"""

from __future__ import annotations

import re

__all__ = ["UnsupportedLatex", "inline_spans", "latex_to_typst", "prose", "split_latex"]


class UnsupportedLatex(ValueError):
    """The formula uses LaTeX outside the converter's subset."""


_GREEK = {n: n for n in (
    "alpha beta gamma delta zeta eta theta iota kappa lambda mu nu xi pi rho sigma tau "
    "upsilon chi psi omega Gamma Delta Theta Lambda Xi Pi Sigma Upsilon Phi Psi Omega").split()}
_GREEK.update({"epsilon": "epsilon.alt", "varepsilon": "epsilon", "phi": "phi.alt",
               "varphi": "phi", "vartheta": "theta.alt", "varrho": "rho.alt",
               "varsigma": "sigma.alt", "varpi": "pi.alt", "omicron": "omicron"})

_SYMBOLS = {
    "leq": "<=", "le": "<=", "geq": ">=", "ge": ">=", "neq": "!=", "ne": "!=",
    "approx": "approx", "equiv": "equiv", "sim": "tilde.op", "simeq": "tilde.eq",
    "propto": "prop", "to": "->", "rightarrow": "->", "Rightarrow": "=>",
    "leftarrow": "<-", "Leftarrow": "arrow.l.double", "leftrightarrow": "<->",
    "Leftrightarrow": "<=>", "implies": "=>", "iff": "<=>", "mapsto": "|->",
    "infty": "infinity", "pm": "plus.minus", "mp": "minus.plus", "cdot": "dot.op",
    "times": "times", "div": "div", "ll": "<<", "gg": ">>", "partial": "partial",
    "nabla": "nabla", "ldots": "dots.h", "dots": "dots.h", "cdots": "dots.c",
    "vdots": "dots.v", "ddots": "dots.down", "quad": "quad", "qquad": "wide",
    "in": "in", "notin": "in.not", "subset": "subset", "subseteq": "subset.eq",
    "supset": "supset", "cup": "union", "cap": "inter", "emptyset": "emptyset",
    "forall": "forall", "exists": "exists", "neg": "not", "lnot": "not", "land": "and",
    "wedge": "and", "lor": "or", "vee": "or", "succ": "succ", "prec": "prec",
    "succeq": "succ.eq", "preceq": "prec.eq", "succcurlyeq": "succ.curly.eq",
    "preccurlyeq": "prec.curly.eq", "mid": "|", "vert": "|", "lvert": "|", "rvert": "|",
    "Vert": "‖", "lVert": "‖", "rVert": "‖", "|": "‖", "langle": "angle.l",
    "rangle": "angle.r", "circ": "circle.small", "ast": "ast", "star": "star",
    "setminus": "without", "int": "integral", "oint": "integral.cont", "sum": "sum",
    "prod": "product", "prime": "'", "ell": "ell", "hbar": "planck.reduce",
    "Re": "Re", "Im": "Im", "top": "top", "perp": "perp", "parallel": "parallel",
    "lfloor": "floor.l", "rfloor": "floor.r", "lceil": "ceil.l", "rceil": "ceil.r",
    "{": "\\{", "}": "\\}", "%": "%", "#": "\\#", "$": "\\$", "&": "\\&", "_": "\\_",
    "dagger": "dagger", "checkmark": "checkmark", "square": "square", "blacksquare": "square.filled",
    "triangleq": "eq.delta", "coloneqq": ":=", "lesssim": "lt.tilde", "gtrsim": "gt.tilde",
}
_FUNCS = {n: n for n in ("sin cos tan cot sec csc exp log ln lg max min sup inf det lim "
                         "arcsin arccos arctan sinh cosh tanh coth arg deg dim gcd ker "
                         "liminf limsup Pr").split()}
_SPACES = {",": "thin", ";": "med", ":": "med", ">": "med", "!": "", " ": "space",
           "enspace": "space.en", "thinspace": "thin"}
_ACCENTS = {"dot": "dot", "ddot": "dot.double", "dddot": "dot.triple", "hat": "hat",
            "widehat": "hat", "tilde": "tilde", "widetilde": "tilde", "bar": "overline",
            "overline": "overline", "vec": "arrow", "check": "caron", "breve": "breve",
            "underline": "underline", "acute": "acute", "grave": "grave"}
_STYLES = {"mathbf": "bold", "boldsymbol": "bold", "bm": "bold", "mathcal": "cal",
           "mathbb": "bb", "mathfrak": "frak", "mathsf": "sans", "mathtt": "mono",
           "mathit": "italic"}
_TEXT = {"text", "mathrm", "textrm", "textit", "textbf", "mbox", "operatorname", "rm"}
_IGNORE = {"displaystyle", "textstyle", "limits", "nolimits", "left.", "right."}
_ENV_DELIM = {"matrix": "#none", "smallmatrix": "#none", "array": "#none",
              "pmatrix": '"("', "bmatrix": '"["', "Bmatrix": '"{"', "vmatrix": '"|"',
              "Vmatrix": '"‖"'}
_ALIGNED = {"aligned", "align", "align*", "split", "gathered", "eqnarray", "alignedat"}
_DELIMS = {"(": "(", ")": ")", "[": "[", "]": "]", "\\{": "{", "\\}": "}", "|": "|",
           "\\|": "‖", "\\lvert": "|", "\\rvert": "|", "\\vert": "|", "\\Vert": "‖",
           "\\langle": "angle.l", "\\rangle": "angle.r", ".": "", "\\lfloor": "floor.l",
           "\\rfloor": "floor.r", "\\lceil": "ceil.l", "\\rceil": "ceil.r", "/": "\\/"}

_WORD = re.compile(r"(?=(?:[0-9 ]*[a-zA-Z]){2})[a-zA-Z0-9]( [a-zA-Z0-9])+")
_TOKEN = re.compile(r"\\[a-zA-Z]+\*?|\\.|[a-zA-Z]+|[0-9]+(?:\.[0-9]+)?|\s+|.", re.S)


def _tokens(latex: str) -> list[str]:
    return [t for t in _TOKEN.findall(latex)]


def _string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


class _Parser:
    def __init__(self, latex: str):
        self.toks = _tokens(latex)
        self.i = 0

    def peek(self) -> str | None:
        while self.i < len(self.toks) and self.toks[self.i].isspace():
            self.i += 1
        return self.toks[self.i] if self.i < len(self.toks) else None

    def next(self) -> str:
        t = self.peek()
        if t is None:
            raise UnsupportedLatex("unexpected end of formula")
        self.i += 1
        return t

    def raw_group(self) -> str:
        """The verbatim text of a {...} group (for \\text and friends)."""
        if self.peek() != "{":
            return self.next()
        self.next()
        depth, out = 1, []
        while self.i < len(self.toks):
            t = self.toks[self.i]
            self.i += 1
            if t == "{":
                depth += 1
            elif t == "}":
                depth -= 1
                if depth == 0:
                    return "".join(out)
            out.append(t[1:] if t in ("\\{", "\\}", "\\_", "\\%", "\\&", "\\#", "\\$") else t)
        raise UnsupportedLatex("unbalanced braces in text")

    def argument(self) -> str:
        """One argument: a {...} group or a single token (one letter or digit), converted."""
        t = self.peek()
        if t == "{":
            self.next()
            body = self.sequence(stop={"}"})
            if self.next() != "}":
                raise UnsupportedLatex("unbalanced braces")
            return body
        if t is not None and len(t) > 1 and (t[0].isalpha() or t[0].isdigit()):
            self.toks[self.i] = t[1:]  # LaTeX: x_12 is x_1 2, K_sx is K_s x
            return t[0]
        return self.atom()

    def sequence(self, stop: set[str]) -> str:
        out: list[str] = []
        while True:
            t = self.peek()
            if t is None or t in stop:
                return " ".join(x for x in out if x)
            if t in ("^", "_"):
                self.next()
                arg = self.argument()
                if _WORD.fullmatch(arg):  # a word as a sub/superscript: upright, x_("cyl")
                    arg = _string(arg.replace(" ", ""))
                base = out.pop() if out else '""'
                out.append(f"{base}{t}({arg})")
                continue
            if t == "'":
                self.next()
                base = out.pop() if out else '""'
                out.append(f"{base}'")
                continue
            out.append(self.atom())

    def atom(self) -> str:
        t = self.next()
        if t == "{":  # a bare group only groups: typst would display parentheses
            body = self.sequence(stop={"}"})
            if self.next() != "}":
                raise UnsupportedLatex("unbalanced braces")
            return body if body else '""'
        if t == "}":
            raise UnsupportedLatex("unbalanced braces")
        if t[0].isalpha():
            return " ".join(t)  # LaTeX: each letter is its own italic variable
        if t[0].isdigit():
            return t
        if t.startswith("\\"):
            return self.command(t)
        return {"<": "lt", ">": "gt", "/": "\\/", ",": "\\,", ";": "\\;", "~": "space",
                "#": "\\#", "$": "\\$", '"': '\\"', "@": "\\@", "&": "&", "*": "*",
                "`": "\\`", "\\": "\\\\"}.get(t, t)

    def command(self, t: str) -> str:
        name = t[1:]
        if name in _GREEK:
            return _GREEK[name]
        if name in _SYMBOLS:
            return _SYMBOLS[name]
        if name in _FUNCS:
            return _FUNCS[name]
        if name in _SPACES:
            return _SPACES[name]
        if name in _IGNORE:
            return ""
        if name == "\\":
            raise UnsupportedLatex("line break outside an environment")
        if name in ("frac", "dfrac", "tfrac", "cfrac"):
            a, b = self.argument(), self.argument()
            return f"frac({a}, {b})"
        if name == "binom":
            a, b = self.argument(), self.argument()
            return f"binom({a}, {b})"
        if name == "sqrt":
            if self.peek() == "[":
                self.next()
                n = self.sequence(stop={"]"})
                self.next()
                return f"root({n}, {self.argument()})"
            return f"sqrt({self.argument()})"
        if name in _ACCENTS:
            return f"{_ACCENTS[name]}({self.argument()})"
        if name in _STYLES:
            return f"{_STYLES[name]}({self.argument()})"
        if name in _TEXT:
            text = self.raw_group()
            if name == "operatorname":
                return f"op({_string(text)})"
            return f"upright({_string(text)})" if text.strip() else "space"
        if name in ("left", "right", "bigl", "bigr", "Bigl", "Bigr", "big", "Big", "bigg",
                    "Bigg", "biggl", "biggr"):
            d = self.next()
            if d not in _DELIMS:
                raise UnsupportedLatex(f"unknown delimiter {d!r}")
            return _DELIMS.get(d, "")
        if name == "begin":
            return self.environment(self.raw_group())
        if name in ("mathrm", "text"):
            return _string(self.raw_group())
        raise UnsupportedLatex(f"unsupported command {t}")

    def environment(self, env: str) -> str:
        if env == "array" and self.peek() == "{":
            self.raw_group()  # column spec
        rows: list[list[str]] = [[]]
        while True:
            t = self.peek()
            if t is None:
                raise UnsupportedLatex(f"unterminated environment {env}")
            if t == "\\end":
                self.next()
                if self.raw_group() != env:
                    raise UnsupportedLatex(f"mismatched \\end for {env}")
                break
            if t == "\\\\":
                self.next()
                rows.append([])
                continue
            if t == "&":
                self.next()
                rows[-1].append("&")
                continue
            cell = self.sequence(stop={"&", "\\\\", "\\end"})
            rows[-1].append(cell)
        rows = [r for r in rows if any(c.strip() for c in r)]
        if env in _ENV_DELIM:
            lines = []
            for r in rows:
                cells, cur = [], []
                for c in r:
                    if c == "&":
                        cells.append(" ".join(cur))
                        cur = []
                    else:
                        cur.append(c)
                cells.append(" ".join(cur))
                lines.append(", ".join(x or '""' for x in cells))
            return f"mat(delim: {_ENV_DELIM[env]}, " + "; ".join(lines) + ")"
        if env == "cases":
            lines = [" ".join("& quad" if c == "&" else c for c in r) for r in rows]
            return "cases(" + ", ".join(lines) + ")"
        if env in _ALIGNED:
            return " \\ ".join(" ".join(r) for r in rows)
        raise UnsupportedLatex(f"unsupported environment {env}")


def latex_to_typst(latex: str) -> str:
    """Typst math source (without the ``$``) for a LaTeX formula.

    Raises
    ------
    UnsupportedLatex
        The formula uses LaTeX the converter does not know.

    Examples
    --------
    >>> latex_to_typst(r"\\frac{A_{1}}{V_{1}}")
    'frac(A_(1), V_(1))'
    >>> latex_to_typst(r"\\dot{x}_{cyl} \\leq \\epsilon_3")
    'dot(x)_("cyl") <= epsilon.alt_(3)'
    """
    p = _Parser(latex)
    out = p.sequence(stop=set())
    if p.peek() is not None:
        raise UnsupportedLatex(f"unexpected {p.peek()!r}")
    return out


_SUP = str.maketrans("0123456789-+()n", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻⁺⁽⁾ⁿ")
_POWER = re.compile(r"\*\*\(?(-?[0-9n]+)\)?")


def prose(text: str) -> str:
    """Plain text with Python's operators written as a reader expects: ``A_1**2*V_2`` ->
    ``A_1²·V_2``, ``x**(a+b)`` -> ``x^(a+b)``, ``N*s/m`` -> ``N·s/m``.

    Examples
    --------
    >>> prose("A_1**2*V_2 and m**3/rad, x**(a+b), 2 * 3")
    'A_1²·V_2 and m³/rad, x^(a+b), 2 · 3'
    """
    text = _POWER.sub(lambda m: m.group(1).translate(_SUP), str(text))
    return text.replace("**", "^").replace("*", "·")


def inline_spans(text: str) -> list[tuple[bool, str]]:
    """``text`` with ``$...$`` inline math cut into ``(is_math, piece)`` pairs, in order.

    Examples
    --------
    >>> inline_spans("so $x_{cyl} < x_c$ holds")
    [(False, 'so '), (True, 'x_{cyl} < x_c'), (False, ' holds')]
    """
    return [(i % 2 == 1, x) for i, x in enumerate(str(text).split("$")) if x]


def _prev(toks: list[str], i: int) -> str:
    while i > 0:
        i -= 1
        if toks[i].strip():
            return toks[i]
    return ""


def split_latex(latex: str, width: int) -> list[str]:
    """``latex`` cut into pieces of about ``width`` characters at top-level relations
    (``=``, ``<``, ``\\leq``...) and, failing those, at top-level ``+`` and ``-``; each piece
    is a formula on its own (braces and ``\\left``/``\\right`` pairs are never split).

    A formula with an environment (``\\begin``) or without such break points is returned
    whole.
    """
    if "\\begin" in latex:
        return [latex]
    toks = _TOKEN.findall(latex)
    cuts: list[tuple[int, int]] = []  # (token index, priority: 0 relation, 1 + or -)
    depth = 0
    for i, t in enumerate(toks):
        if t == "{" or t == "\\left":
            depth += 1
        elif t == "}" or t == "\\right":
            depth -= 1
        elif depth == 0 and i > 0:
            if t in ("=", "<", ">") or t in ("\\leq", "\\geq", "\\approx", "\\neq"):
                cuts.append((i, 0))
            elif t in ("+", "-") and _prev(toks, i) not in ("", "=", "(", "^", "_", "{"):
                cuts.append((i, 1))
    if depth != 0 or not cuts:
        return [latex]
    pieces, start = [], 0
    pos = [0]
    for t in toks:
        pos.append(pos[-1] + len(t))
    for i, _ in cuts:
        if pos[i] - pos[start] >= width:
            pieces.append("".join(toks[start:i]))
            start = i
    pieces.append("".join(toks[start:]))
    return [p for p in (x.strip() for x in pieces) if p]
