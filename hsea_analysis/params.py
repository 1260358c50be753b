"""Frozen, unit-checked parameter model of the HSEA, loaded from TOML.

A parameter file has one table per section (``[plant]``, ``[environment]``,
...).  Each key holds either a bare number (SI), a string with a unit
(``"10 N/mm"``), or an inline table ``{ value = ..., source = "..." }`` /
``{ value = ..., assumed = "why" }``.  Every value is converted to SI and
checked against the dimension and range its field declares.  Mistakes raise
:class:`ParameterError`, whose message names the file, the key, what was
expected and what was found.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import math
import tomllib
from dataclasses import dataclass, field, fields
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

__all__ = [
    "ParameterError",
    "Entry",
    "Plant",
    "Controller",
    "Environment",
    "Impedance",
    "DRCGains",
    "PositionPID",
    "ForcePID",
    "Adaptation",
    "Disturbance",
    "Reference",
    "Run",
    "Params",
    "load_params",
    "paper_params",
    "PAPER_PARAMS_PATH",
]


class ParameterError(ValueError):
    """A parameter file or value is malformed; the message says where and why."""


def _p(unit: str, doc: str, *, positive: bool = True, nonneg: bool = False, kind: str = "float"):
    """Field metadata: SI unit string, description and allowed range."""
    return field(metadata={"unit": unit, "doc": doc, "positive": positive, "nonneg": nonneg,
                           "kind": kind})


@dataclass(frozen=True)
class Entry:
    """One resolved parameter: SI value, unit, and where it comes from."""

    section: str
    name: str
    value: float | str
    unit: str
    source: str | None
    assumed: str | None
    doc: str


@dataclass(frozen=True)
class Plant:
    """Actuator hardware, Table 1 and eqs. (1)-(8). The plant's own bulk modulus."""

    m_cyl: float = _p("kg", "piston mass")
    m_load: float = _p("kg", "load mass")
    B_cyl: float = _p("N*s/m", "piston viscous damping")
    A1: float = _p("m^2", "cap-side piston area")
    A2: float = _p("m^2", "rod-side piston area")
    V_A0: float = _p("m^3", "chamber A volume at x_cyl = 0")
    V_B0: float = _p("m^3", "chamber B volume at x_cyl = 0")
    L_p: float = _p("m^5/(N*s)", "total leakage coefficient", positive=False, nonneg=True)
    D_p: float = _p("m^3/rad", "pump displacement")
    x_lim1: float = _p("m", "piston stroke limit |x_cyl| <= x_lim1")
    x_lim2: float = _p("m", "load travel limit |x_load| <= x_lim2")
    beta_e: float = _p("Pa", "effective bulk modulus of the plant")
    K_s: float = _p("N/m", "series spring stiffness")


@dataclass(frozen=True)
class Controller:
    """What the controller believes about the hydraulics (section 4.1.2)."""

    beta_e: float = _p("Pa", "bulk modulus used by the controller")


@dataclass(frozen=True)
class Environment:
    """Environment spring-damper, rigid case, and the variable-stiffness schedule."""

    K_e: float = _p("N/m", "environment stiffness (adaptive case)")
    B_e: float = _p("N*s/m", "environment damping (adaptive case)", positive=False, nonneg=True)
    x_e: float = _p("m", "environment location", positive=False)
    K_e_rigid: float = _p("N/m", "stiffness standing in for the rigid environment")
    B_e_rigid: float = _p("N*s/m", "damping of the rigid environment", positive=False, nonneg=True)
    K_e_final: float = _p("N/m", "stiffness after the step of the variable case")
    t_switch: float = _p("s", "time of the stiffness step", positive=False, nonneg=True)


@dataclass(frozen=True)
class Impedance:
    """Target impedance Z_t(s) = M_t s^2 + B_t s + K_t, eq. (35)."""

    M_t: float = _p("kg", "impedance mass")
    B_t: float = _p("N*s/m", "impedance damping")
    K_t: float = _p("N/m", "impedance stiffness")


@dataclass(frozen=True)
class DRCGains:
    """Backstepping DRC gains, eq. (36)."""

    k1: float = _p("1/s", "position error gain")
    k2: float = _p("N*s/m", "velocity error gain (x_5eqs1 = -k2 z2)")
    k3: float = _p("1/s", "force error gain")
    k3s2: float = _p("1/s", "robust gain as printed in (36)", positive=False)
    eps3: float = _p("N^2/s", "robust bound epsilon_3 of (14)")


