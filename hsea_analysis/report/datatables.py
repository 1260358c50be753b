"""The appendix's data tables from summary.json parts: human headings with units, complete data, legends.

Keys of summary.json become headings through :func:`label` (explicit phrases for the keys a
reader meets most, else words and a unit read from the key's suffix, with units of the
parameter file's symbols); every table's caption names its summary.json path, so a reader
can find the data there.  Lists are shown whole up to :data:`MAX_LIST`; longer ones say how
many are shown.  Every status code shown is explained in a legend beneath its table.
"""

from __future__ import annotations

import math
import re
from dataclasses import fields

import numpy as np

from .document import Cell, Heading, Para, Table

__all__ = ["MAX_LIST", "MAX_TABLE_ROWS", "fmt_value", "json_blocks", "label", "status_legend"]

MAX_TABLE_ROWS = 24   # rows shown of a long (sweep) table, evenly spaced
MAX_FULL_ROWS = 60    # tables up to this length are shown whole
MAX_TABLE_COLS = 9
MAX_LIST = 20         # numbers of a list shown whole in one cell
_FIRST_COLS = ("name", "label", "run", "controller", "mode", "case", "K_e", "B_e")
_PREFERRED_COLS = ("name", "label", "run", "controller", "mode", "case", "failed", "K_e", "B_e",
                   "gain_margin", "phase_margin_deg", "crossover_rad_s", "max_real_pole",
                   "stable", "rms_force_error_N", "max_force_error_N", "steady_state_error_N",
                   "settling_time_s", "K_e_hat_final", "B_e_hat_final")

_LABELS = {
    "ideal_inner_loop": "Ideal inner loop (x_cyl = x_c): margins against K_e",
    "full_order": "Full-order model",
    "sampled": "Sampled at the file's rate",
    "passivity": "Passivity of the port admittance",
    "ideal": "Ideal inner loop",
    "limits": "Limits the margins are judged against",
    "notes": "Notes",
    "ideal_extremes": "Worst points of the ideal loop over the sweep",
    "sampled_extremes": "Worst points of the sampled loop over the sweep",
    "sampled_filter_comparison": "Sampled loop: discretisations of the filter compared",
    "tustin": "Tustin", "zoh": "zero-order hold", "euler": "Euler", "continuous": "continuous",
    "prop1": "Proposition 1 (decay of the backstepping loop)",
    "robust_K_e": "Robust stability over K_e (Theorem 1)",
    "adaptation": "Excitation of the adaptation (Proposition 2)",
    "scaling": "Scaling of the states", "rates": "Convergence rates",
    "excitation_levels": "Excitation levels", "ultimate_bound": "Ultimate bound on z1",
    "vs_simulation": "Against the simulation",
    "scenarios": "Scenarios (Figs. 4\u201310)", "definitions": "Definitions of the metrics",
    "e_ss": "Steady-state error against K_e: (34) and the simulation",
    "e_ss_all_cases": "Steady-state error, every case",
    "e_ss_cases": "Steady-state error: cases compared with (34)",
    "e_ss_signs": "Sign of the steady-state error",
    "e_ss_setup": "Set-up of the steady-state runs",
    "step": "Small-signal steps", "overrides": "Values changed from the file",
    "empirical_frequency_response": "Empirical frequency response against the linear one",
    "empirical_frequency_response_summary": "Empirical frequency response: summary",
    "tolerances": "Tolerances", "amplitude_dependence": "Dependence on the amplitude",
    "exact": "K_e known (exact estimate)",
    "wrong_estimate": "K_e estimate frozen (wrong)",
    "wrong_estimate_no_d1": "K_e estimate frozen, without d1",
    "wrong_estimate_no_d1_matched_beta": "K_e estimate frozen, without d1, matched bulk modulus",
    "wrong_estimate_sampled": "K_e estimate frozen (wrong), sampled",
    "x_e_offset": "Environment offset x_e",
    "operating_point": "Operating point",
    "identity_P_decay_rate_in_mm_mm_per_s_kN": "decay rate with P = I in mm, mm/s, kN units",
    "below_limits": "Points below the limits (values of the swept parameter)",
    "spectral_radius": "Spectral radius of the sampled loop", "grids": "Grids swept",
    "stable_ranges": "Stable ranges",
    "K_e_hat_final": "final estimate of K_e (N/m)", "B_e_hat_final": "final estimate of B_e (N s/m)",
    "K_e_hat": "estimate of K_e (N/m)", "status": "status (code, see legend)",
    "ok": "works", "ok_ranges": "ranges where it works", "n_ok": "runs that work",
    "n_ok_at_alt": "PID runs that work at the alternative D_p",
    "n": "number of points", "grid": "value", "values": "value",
    "min_normalised_re_Y": "smallest Re Y / max |Y|", "control_ispassive":
        "passive (python-control)",
}
"""Headings for summary.json keys; other keys are worded by :func:`label`."""

