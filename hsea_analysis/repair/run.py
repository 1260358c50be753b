"""The repairs of a parameter set: search, verify, margins, files (``hsea-report repair``)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from ..params import ParameterError, Params, load_params
from .estimates import repair_estimates
from .problems import Candidate, repair_c1, repair_pid, repair_robust
from .space import repair_toml
from .verify import claim_holds, margins_to_failure, verify

__all__ = ["FULL", "QUICK", "Repair", "RepairAnalysis", "analyse", "repair_all", "write_repairs"]

FULL = {"n_starts": 4, "popsize": 5, "maxiter": 12, "rounds": 3, "pid_alone": True}
"""Search effort of ``hsea-report repair``."""
QUICK = {"n_starts": 2, "popsize": 4, "maxiter": 6, "rounds": 1, "pid_alone": False}
"""Search effort of the main report's Repairs section (fewer starts and generations; the
PID gains are searched jointly with ``adaptation.gain_K`` at once, a space that contains
the PID-only one at the file's gain_K)."""

_CLAIMS = {
    "c1-sampled": ("freq-c1-sampled-1khz", "C1's gains k1, k2, k3 at the paper's 1 kHz"),
    "pid-works": ("sim-pid-gains-displacement", "PID gains of C2, C4 (37) and C3 (38)"),
    "prop1-robust-gain": ("prop1-robust-gain", "robust term k3s2, eps3 meeting the corrected (14)"),
    "estimates-converge": ("sim-estimates-converge-sampled",
                           "adaptation gains and the ramp's duration (the reference's excitation) "
                           "for the estimates of Fig. 8"),
}
_FILES = {"c1-sampled": "repair_c1_gains.toml", "pid-works": "repair_pid_gains.toml",
          "prop1-robust-gain": "repair_robust_term.toml",
          "estimates-converge": "repair_estimates.toml"}


@dataclass
class Repair:
    """One repair: what changed, why it is nearest, how it was verified, its margins."""

    claim: str
    check: str
    what: str
    found: bool
    changed: dict
    objective: dict
    verified: dict
    margins_to_failure: dict
    holds: str
    why: str
    search: dict
    file: str = ""
    params: Params | None = field(default=None, repr=False)
    note: str = field(default="", repr=False)

    def summary(self) -> dict:
        """summary.json ``repairs[i]``."""
        return _clean({"claim": self.claim, "check": self.check, "what": self.what,
                       "found": self.found,
                       "changed": {k: [o, n] for k, (o, n) in sorted(self.changed.items())},
                       "objective": self.objective, "verified": self.verified,
                       "margins_to_failure": self.margins_to_failure, "holds": self.holds,
                       "why": self.why, "search": self.search, "file": self.file})


def _clean(x):
    """JSON-ready: numpy scalars to Python, non-finite numbers to None, tuples to lists."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if hasattr(x, "item") and not isinstance(x, (str, bytes)):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _needs(params: Params) -> dict:
    """Which claims fail at the user's set (only those are repaired)."""
    return {"c1-sampled": not claim_holds("c1-sampled", [params])[0],
            "pid-works": not claim_holds("pid-works", [params])[0],
            "prop1-robust-gain": not claim_holds("prop1-robust-gain", [params])[0],
            "estimates-converge": not claim_holds("estimates-converge", [params])[0]}


def _finish(params: Params, cand: Candidate, with_margins: bool) -> Repair:
    what = _CLAIMS[cand.claim][1]
    verified, ok, where, why = verify(cand)
    margins = (margins_to_failure(cand.claim, cand.params, list(cand.changed))
               if ok and with_margins else {})
    r = Repair(cand.claim, _CLAIMS[cand.claim][0], what, ok, cand.changed, cand.objective,
               verified, margins, where, why or cand.why, cand.search, params=cand.params)
    if ok:
        r.note = (f"{what}; nearest in log-gain space (distance "
                  f"{cand.objective['distance']:.3g}), verified {where}")
        r.file = _FILES[cand.claim]
    elif cand.params is not None and cand.changed:
        r.note = f"{what}; best candidate, NOT verified: {r.why}"
        r.file = _FILES[cand.claim].replace(".toml", ".best_candidate.toml")
    return r


