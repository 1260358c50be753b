"""Findings first, then one block per claim in the paper's order: both generated from the claims.

The findings are chosen by :data:`FINDINGS_RULE` from the computed claim verdicts and their
deciding checks; nothing here is typed in, so a changed verdict changes the findings.
"""

from __future__ import annotations

import ast
import re

from ..checks import Check
from ..ledger.verdicts import ClaimVerdict
from .document import Findings, Heading, Math, Para

__all__ = [
    "FINDINGS_RULE",
    "MAX_FINDINGS",
    "PARTS",
    "claim_body_blocks",
    "cited_figures",
    "claim_part",
    "findings",
    "quote_markup",
    "findings_blocks",
    "plain_quote",
    "readable",
]

_KIND_RANK = ("stability", "performance", "comparison")
_VERDICT_RANK = ("not-reproduced", "gap", "erratum", "conditional", "confirmed")
MAX_FINDINGS = 8

FINDINGS_RULE = (
    "Findings are generated from the claims: every claim of kind stability, performance or "
    "comparison that is not confirmed (and not untestable), ranked by kind (stability, "
    "performance, comparison), then by verdict (not-reproduced, gap, erratum, conditional); "
    "claims decided by the same checks form one finding; then the confirmed claims of those "
    "kinds; at most 7 such findings; last, one finding on the printed derivations (errata). "
    "Each sentence gives the claim's words, its verdict and condition, and the first sentence "
    "of the deciding check's evidence in words (a failed run's state is left to its block).")
"""How :func:`findings` chooses and words the findings, as the report prints it."""


def _first_sentence(text: str) -> str:
    m = re.search(r"(?<=[a-z0-9)\]%])\.\s+(?=[A-Z(])", text)
    return (text[:m.start() + 1] if m else text).strip()


_NUMBER = re.compile(r"(?<![\w.])-?\d+\.\d{5,}(?:e[-+]?\d+)?")
_LITERAL = re.compile(r"[\[{(][-+0-9.e, ()\[\]'\":a-zA-Z_]*[\]})]")


def _literal_text(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)):
        if v and all(isinstance(x, (list, tuple)) and len(x) == 2 for x in v):
            return "; ".join(f"{_literal_text(a)} to {_literal_text(b)}" for a, b in v)
        return ", ".join(_literal_text(x) for x in v) or "none"
    if isinstance(v, dict):
        return ", ".join(f"{k} = {_literal_text(x)}" for k, x in v.items())
    return str(v)


def _literal(m: re.Match) -> str:
    text = m.group(0)
    try:  # a Python literal printed into the evidence: a list, tuple or dict of numbers
        v = ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text
    if isinstance(v, (list, tuple, dict)):
        return _literal_text(v)
    return text


def readable(evidence: str) -> str:
    """The first sentence of a check's evidence as a sentence for the findings: a leading
    condition in brackets becomes a clause, a state dump after "state:" is dropped (it stays
    in the check's block), Python literals (lists, tuples, dicts, True/False) become words
    and numbers of more than four digits are rounded to four."""
    text = re.sub(r";?\s*state:[^.;]*(?:\.\d[^.;]*)*", "", _first_sentence(evidence))
    m = re.match(r"\[([^\]]*)\]\s*", text)
    if m:
        text = text[m.end():].rstrip(".") + f" ({m.group(1)})."
    for _ in range(3):
        text = _LITERAL.sub(_literal, text)
    text = re.sub(r"(=|:)\s*True\b", r"\1 yes", text)
    text = re.sub(r"(=|:)\s*False\b", r"\1 no", text)
    text = _NUMBER.sub(lambda n: f"{float(n.group(0)):.4g}", text)
    return text.strip()


_TEX_WORDS = {r"\approx": "\u2248", r"\rightarrow": "\u2192", r"\to": "\u2192",
              r"\infty": "\u221e", r"\leq": "\u2264", r"\geq": "\u2265", r"\le": "\u2264",
              r"\ge": "\u2265", r"\cdot": "\u00b7", r"\dot": "d/dt ", r"\hat": "hat "}


def plain_quote(quote: str) -> str:
    """The paper's words with inline ``$...$`` math as plain text (``x_{cyl}`` -> ``x_cyl``,
    ``\\approx`` -> ``\u2248``), for a sentence of the findings."""
    def math(m: re.Match) -> str:
        t = m.group(1)
        for k in sorted(_TEX_WORDS, key=len, reverse=True):
            t = re.sub(re.escape(k) + r"(?![a-zA-Z])", _TEX_WORDS[k], t)
        return re.sub(r"\s+", " ", t.replace("{", "").replace("}", "")).strip()
    return re.sub(r"_\{(\w+)\}", r"_\1", re.sub(r"\$([^$]*)\$", math, quote))