_UNITS = (("_m3_per_rad", "m^3/rad"), ("_N_per_m", "N/m"), ("_N_per_s", "N/s"),
          ("_rad_s", "rad/s"), ("_per_s", "1/s"), ("_1_s", "1/s"), ("_deg", "deg"),
          ("_db", "dB"), ("_kN", "kN"), ("_N", "N"), ("_m", "m"), ("_s", "s"),
          ("_samples", "samples"), ("_rel", "relative"))
_WORDS = {"min": "smallest", "max": "largest", "abs": "absolute", "rel": "relative",
          "diff": "difference", "n": "number of", "ok": "works", "db": "(dB)", "sim": "simulated",
          "mag": "magnitude", "deg": "(deg)", "lam": "\u03bb", "d": "\u0394", "eig": "eigenvalues",
          "rms": "RMS", "re": "Re", "wn": "natural frequency", "dF": "\u0394F", "P": "P",
          "vs": "against", "dt": "dt"}
_SYMBOLS = {("K", "e"), ("B", "e"), ("D", "p"), ("F", "op"), ("x", "e"), ("e", "ss"),
            ("x", "cyl"), ("x", "c"), ("x", "p"), ("w", "p"), ("x", "load"), ("m", "load"),
            ("beta", "p"), ("beta", "e"), ("F", "s"), ("F", "r"), ("k", "s2"), ("K", "es"),
            ("F", "e"), ("A", "z"), ("K", "s"), ("m", "cyl")}
_AXES = {"beta_ratio": "bulk-modulus ratio (plant / controller)"}
_EXTRA_UNITS = {"beta_p": "Pa", "beta_ratio": "1", "omega": "rad/s", "F_op": "N"}


def _param_unit(name: str) -> str:
    """The unit of parameter ``name`` in the parameter model (first section that has it)."""
    from ..params import SECTIONS

    if name in _EXTRA_UNITS:
        return _EXTRA_UNITS[name]
    for cls in SECTIONS.values():
        for f in fields(cls):
            if f.name == name:
                return f.metadata.get("unit", "").replace("*", " ")
    return ""


def label(key, parent: str = "") -> str:
    """A human heading for the summary.json key ``key`` (with its unit when known).

    ``parent`` is the key of the enclosing dict: the axis of a sweep (``values``, ``grid``)
    is labelled with the swept parameter and its unit.

    Examples
    --------
    >>> label("phase_margin_deg"), label("K_e"), label("grid", "D_p/C2/rigid")
    ('phase margin (deg)', 'K_e (N/m)', 'D_p (m^3/rad)')
    """
    key = str(key)
    if key in ("values", "grid") and parent:
        sym = parent.split("/")[0]
        unit = _param_unit(sym)
        sym = _AXES.get(sym, sym)
        return f"{sym} ({unit})" if unit and unit != "1" else sym
    if parent == "spectral_radius":
        return f"spectral radius against {key}"
    if parent == "stable_ranges":
        unit = _param_unit(key)
        return f"stable range of {key}" + (f" ({unit})" if unit else "")
    if key in _AXES:
        return _AXES[key]
    if key in _LABELS:
        return _LABELS[key]
    if "/" in key:  # a simulation sweep: parameter/controller/scenario
        parts = key.split("/")
        what = {"all_pid": "all PID controllers (C2\u2013C4)"}.get(parts[1], parts[1])
        rest = ", ".join([what, *(f"{p} scenario" for p in parts[2:])])
        sym = "linear sampled C1 loop" if parts[0] == "linear_sampled" else f"{parts[0]} sweep"
        return f"{sym}: {rest}"
    m = re.fullmatch(r"([a-z]\w*)_([A-Za-z]\w*?)=(\S+)", key)
    if m:  # e.g. "wrong_estimate_sampled_dt=0.001"
        unit = _param_unit(m.group(2))
        return f"{label(m.group(1))}, {m.group(2)} = {m.group(3)}" + (f" {unit}" if unit else "")
    if " " in key or "=" in key:  # already words (e.g. "C1 sampled dt=0.0002")
        return re.sub(r"(?<=\w)=(?=\S)", " = ", key)
    unit = ""
    stem = key
    for suffix, u in _UNITS:
        if stem.endswith(suffix) and len(stem) > len(suffix):
            stem, unit = stem[: -len(suffix)], u
            break
    toks = stem.split("_")
    words: list[str] = []
    i = 0
    while i < len(toks):
        if i + 1 < len(toks) and (toks[i], toks[i + 1]) in _SYMBOLS:
            sym = f"{toks[i]}_{toks[i + 1]}"
            i += 2
            if i < len(toks) and toks[i] == "hat":
                sym, i = f"estimate of {sym}", i + 1
            words.append(sym)
            if not unit and i == len(toks) and len(words) == 1:
                unit = _param_unit(sym)
            continue
        words.append(_WORDS.get(toks[i], toks[i]))
        i += 1
    if not unit and len(toks) == 1:
        unit = _param_unit(key)
    text = " ".join(words)
    return f"{text} ({unit})" if unit and unit != "1" else text