@dataclass(frozen=True)
class PositionPID:
    """Position PID of C2 and C4, eq. (37): u = w_p in rad/s."""

    kp: float = _p("rad/s/m", "proportional gain")
    ki: float = _p("rad/s^2/m", "integral gain", positive=False, nonneg=True)
    kd: float = _p("rad/m", "derivative gain", positive=False, nonneg=True)
    sign: float = _p("", "+1 as printed (x_cyl - x_r), -1 for x_r - x_cyl", positive=False)


@dataclass(frozen=True)
class ForcePID:
    """Direct force PID of C3, eq. (38)."""

    kp: float = _p("rad/s/N", "proportional gain")
    ki: float = _p("rad/s^2/N", "integral gain", positive=False, nonneg=True)
    kd: float = _p("rad/N", "derivative gain", positive=False, nonneg=True)
    sign: float = _p("", "+1 as printed (F_e - F_r), -1 for F_r - F_e", positive=False)


@dataclass(frozen=True)
class Adaptation:
    """Environment estimator (22) and its gain (section 4.3)."""

    gain_K: float = _p("1/(m^2*s)", "adaptation gain on K_e_hat, Gamma^-1[0,0]")
    gain_B: float = _p("s/m^2", "adaptation gain on B_e_hat, Gamma^-1[1,1]")
    K_e_hat0: float = _p("N/m", "initial stiffness estimate")
    B_e_hat0: float = _p("N*s/m", "initial damping estimate", positive=False, nonneg=True)


@dataclass(frozen=True)
class Disturbance:
    """d1 = (a + b exp(-c (t - t0))) sin(omega t), eq. (39); d1 enters xdot_5 in N/s."""

    a: float = _p("N/s", "constant amplitude", positive=False)
    b: float = _p("N/s", "decaying amplitude", positive=False)
    c: float = _p("1/s", "decay rate", positive=False, nonneg=True)
    t0: float = _p("s", "decay time origin", positive=False)
    omega: float = _p("rad/s", "frequency", positive=False, nonneg=True)


@dataclass(frozen=True)
class Reference:
    """Force reference of Fig. 3: a C3-smooth ramp from 0 to F_max."""

    F_max: float = _p("N", "final force")
    t_start: float = _p("s", "start of the ramp", positive=False, nonneg=True)
    t_rise: float = _p("s", "duration of the ramp")


@dataclass(frozen=True)
class Run:
    """Sampling and run length."""

    dt: float = _p("s", "control sample time")
    t_final: float = _p("s", "run length")
    substeps: float = _p("", "plant integration steps per control period", kind="int")


_SECTIONS: dict[str, type] = {
    "plant": Plant,
    "controller": Controller,
    "environment": Environment,
    "impedance": Impedance,
    "drc": DRCGains,
    "pid_position": PositionPID,
    "pid_force": ForcePID,
    "adaptation": Adaptation,
    "disturbance": Disturbance,
    "reference": Reference,
    "run": Run,
}
_TOP_KEYS = {"title"} | set(_SECTIONS)


@dataclass(frozen=True)
class Params:
    """The whole parameter set; sweep with :func:`dataclasses.replace`."""

    title: str
    plant: Plant
    controller: Controller
    environment: Environment
    impedance: Impedance
    drc: DRCGains
    pid_position: PositionPID
    pid_force: ForcePID
    adaptation: Adaptation
    disturbance: Disturbance
    reference: Reference
    run: Run
    entries: tuple[Entry, ...] = field(default=(), compare=False, repr=False)
    source_path: str = field(default="", compare=False, repr=False)
    source_sha256: str = field(default="", compare=False, repr=False)

    def replace(self, section: str, **changes: float) -> "Params":
        """Return a copy with fields of one section changed, re-validated.

        Examples
        --------
        >>> p = paper_params().replace("environment", K_e=2e4)
        >>> p.environment.K_e
        20000.0
        """
        if section not in _SECTIONS:
            raise ParameterError(f"unknown section {section!r}; expected one of {sorted(_SECTIONS)}")
        new = dataclasses.replace(getattr(self, section), **changes)
        for name, value in changes.items():
            f = next(f for f in fields(new) if f.name == name)
            _check_range(value, f, f"{section}.{name}", "<replace>")
        out = dataclasses.replace(self, **{section: new})
        _check_volumes(out.plant, "<replace>")
        return out

    def as_dict(self) -> dict[str, dict[str, float]]:
        """Resolved SI values by section and name (JSON-ready)."""
        return {s: dataclasses.asdict(getattr(self, s)) for s in _SECTIONS}

    @property
    def K_es(self) -> float:
        """Series stiffness K_e K_s / (K_e + K_s) of the adaptive-case environment, eq. (29)."""
        K_e, K_s = self.environment.K_e, self.plant.K_s
        return K_e * K_s / (K_e + K_s)