def _condition(v: ClaimVerdict) -> str:
    if v.condition:
        return v.condition
    judged = v.claim.judged_on.split(";")[0].strip()
    return f"judged on the {judged}" if not judged.startswith(("the ", "symbolic")) \
        else f"judged on {judged}"


def findings(verdicts: list[ClaimVerdict], checks: list[Check]) -> list[tuple[str, tuple]]:
    """The main findings: ``[(sentence, (claim ids, ...))]`` by :data:`FINDINGS_RULE`."""
    by_id: dict[str, Check] = {}
    for c in checks:
        by_id.setdefault(c.id, c)
    pool = [v for v in verdicts if v.claim.kind in _KIND_RANK and v.verdict != "untestable"]
    pool.sort(key=lambda v: (v.verdict == "confirmed", _KIND_RANK.index(v.claim.kind),
                             _VERDICT_RANK.index(v.verdict)))
    groups: dict[tuple, list[ClaimVerdict]] = {}
    for v in pool:
        groups.setdefault((v.verdict, v.decided_by or (v.claim.id,)), []).append(v)
    out: list[tuple[str, tuple]] = []
    for (verdict, deciding), vs in list(groups.items())[:MAX_FINDINGS - 1]:
        lead = vs[0]
        others = f" (and {len(vs) - 1} claim{'s' if len(vs) > 2 else ''} decided by the same " \
                 "check)" if len(vs) > 1 else ""
        ev = " ".join(readable(by_id[k].evidence) for k in deciding
                      if k in by_id and by_id[k].evidence)
        text = (f"{lead.claim.where}: \u201c{plain_quote(lead.claim.quote)}\u201d{others} "
                f"is {verdict}, "
                f"{_condition(lead)}. Decided by {', '.join(deciding)}: {ev}")
        out.append((text.strip(), tuple(v.claim.id for v in vs)))
    errata = [v for v in verdicts if v.claim.kind == "derivation" and v.verdict == "erratum"]
    if errata:
        n_der = sum(v.claim.kind == "derivation" for v in verdicts)
        out.append((f"{len(errata)} of {len(verdicts) if not n_der else n_der} printed "
                    "derivations are errata (the printed form differs from the one derived "
                    "from the model; each block gives the corrected form): "
                    + ", ".join(v.claim.where for v in errata) + ".",
                    tuple(v.claim.id for v in errata)))
    return out


def findings_blocks(verdicts: list[ClaimVerdict], checks: list[Check], params) -> list:
    """The first screen: parameter set, the findings, and how they were chosen."""
    items = findings(verdicts, checks)
    return [Para(f"Parameter set: {params.title or '(untitled)'} (file {params.source_path})."),
            Heading("Main findings", level=2),
            Findings(tuple((text, tuple(f"claim-{i}" for i in ids)) for text, ids in items)),
            Para(FINDINGS_RULE, style="small")]


# ----------------------------------------------------------------------------- the body

PARTS = (
    ("intro", "Introduction and conclusions (sections 1 and 5)"),
    ("model", "Model of the HSEA (Figs. 1, 2, eqs. (1)\u2013(8))"),
    ("drc", "Force control by backstepping, DRC (eqs. (9)\u2013(17), Proposition 1, "
            "Remarks 1, 2)"),
    ("adaptation", "Adaptation of the environment estimates (eqs. (18)\u2013(24), "
                   "Proposition 2)"),
    ("impedance", "Impedance loop (eqs. (25)\u2013(34), Theorem 1, Remark 3)"),
    ("simulation", "Simulations (section 4, eqs. (35)\u2013(39), Figs. 3\u201310)"),
)
"""The parts of the body, in the paper's order."""


_FIG_NO = re.compile(r"figs?\. (\d+)(?:, (\d+))?", re.I)


def cited_figures(where: str) -> tuple[int, ...]:
    """Numbers of the paper's figures a claim's ``where`` cites, in its order:
    ``"section 4.3, Figs. 9, 10"`` -> ``(9, 10)``."""
    return tuple(int(n) for m in _FIG_NO.finditer(where) for n in m.groups() if n)