def _num(v: float) -> str:
    if math.isnan(v):
        return "NaN"
    if math.isinf(v):
        return "\u221e" if v > 0 else "\u2212\u221e"
    return f"{v:.6g}"


def fmt_value(v) -> str:
    """``v`` as table text: numbers to 6 digits, booleans yes/no, lists whole up to
    :data:`MAX_LIST` items (longer: the first ones and how many are shown)."""
    if v is None:
        return "\u2014"
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return _num(float(v))
    if isinstance(v, (list, tuple)):
        if not v:
            return "none"
        if all(isinstance(x, (list, tuple)) and len(x) == 2 for x in v):  # ranges
            return "; ".join(f"{fmt_value(a)} to {fmt_value(b)}" for a, b in v)
        shown = v if len(v) <= MAX_LIST else v[:8]
        text = ", ".join(fmt_value(x) for x in shown)
        return text if len(shown) == len(v) else \
            f"{text}, \u2026 ({len(shown)} of {len(v)} shown, full list in summary.json)"
    if isinstance(v, dict):
        return "; ".join(f"{label(k)}: {fmt_value(x)}" for k, x in v.items())
    return str(v)


def status_legend(codes) -> Para:
    """The legend of the simulation kernel's status codes present in ``codes``."""
    from ..sim.analysis import WORKS_SS_FRACTION
    from ..sim.kernel import STATUS_MESSAGES

    present = sorted({int(c) for c in codes})
    text = "; ".join(f"{c} = {STATUS_MESSAGES[c] if 0 <= c < len(STATUS_MESSAGES) else 'unknown'}"
                     + (" (the run finished)" if c == 0 else " (the run stopped)")
                     for c in present)
    return Para(f"Status codes: {text}. 'works': status 0 and a steady-state error below "
                f"{WORKS_SS_FRACTION:.0%} of F_max.", style="small")


def _is_scalar(v) -> bool:
    return v is None or isinstance(v, (str, bool, int, float, np.number, np.bool_))


def _codes(rows: list, col: str) -> list[int]:
    return [r[col] for r in rows if isinstance(r.get(col), (int, np.integer))
            and not isinstance(r.get(col), bool)]


def _rows_table(rows: list, path: str, parent: str = "") -> list:
    """A list of dicts as a table (evenly decimated to MAX_TABLE_ROWS rows, said so)."""
    cols: list[str] = []
    nested: set[str] = set()
    for r in rows:
        for k, v in r.items():
            flat = _is_scalar(v) or (isinstance(v, (list, tuple)) and
                                     all(_is_scalar(x) for x in v))
            if flat and k not in cols and k not in nested:
                cols.append(k)
            elif not flat:
                nested.add(k)
    cols = [c for c in cols if c not in nested]
    dropped: list[str] = []
    if len(cols) > MAX_TABLE_COLS:
        keep = [c for c in _PREFERRED_COLS if c in cols]
        keep += [c for c in cols if c not in keep][: max(0, MAX_TABLE_COLS - len(keep))]
        dropped = [c for c in cols if c not in keep]
        cols = [c for c in cols if c in keep]
    cols = [c for c in _FIRST_COLS if c in cols] + [c for c in cols if c not in _FIRST_COLS]
    n = len(rows)
    idx = list(range(n)) if n <= MAX_FULL_ROWS else \
        sorted(set(np.linspace(0, n - 1, MAX_TABLE_ROWS).round().astype(int).tolist()))
    body = tuple(tuple(Cell(fmt_value(rows[i].get(c))) for c in cols) for i in idx)
    caption = f"summary.json: {path}" + (f" ({len(idx)} of {n} rows shown, evenly spaced; "
                                         "all rows in summary.json)" if len(idx) < n else "")
    blocks: list = [Table(tuple(label(c, parent) for c in cols), body, caption=caption)]
    notes = []
    if dropped:
        notes.append("Columns not shown here (" + ", ".join(label(c) for c in dropped) +
                     ") are in summary.json.")
    if nested:
        notes.append("Nested fields (" + ", ".join(label(c) for c in sorted(nested)) +
                     ") are in summary.json.")
    if notes:
        blocks.append(Para(" ".join(notes), style="small"))
    if "status" in cols and _codes(rows, "status"):
        blocks.append(status_legend(_codes(rows, "status")))
    return blocks