# ----------------------------------------------------------------------------- units


@lru_cache(maxsize=1)
def _ureg():
    import pint

    return pint.UnitRegistry(autoconvert_offset_to_baseunit=True)


@lru_cache(maxsize=None)
def _dimensionality(unit: str):
    ureg = _ureg()
    return ureg.parse_units(unit).dimensionality if unit else ureg.dimensionless.dimensionality


def _describe_dim(unit: str) -> str:
    names = {
        "kg": "a mass (kg)", "N*s/m": "a damping (N*s/m)", "m^2": "an area (m^2)",
        "m^3": "a volume (m^3)", "m^5/(N*s)": "a leakage coefficient (m^5/(N*s))",
        "m^3/rad": "a displacement per radian (m^3/rad)", "m": "a length (m)",
        "Pa": "a pressure (Pa)", "N/m": "a stiffness (N/m)", "1/s": "a rate (1/s)",
        "N^2/s": "N^2/s", "s": "a time (s)", "N": "a force (N)", "": "a pure number",
    }
    return names.get(unit, unit)


def to_si(raw: Any, unit: str, where: str) -> float:
    """Convert a TOML value (number or "value unit" string) to SI for ``unit``.

    Examples
    --------
    >>> to_si("10 N/mm", "N/m", "K_s")
    10000.0
    >>> to_si(7e8, "Pa", "beta_e")
    700000000.0
    """
    if isinstance(raw, bool):
        raise ParameterError(f"{where} expects {_describe_dim(unit)}; got the boolean {raw!r}")
    if isinstance(raw, (int, float)):
        value = float(raw)
    elif isinstance(raw, str):
        import pint

        ureg = _ureg()
        text = raw.strip()
        try:
            q = ureg.Quantity(text)
        except (pint.errors.PintError, ValueError, TypeError, AttributeError, SyntaxError) as exc:
            raise ParameterError(
                f"{where} expects {_describe_dim(unit)} such as '1.0 {unit or '1'}'; "
                f"could not read {raw!r} ({type(exc).__name__}: {exc})") from None
        if not isinstance(q, ureg.Quantity):
            q = ureg.Quantity(float(q))
        try:
            value = float(q.to(ureg.parse_units(unit) if unit else ureg.dimensionless).magnitude)
        except pint.errors.DimensionalityError:
            raise ParameterError(
                f"{where} expects {_describe_dim(unit)}; got {raw!r}, which is "
                f"{q.dimensionality if str(q.dimensionality) != 'dimensionless' else 'a pure number'}"
            ) from None
        except TypeError as exc:
            raise ParameterError(f"{where}: could not convert {raw!r}: {exc}") from None
    else:
        raise ParameterError(
            f"{where} expects {_describe_dim(unit)} as a number or a string like '1 {unit}'; "
            f"got {type(raw).__name__} {raw!r}")
    if not math.isfinite(value):
        raise ParameterError(f"{where} must be finite; got {raw!r}")
    return value


def _check_range(value: float, f: dataclasses.Field, where: str, path: str) -> None:
    md = f.metadata
    if not math.isfinite(value):
        raise ParameterError(f"{path}: {where} must be finite; got {value!r}")
    if md.get("positive") and not value > 0:
        raise ParameterError(f"{path}: {where} must be > 0 {md['unit']}; got {value!r}")
    if md.get("nonneg") and value < 0:
        raise ParameterError(f"{path}: {where} must be >= 0 {md['unit']}; got {value!r}")
    if md.get("kind") == "int" and (value != int(value) or value < 1):
        raise ParameterError(f"{path}: {where} must be a whole number >= 1; got {value!r}")


def _check_volumes(plant: Plant, path: str) -> None:
    """Chamber volumes V1 = V_A0 + A1 x and V2 = V_B0 - A2 x must stay > 0 over the stroke."""
    V1_min = plant.V_A0 - plant.A1 * plant.x_lim1
    V2_min = plant.V_B0 - plant.A2 * plant.x_lim1
    if V1_min <= 0:
        raise ParameterError(
            f"{path}: chamber volume V1 = V_A0 - A1*x_lim1 = {V1_min:.4g} m^3 is not positive at "
            f"x_cyl = -x_lim1 = {-plant.x_lim1:.4g} m; reduce plant.x_lim1 below "
            f"V_A0/A1 = {plant.V_A0 / plant.A1:.4g} m or increase plant.V_A0")
    if V2_min <= 0:
        raise ParameterError(
            f"{path}: chamber volume V2 = V_B0 - A2*x_lim1 = {V2_min:.4g} m^3 is not positive at "
            f"x_cyl = +x_lim1 = {plant.x_lim1:.4g} m; reduce plant.x_lim1 below "
            f"V_B0/A2 = {plant.V_B0 / plant.A2:.4g} m or increase plant.V_B0")