def repair_all(params: Params, effort: dict = FULL, with_margins: bool = True) -> list:
    """The repairs of every failing claim of :data:`_CLAIMS`, in order C1, estimates, PID,
    robust term.

    The estimates' repair runs on the C1 repair's gains when those were repaired (the
    sampled C1 adaptive run needs a stable loop).  When no PID gains alone are verified,
    the PID repair is searched again jointly with ``adaptation.gain_K`` (C4's x_r (28)
    uses K_e_hat) and the joint answer, if verified, is the PID repair; the PID-only
    attempt is kept in its ``search["pid_only"]``.
    """
    need = _needs(params)
    out = []
    c1 = None
    if need["c1-sampled"]:
        c1 = _finish(params, repair_c1(params, n_starts=effort["n_starts"]), with_margins)
        out.append(c1)
    base = c1.params if c1 is not None and c1.found else params
    if need["estimates-converge"]:
        out.append(_finish(params, repair_estimates(params, base, effort["popsize"],
                                                    effort["maxiter"], effort["rounds"]),
                           with_margins))
    if need["pid-works"]:
        out.append(_repair_pid(params, effort, with_margins))
    if need["prop1-robust-gain"]:
        out.append(_finish(params, repair_robust(params, base), with_margins))
    return out


def _repair_pid(params: Params, effort: dict, with_margins: bool) -> Repair:
    """PID gains alone (when ``effort["pid_alone"]``); if not verified, jointly with
    ``adaptation.gain_K``."""
    alone = first = None
    if effort.get("pid_alone", True):
        first = repair_pid(params, effort["popsize"], effort["maxiter"])
        alone = _finish(params, first, with_margins)
        if alone.found:
            return alone
    # the force gains' search is the same in both: the joint one reuses it
    joint = repair_pid(params, effort["popsize"], effort["maxiter"], joint=_JOINT, reuse=first)
    if alone is not None:
        joint.search["pid_only"] = {"changed": {k: [o, n] for k, (o, n) in alone.changed.items()},
                                    "distance": alone.objective.get("distance"),
                                    "why_not_verified": alone.why}
    r = _finish(params, joint, with_margins)
    if not r.found:
        r.why = (f"PID gains alone: {alone.why}; " if alone is not None else "") + \
            f"jointly with {', '.join(_JOINT)}: {r.why}"
    return r


_JOINT = ("adaptation.gain_K",)
"""Searched with the position PID gains when those alone fail (C4's x_r (28) uses K_e_hat)."""


def write_repairs(params: Params, repairs: list, out: Path) -> list:
    """Write ``repairs.json`` and each repair's TOML into ``out``; returns the paths.

    A repair not found writes its best candidate (``*.best_candidate.toml``, its sources
    saying it is not verified and why) when it has one.

    The TOML's ``base`` is written relative to ``out`` (so it is rebuilt for that folder).
    """
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for r in repairs:
        if r.file:
            text = repair_toml(params, r.changed, r.note, out / r.file)
            (out / r.file).write_text(text, encoding="utf-8")
            paths.append(out / r.file)
    (out / "repairs.json").write_text(
        json.dumps({"repairs": [r.summary() for r in repairs]}, indent=1, sort_keys=True)
        + "\n", encoding="utf-8")
    return [out / "repairs.json", *paths]


@dataclass
class RepairAnalysis:
    """The report's ``repairs`` stage (the quick effort, :data:`QUICK`)."""

    params: Params
    repairs: list

    def summary(self) -> dict:
        """``{"repairs": [...]}``; the list is summary.json ``repairs``."""
        return {"repairs": [r.summary() for r in self.repairs]}

    def checks(self) -> list:
        """No check of its own: a repair changes no verdict."""
        return []


def analyse(params: Params) -> RepairAnalysis:
    """The report stage: :func:`repair_all` with the quick effort."""
    return RepairAnalysis(params, repair_all(params, QUICK))


def main(path: str | None, overrides: dict | None, out: Path) -> int:
    """``hsea-report repair``: repair, print one line per claim, write the files."""
    params = load_params(path, overrides=overrides or None)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"repair --out {out}: exists and is not a folder")
    repairs = repair_all(params)
    written = write_repairs(params, repairs, out)
    for r in repairs:
        ch = ", ".join(f"{k} {o:.4g} -> {n:.4g}" for k, (o, n) in sorted(r.changed.items()))
        print(f"{r.claim}: " + (f"repaired ({r.holds}): {ch}; {out / r.file}" if r.found else
                                f"not found: {r.why}" + (f"; best candidate {ch} in "
                                                         f"{out / r.file}" if r.file else "")))
    if not repairs:
        print("every repairable claim holds at these parameters: nothing to repair")
    print(f"wrote {', '.join(str(p) for p in written)}")
    return 0