_INDEX_KEYS = ("values", "grid", "K_e", "K_e_values", "omega_rad_s", "frequency_rad_s")


def _index_of(obj: dict):
    """A sweep axis of ``obj`` (e.g. ``values``), to label the sweep tables beneath it."""
    for k in _INDEX_KEYS:
        v = obj.get(k)
        if isinstance(v, (list, tuple)) and len(v) >= 2 and \
                all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            return k, list(v)
    return None


def _columnar(obj: dict, index=None) -> list[str]:
    """Keys of ``obj`` holding lists of scalars of one common length (at least two keys).

    The length must exceed 6, or equal the length of the sweep axis ``index`` above.
    """
    lens: dict[int, list[str]] = {}
    for k, v in obj.items():
        if isinstance(v, (list, tuple)) and all(_is_scalar(x) for x in v) and (
                len(v) > 6 or (index is not None and len(v) == len(index[1]) > 1)):
            lens.setdefault(len(v), []).append(k)
    best = max(lens.values(), key=len, default=[])
    return best if len(best) >= 2 or (best and index is not None) else []


def json_blocks(obj, title: str = "", level: int = 2, index=None, path: str = "",
                parent: str = "") -> list:
    """Format-neutral blocks showing a JSON-ready summary: scalars, row lists, sub-dicts.

    Keys become headings by :func:`label`; each table's caption gives its summary.json
    ``path``.  ``index`` is a sweep axis ``(name, values, parent key)`` of an enclosing
    dict: equal-length lists below it become a table with that axis as first column.
    """
    blocks: list = []
    sub = level + 1 if title else level
    if title:
        text = label(title, parent)
        if isinstance(obj, dict) and _index_of(obj) and _index_of(obj)[0] == "values":
            text = f"Sweep of {text}"
        blocks.append(Heading(text, level=min(level, 4)))
        parent = title
    if isinstance(obj, dict):
        own_index = _index_of(obj)
        if own_index is not None:
            own_index = (*own_index, parent)
        columns = _columnar(obj, own_index or index)
        if columns:  # equal-length lists of numbers: one table, one column each
            n = len(obj[columns[0]])
            lead = [index] if index is not None and index[0] not in columns and \
                len(index[1]) == n else []
            axis_parent = lead[0][2] if lead else parent
            rows = [{**{name: vals[i] for name, vals, _ in lead},
                     **{c: obj[c][i] for c in columns}} for i in range(n)]
            blocks.extend(_rows_table(rows, path, axis_parent))
            obj = {k: v for k, v in obj.items() if k not in columns}
        index = own_index or index
        scalars = [(k, v) for k, v in obj.items()
                   if _is_scalar(v) or (isinstance(v, (list, tuple)) and
                                        all(_is_scalar(x) or _is_range(x) for x in v) and
                                        not any(isinstance(x, str) and len(x) > 40
                                                for x in v))]
        if scalars:
            blocks.append(Table(("quantity", "value"),
                                tuple((Cell(label(k, parent)), Cell(fmt_value(v)))
                                      for k, v in scalars),
                                caption=f"summary.json: {path}" if path else "",
                                widths=(2, 3)))
            codes = [v for k, v in scalars if k == "status" and isinstance(v, int)]
            if codes:
                blocks.append(status_legend(codes))
        scalar_keys = {k for k, _ in scalars}
        for k, v in obj.items():
            if k in scalar_keys:
                continue
            where = f"{path}.{k}" if path else str(k)
            if isinstance(v, (list, tuple)) and v and all(isinstance(r, dict) for r in v):
                blocks.append(Heading(label(k, parent), level=min(sub, 4)))
                blocks.extend(_rows_table(list(v), where, k))
            elif isinstance(v, dict) and sub <= 4:
                blocks.extend(json_blocks(v, str(k), sub, index, where, parent))
            elif isinstance(v, (list, tuple)) and v and all(isinstance(x, str) for x in v):
                blocks.append(Heading(label(k, parent), level=min(sub, 4)))
                blocks.extend(Para(f"\u2022 {x}") for x in v)
            else:
                blocks.append(Para(f"{label(k, parent)}: {fmt_value(v)}"))
    elif isinstance(obj, (list, tuple)) and obj and all(isinstance(r, dict) for r in obj):
        blocks.extend(_rows_table(list(obj), path, parent))
    else:
        blocks.append(Para(fmt_value(obj)))
    return blocks


def _is_range(x) -> bool:
    return isinstance(x, (list, tuple)) and len(x) == 2 and all(_is_scalar(y) for y in x)