def _suggest(name: str, options) -> str:
    close = difflib.get_close_matches(name, list(options), n=1, cutoff=0.5)
    return f"; did you mean {close[0]!r}?" if close else f"; expected one of {sorted(options)}"


def _build_section(section: str, cls: type, table: Any, path: str) -> tuple[Any, list[Entry]]:
    if not isinstance(table, dict):
        raise ParameterError(f"{path}: [{section}] must be a table; got {type(table).__name__}")
    known = {f.name: f for f in fields(cls)}
    for key in table:
        if key not in known:
            raise ParameterError(f"{path}: unknown key '{section}.{key}'{_suggest(key, known)}")
    values: dict[str, float] = {}
    entries: list[Entry] = []
    for name, f in known.items():
        where = f"{section}.{name}"
        if name not in table:
            raise ParameterError(
                f"{path}: missing key '{where}' ({f.metadata['doc']}, "
                f"expects {_describe_dim(f.metadata['unit'])})")
        raw = table[name]
        source = assumed = None
        if isinstance(raw, dict):
            extra = set(raw) - {"value", "source", "assumed"}
            if extra:
                bad = sorted(extra)[0]
                raise ParameterError(
                    f"{path}: unknown field '{where}.{bad}'"
                    f"{_suggest(bad, ['value', 'source', 'assumed'])}")
            if "value" not in raw:
                raise ParameterError(f"{path}: '{where}' is a table without 'value'")
            source, assumed = raw.get("source"), raw.get("assumed")
            for label, text in (("source", source), ("assumed", assumed)):
                if text is not None and not isinstance(text, str):
                    raise ParameterError(f"{path}: '{where}.{label}' must be text; got {text!r}")
            raw = raw["value"]
        value = to_si(raw, f.metadata["unit"], f"{path}: {where}")
        _check_range(value, f, where, path)
        if f.metadata.get("kind") == "int":
            value = int(value)
        values[name] = value
        entries.append(Entry(section, name, value, f.metadata["unit"], source, assumed,
                             f.metadata["doc"]))
    return cls(**values), entries


def parse_params(text: str, path: str = "<string>") -> Params:
    """Build :class:`Params` from TOML text; ``path`` labels error messages."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{path}: not valid TOML: {exc}") from None
    for key in data:
        if key not in _TOP_KEYS:
            raise ParameterError(f"{path}: unknown section or key '{key}'{_suggest(key, _TOP_KEYS)}")
    title = data.get("title", "")
    if not isinstance(title, str):
        raise ParameterError(f"{path}: 'title' must be text; got {title!r}")
    built: dict[str, Any] = {}
    entries: list[Entry] = []
    for section, cls in _SECTIONS.items():
        if section not in data:
            raise ParameterError(f"{path}: missing section [{section}]")
        built[section], es = _build_section(section, cls, data[section], path)
        entries.extend(es)
    _check_volumes(built["plant"], path)
    env = built["environment"]
    if abs(env.x_e) >= built["plant"].x_lim2:
        raise ParameterError(
            f"{path}: environment.x_e = {env.x_e:.4g} m lies outside the load travel "
            f"|x_load| <= plant.x_lim2 = {built['plant'].x_lim2:.4g} m")
    for sec in ("pid_position", "pid_force"):
        if built[sec].sign not in (1.0, -1.0):
            raise ParameterError(f"{path}: {sec}.sign must be +1 or -1; got {built[sec].sign!r}")
    return Params(title=title, entries=tuple(entries), source_path=path,
                  source_sha256=hashlib.sha256(text.encode()).hexdigest(), **built)


def load_params(path: str | Path | None = None) -> Params:
    """Load a parameter file; ``None`` gives the paper's set shipped with the package."""
    if path is None:
        return paper_params()
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ParameterError(f"{p}: parameter file not found") from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as exc:
        raise ParameterError(f"{p}: cannot read parameter file ({exc})") from None
    return parse_params(text, str(p))


PAPER_PARAMS_PATH = "hsea_analysis/paper.toml"


@lru_cache(maxsize=1)
def paper_params() -> Params:
    """The paper's parameter set (Table 1, eqs. (35)-(39), section 4) with stated assumptions."""
    text = resources.files("hsea_analysis").joinpath("paper.toml").read_text(encoding="utf-8")
    return parse_params(text, PAPER_PARAMS_PATH)