def claim_part(where: str) -> str:
    """The part of :data:`PARTS` a claim belongs to, from its ``where``."""
    w = where.lower()
    if w.startswith("section 4"):
        return "simulation"
    if w.startswith(("section 1", "section 5")):
        return "intro"
    m = re.search(r"eqs?\. \((\d+)\)", w)
    if m:
        n = int(m.group(1))
        return "model" if n <= 8 else "drc" if n <= 17 else "adaptation" if n <= 24 else \
            "impedance" if n <= 34 else "simulation"
    figs = cited_figures(where)
    if figs:
        return "model" if figs[0] <= 2 else "simulation"
    if "proposition 1" in w or "remark 1" in w or "remark 2" in w:
        return "drc"
    if "proposition 2" in w:
        return "adaptation"
    return "impedance"


_WORD = re.compile(r"(?<![\\_^{A-Za-z])[A-Za-z]{3,}\b")
_TEX_TOKEN = re.compile(r"\\|[_^]\{|^[A-Za-z]+_[A-Za-z0-9]$")


def _is_latex(quote: str) -> bool:
    """Whether the paper's ``quote`` is a formula (shown as displayed math); a quote with
    ``$...$`` spans or of at least three words is prose with inline math
    (:func:`quote_markup`)."""
    if "$" in quote or len(_WORD.findall(quote)) >= 3:
        return False
    return "\\" in quote or "_{" in quote or "^{" in quote


def quote_markup(quote: str) -> str:
    """A prose ``quote`` with its math as ``$...$`` spans: kept where the paper used them,
    else each word holding ``\\``, ``_{``, ``^{`` or a one-character subscript (``d_1``;
    trailing punctuation left out).

    Examples
    --------
    >>> quote_markup("x_{cyl} and x_{load} are bound as:")
    '$x_{cyl}$ and $x_{load}$ are bound as:'
    """
    if "$" in quote:
        return quote
    out = []
    for tok in re.split(r"(\s+)", quote):
        m = re.fullmatch(r"(.*?)([,.:;]*)", tok)
        core, tail = m.group(1), m.group(2)
        out.append(f"${core}${tail}" if core and _TEX_TOKEN.search(core) else tok)
    return "".join(out)


def claim_body_blocks(verdicts: list[ClaimVerdict], check_block, checks: list[Check],
                      figures_for) -> tuple[list, set[str]]:
    """One block per claim, grouped by :data:`PARTS`; each deciding check is shown once, in
    full, at the first claim it decides; the other evidence is named (its blocks stay in
    the appendix).

    Parameters
    ----------
    check_block : callable
        Check -> CheckBlock.
    figures_for : callable
        ClaimVerdict -> list of Figure blocks shown with it (each figure once).

    Returns
    -------
    blocks, shown : the body's blocks and the ids of the checks shown in full.
    """
    from .claims import CLAIM_MARKS

    by_id: dict[str, list[Check]] = {}
    for c in checks:
        by_id.setdefault(c.id, []).append(c)
    shown: set[str] = set()
    blocks: list = []
    for part, title in PARTS:
        vs = [v for v in verdicts if claim_part(v.claim.where) == part]
        if not vs:
            continue
        blocks.append(Heading(title, level=2))
        for v in vs:
            c = v.claim
            mark = CLAIM_MARKS[v.verdict][0]
            blocks.append(Heading(f"{mark} {c.id} \u2014 {c.where} \u2014 {v.verdict}",
                                  level=3, anchor=f"claim-{c.id}"))
            printed = any(x.printed for k in v.decided_by for x in by_id.get(k, []))
            if _is_latex(c.quote) and printed:
                pass  # compact: the deciding check's block shows the printed form
            elif _is_latex(c.quote):
                blocks.append(Para("The paper prints:"))
                blocks.append(Math(c.quote))
            else:
                blocks.append(Para(f"The paper: \u201c{quote_markup(c.quote)}\u201d", math=True))
            cond = v.condition or c.judged_on
            blocks.append(Para(f"Verdict: {v.verdict} ({CLAIM_MARKS[v.verdict][2]}). "
                               f"Judged on: {cond}. {v.reason}", style="small"))
            for k in v.decided_by:  # the deciding checks in full, each once
                if k in by_id and k not in shown:
                    shown.add(k)
                    blocks.extend(check_block(x) for x in by_id[k])
            others = [k for k in (*c.checks, *c.supporting) if k not in v.decided_by]
            if others:
                blocks.append(Para("Also: " + ", ".join(others) + " (blocks above or in the "
                                   "appendix).", style="small"))
            blocks.extend(figures_for(v))
    return blocks, shown

