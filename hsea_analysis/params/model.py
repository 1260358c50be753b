"""The parameter model of the HSEA: frozen sections, field units, plausible ranges, checks.

Every field declares its SI unit and a plausible range (``lo``/``hi``, SI) in its
metadata; :func:`check_field` and :func:`check_params` are the checks a parameter file
and :meth:`Params.replace` both run.  Reading files is in :mod:`.files`, the unit
parser in :mod:`.quantity`.
"""

from __future__ import annotations

import dataclasses
import difflib
import enum
import math
from dataclasses import dataclass, field, fields
from typing import Any

from .quantity import ParameterError, to_si

__all__ = [
    "ALL_SECTIONS",
    "MAX_PLANT_STEPS",
    "READING_SECTION",
    "SECTIONS",
    "Adaptation",
    "Controller",
    "DRCGains",
    "Disturbance",
    "Entry",
    "Environment",
    "ForcePID",
    "Impedance",
    "Origin",
    "Params",
    "Plant",
    "PositionPID",
    "Reading",
    "Reference",
    "Run",
    "check_field",
    "check_params",
    "read_value",
    "suggest",
]

MAX_PLANT_STEPS = 5_000_000
"""Upper bound on run.t_final / run.dt * run.substeps (plant steps of one simulation)."""


def _p(unit: str, doc: str, lo: float, hi: float, *, positive: bool = True,
       nonneg: bool = False, kind: str = "float", why: str = "", default: Any = None):
    """Field metadata: SI unit, description, sign rule and plausible range [lo, hi] (SI)."""
    md = {"unit": unit, "doc": doc, "positive": positive, "nonneg": nonneg,
          "kind": kind, "lo": lo, "hi": hi, "why": why}
    return field(metadata=md) if default is None else field(default=default, metadata=md)


def _choice(doc: str, choices: tuple[str, ...], default: str, why: str = ""):
    """Field metadata of a string-choice field: one of ``choices`` (no unit, no range)."""
    return field(default=default, metadata={"unit": "", "doc": doc, "kind": "choice",
                                            "choices": choices, "why": why})


class Origin(str, enum.Enum):
    """Where an :class:`Entry`'s value was set."""

    FILE = "file"
    """In the parameter file that was loaded."""
    INHERITED = "inherited"
    """In a ``base`` file of it (``Entry.origin`` names which)."""
    SET = "--set"
    """By an override (``--set`` on the command line, ``overrides=`` in the API)."""
    REPLACE = "replace"
    """By :meth:`Params.replace`."""


@dataclass(frozen=True)
class Entry:
    """One resolved parameter: SI value, unit, where it comes from and where it was set.

    ``origin`` is the file the value was read from (or ``"--set"``, ``"replace"``);
    ``set_by`` says whether that is the loaded file itself, a base it inherits, an
    override or :meth:`Params.replace`.
    """

    section: str
    name: str
    value: float | str
    unit: str
    source: str | None
    assumed: str | None
    doc: str
    origin: str = ""
    set_by: Origin = Origin.FILE


@dataclass(frozen=True)
class Plant:
    """Actuator hardware, Table 1 and eqs. (1)-(8). The plant's own bulk modulus."""

    m_cyl: float = _p("kg", "piston mass", 1e-4, 1e4)
    m_load: float = _p("kg", "load mass", 1e-4, 1e5)
    B_cyl: float = _p("N*s/m", "piston viscous damping", 1e-3, 1e8)
    A1: float = _p("m^2", "cap-side piston area", 1e-7, 1.0)
    A2: float = _p("m^2", "rod-side piston area", 1e-7, 1.0)
    V_A0: float = _p("m^3", "chamber A volume at x_cyl = 0", 1e-9, 1.0)
    V_B0: float = _p("m^3", "chamber B volume at x_cyl = 0", 1e-9, 1.0)
    L_p: float = _p("m^5/(N*s)", "total leakage coefficient", 0.0, 1e-8, positive=False,
                    nonneg=True)
    D_p: float = _p("m^3/rad", "pump displacement", 1e-9, 1e-3,
                    why="6.3e-3 to 6300 cm^3/rev")
    x_lim1: float = _p("m", "piston stroke limit |x_cyl| <= x_lim1", 1e-4, 10.0)
    x_lim2: float = _p("m", "load travel limit |x_load| <= x_lim2", 1e-4, 10.0)
    beta_e: float = _p("Pa", "effective bulk modulus of the plant", 1e6, 1e11)
    K_s: float = _p("N/m", "series spring stiffness", 1e-1, 1e10)


@dataclass(frozen=True)
class Controller:
    """What the controller believes about the hydraulics (section 4.1.2)."""

    beta_e: float = _p("Pa", "bulk modulus used by the controller", 1e6, 1e11)


@dataclass(frozen=True)
class Environment:
    """Environment spring-damper, rigid case, and the variable-stiffness schedule."""

    K_e: float = _p("N/m", "environment stiffness (adaptive case)", 1e-3, 1e13)
    B_e: float = _p("N*s/m", "environment damping (adaptive case)", 0.0, 1e8,
                    positive=False, nonneg=True)
    x_e: float = _p("m", "environment location", -10.0, 10.0, positive=False)
    K_e_rigid: float = _p("N/m", "stiffness standing in for the rigid environment", 1e-3, 1e13)
    B_e_rigid: float = _p("N*s/m", "damping of the rigid environment", 0.0, 1e8,
                          positive=False, nonneg=True)
    K_e_final: float = _p("N/m", "stiffness after the step of the variable case", 1e-3, 1e13)
    t_switch: float = _p("s", "time of the stiffness step", 0.0, 600.0, positive=False,
                         nonneg=True)


@dataclass(frozen=True)
class Impedance:
    """Target impedance Z_t(s) = M_t s^2 + B_t s + K_t, eq. (35)."""

    M_t: float = _p("kg", "impedance mass", 1e-4, 1e5)
    B_t: float = _p("N*s/m", "impedance damping", 1e-3, 1e8)
    K_t: float = _p("N/m", "impedance stiffness", 1e-3, 1e10)


@dataclass(frozen=True)
class DRCGains:
    """Backstepping DRC gains, eq. (36)."""

    k1: float = _p("1/s", "position error gain", 1e-3, 1e6)
    k2: float = _p("N*s/m", "velocity error gain (x_5eqs1 = -k2 z2)", 1e-3, 1e9)
    k3: float = _p("1/s", "force error gain", 1e-3, 1e6)
    k3s2: float = _p("1/s", "robust gain as printed in (36)", -1e12, 1e12, positive=False)
    eps3: float = _p("N^2/s", "robust bound epsilon_3 of (14)", 1e-12, 1e12)


@dataclass(frozen=True)
class PositionPID:
    """Position PID of C2 and C4, eq. (37): u = w_p in rad/s."""

    kp: float = _p("rad/s/m", "proportional gain", 1e-6, 1e9)
    ki: float = _p("rad/s^2/m", "integral gain", 0.0, 1e10, positive=False, nonneg=True)
    kd: float = _p("rad/m", "derivative gain", 0.0, 1e8, positive=False, nonneg=True)
    sign: float = _p("", "+1 as printed (x_cyl - x_r), -1 for x_r - x_cyl", -1.0, 1.0,
                     positive=False, kind="sign")


@dataclass(frozen=True)
class ForcePID:
    """Direct force PID of C3, eq. (38)."""

    kp: float = _p("rad/s/N", "proportional gain", 1e-9, 1e7)
    ki: float = _p("rad/s^2/N", "integral gain", 0.0, 1e8, positive=False, nonneg=True)
    kd: float = _p("rad/N", "derivative gain", 0.0, 1e6, positive=False, nonneg=True)
    sign: float = _p("", "+1 as printed (F_e - F_r), -1 for F_r - F_e", -1.0, 1.0,
                     positive=False, kind="sign")


@dataclass(frozen=True)
class Adaptation:
    """Environment estimator (22) and its gain (section 4.3)."""

    gain_K: float = _p("1/(m^2*s)", "adaptation gain on K_e_hat, Gamma^-1[0,0]", 1e-9, 1e12)
    gain_B: float = _p("s/m^2", "adaptation gain on B_e_hat, Gamma^-1[1,1]", 1e-9, 1e12)
    K_e_hat0: float = _p("N/m", "initial stiffness estimate", 1e-3, 1e13)
    B_e_hat0: float = _p("N*s/m", "initial damping estimate", 0.0, 1e8, positive=False,
                         nonneg=True)


@dataclass(frozen=True)
class Disturbance:
    """d1 = (a + b exp(-c (t - t0))) sin(omega t), eq. (39); d1 enters xdot_5 in N/s."""

    a: float = _p("N/s", "constant amplitude", -1e9, 1e9, positive=False)
    b: float = _p("N/s", "decaying amplitude", -1e9, 1e9, positive=False)
    c: float = _p("1/s", "decay rate", 0.0, 1e6, positive=False, nonneg=True)
    t0: float = _p("s", "decay time origin", -600.0, 600.0, positive=False)
    omega: float = _p("rad/s", "frequency", 0.0, 1e6, positive=False, nonneg=True)


@dataclass(frozen=True)
class Reference:
    """Force reference of Fig. 3: a C3-smooth ramp from 0 to F_max."""

    F_max: float = _p("N", "final force", 1e-6, 1e8)
    t_start: float = _p("s", "start of the ramp", 0.0, 600.0, positive=False, nonneg=True)
    t_rise: float = _p("s", "duration of the ramp", 1e-4, 600.0)


@dataclass(frozen=True)
class Run:
    """Sampling and run length."""

    dt: float = _p("s", "control sample time", 1e-6, 0.1)
    t_final: float = _p("s", "run length", 1e-3, 600.0)
    substeps: float = _p("", "plant integration steps per control period", 1, 200,
                         kind="int")


@dataclass(frozen=True)
class Reading:
    """Readings of ambiguous text that are not physical parameters (issue 12).

    Not part of :data:`SECTIONS` nor of :meth:`Params.as_dict`: the analyses and the
    report's parameter table do not read it yet; a file may leave ``[reading]`` out (the
    defaults are the readings the analyses implement).
    """

    force_error: str = _choice(
        "force error the figures and metrics show: 'F_s' for E = F_r - F_s (25), 'F_e' for "
        "F_r - F_e", ("F_s", "F_e"), "F_s")
    stiffness_change: str = _choice(
        "'changes from 1.0e4 to 1.2e4 in 5 s': 'step' (to K_e_final at t_switch) or 'ramp' "
        "(linear from K_e at t_switch to K_e_final at t_switch + stiffness_change_duration)",
        ("step", "ramp"), "step")
    stiffness_change_duration: float = _p(
        "s", "duration of the stiffness ramp (read only when stiffness_change = 'ramp')",
        1e-3, 600.0, default=5.0)


READING_SECTION = "reading"
"""The section of :class:`Reading` in a parameter file and in ``Params.replace`` keys."""

SECTIONS: dict[str, type] = {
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
"""The physical sections: those of :meth:`Params.as_dict` and the report's parameter table."""

ALL_SECTIONS: dict[str, type] = {**SECTIONS, READING_SECTION: Reading}
"""Every section a file, an override or :meth:`Params.replace` may name."""


@dataclass(frozen=True)
class Params:
    """The whole parameter set; change values with :meth:`replace` (checked)."""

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
    reading: Reading = Reading()
    entries: tuple[Entry, ...] = field(default=(), compare=False, repr=False)
    source_path: str = field(default="", compare=False, repr=False)
    source_sha256: str = field(default="", compare=False, repr=False)
    reading_entries: tuple[Entry, ...] = field(default=(), compare=False, repr=False)
    envelopes: tuple = field(default=(), compare=False, repr=False)
    envelope_problems: tuple[str, ...] = field(default=(), compare=False, repr=False)
    uncertain: tuple = field(default=(), compare=False, repr=False)
    uncertain_problems: tuple[str, ...] = field(default=(), compare=False, repr=False)

    def replace(self, section: str | None = None, /, **changes: Any) -> Params:
        """Return a copy with some values changed, run through the checks of a file.

        Parameters
        ----------
        section : str, optional
            The section of every change (``replace("plant", K_s=2e4)``); without it each
            key names its section (``replace(**{"plant.K_s": 2e4})``).
        **changes
            New values: SI numbers, or strings with a unit (``"20 N/mm"``).

        Returns
        -------
        Params
            The copy; its ``entries`` show the new values with ``set_by`` =
            :attr:`Origin.REPLACE`.

        Raises
        ------
        ParameterError
            For an unknown section or key, a boolean or non-number, a value outside its
            plausible range, a sign other than +1/-1, a non-whole ``run.substeps``, x_e
            beyond the load travel, a chamber volume that empties over the stroke.

        Examples
        --------
        >>> from hsea_analysis.params import paper_params
        >>> p = paper_params().replace("environment", K_e=2e4)
        >>> p.environment.K_e
        20000.0
        >>> paper_params().replace(**{"plant.K_s": "20 N/mm"}).plant.K_s
        20000.0
        """
        path = "<replace>"
        if section is not None and section not in ALL_SECTIONS:
            raise ParameterError(f"{path}: unknown section {section!r}"
                                 f"{suggest(str(section), ALL_SECTIONS)}")
        new: dict[str, dict[str, Any]] = {}
        for key, raw in changes.items():
            sec, _, name = key.rpartition(".") if section is None else (section, ".", key)
            if sec not in ALL_SECTIONS:
                raise ParameterError(f"{path}: {key!r} must be written section.key, e.g. "
                                     "'plant.K_s', or pass the section first")
            known = {f.name: f for f in fields(ALL_SECTIONS[sec])}
            if name not in known:
                raise ParameterError(f"{path}: unknown key '{sec}.{name}'{suggest(name, known)}")
            new.setdefault(sec, {})[name] = read_value(raw, known[name], f"{sec}.{name}", path)
        secs = {s: dataclasses.replace(getattr(self, s), **kv) for s, kv in new.items()}

        def updated(rows: tuple[Entry, ...]) -> tuple[Entry, ...]:
            return tuple(
                dataclasses.replace(e, value=new[e.section][e.name], source=None, assumed=None,
                                    origin="replace", set_by=Origin.REPLACE)
                if e.name in new.get(e.section, ()) else e for e in rows)

        out = dataclasses.replace(self, entries=updated(self.entries),
                                  reading_entries=updated(self.reading_entries), **secs)
        check_params(out, path)
        return out

    def assumptions(self) -> tuple:
        """Every declared assumption envelope of the loaded file (and its bases).

        Returns
        -------
        tuple of :class:`~hsea_analysis.params.envelope.Assumption`
            In file order.  They describe the file as loaded: :meth:`replace` changes
            values, not the declarations (an evaluator sweeps ``replace`` over
            :func:`~hsea_analysis.params.envelope.envelope_points`).  A key that a file or an
            override sets again loses the envelope its base declared.

        Raises
        ------
        ParameterError
            When an envelope inherited from a base has an end that is infeasible for this
            file (e.g. the paper's F_max range beyond a shorter stroke), naming the file,
            the key and the base; the file itself loads, its envelopes cannot be evaluated.
        """
        if self.envelope_problems:
            raise ParameterError("; ".join(self.envelope_problems))
        return self.envelopes

    def uncertainties(self) -> tuple:
        """The ``[uncertainty]`` declarations of the file (and its bases), in order.

        Returns
        -------
        tuple of :class:`~hsea_analysis.params.uncertainty.Uncertain`

        Raises
        ------
        ParameterError
            When an entry inherited from a base no longer fits this file (e.g. it reads an
            envelope that this file dropped by setting the value again).
        """
        if self.uncertain_problems:
            raise ParameterError("; ".join(self.uncertain_problems))
        return self.uncertain

    def as_dict(self) -> dict[str, dict[str, float]]:
        """Resolved SI values by section and name (JSON-ready)."""
        return {s: dataclasses.asdict(getattr(self, s)) for s in SECTIONS}

    @property
    def K_es(self) -> float:
        """Series stiffness K_e K_s / (K_e + K_s) of the adaptive-case environment, eq. (29)."""
        K_e, K_s = self.environment.K_e, self.plant.K_s
        return K_e * K_s / (K_e + K_s)



def suggest(name: str, options) -> str:
    """``"; did you mean 'x'?"`` for a close match of ``name``, else the list of options."""
    close = difflib.get_close_matches(name, list(options), n=1, cutoff=0.5)
    return f"; did you mean {close[0]!r}?" if close else f"; expected one of {sorted(options)}"


def _range_text(md: dict) -> str:
    unit = f" {md['unit']}" if md["unit"] else ""
    why = f"; {md['why']}" if md.get("why") else ""
    return f"plausible range [{md['lo']:g}, {md['hi']:g}]{unit}{why}"


def read_value(raw: Any, f: dataclasses.Field, where: str, path: str) -> Any:
    """One raw value (number, unit string, or a choice) converted and checked for field ``f``.

    Raises
    ------
    ParameterError
        Naming ``path`` and ``where``, what was expected and what was found.
    """
    md = f.metadata
    if md.get("kind") == "choice":
        if not isinstance(raw, str) or raw not in md["choices"]:
            raise ParameterError(f"{path}: {where} must be one of "
                                 f"{', '.join(repr(c) for c in md['choices'])}; got {raw!r}")
        return raw
    return check_field(to_si(raw, md["unit"], f"{path}: {where}"), f, where, path)


def check_field(value: float, f: dataclasses.Field, where: str, path: str) -> float:
    """Check one SI value against its field's sign rule, kind and plausible range.

    Returns the value, as ``int`` for whole-number fields.

    Raises
    ------
    ParameterError
        Naming ``path`` and ``where``, the rule or range, and the value found.
    """
    md = f.metadata
    unit = f" {md['unit']}" if md["unit"] else ""
    if not math.isfinite(value):
        raise ParameterError(f"{path}: {where} must be finite; got {value!r}")
    if md.get("positive") and not value > 0:
        raise ParameterError(f"{path}: {where} must be > 0{unit} ({_range_text(md)}); "
                             f"got {value!r}")
    if md.get("nonneg") and value < 0:
        raise ParameterError(f"{path}: {where} must be >= 0{unit} ({_range_text(md)}); "
                             f"got {value!r}")
    if md.get("kind") == "int" and (value != int(value) or value < 1):
        raise ParameterError(f"{path}: {where} must be a whole number >= 1; got {value!r}")
    if md.get("kind") == "sign" and value not in (1.0, -1.0):
        raise ParameterError(f"{path}: {where} must be +1 or -1; got {value!r}")
    if not md["lo"] <= value <= md["hi"]:
        raise ParameterError(f"{path}: {where} = {value:g}{unit} lies outside the "
                             f"{_range_text(md)}")
    return int(value) if md.get("kind") == "int" else value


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


def check_params(p: Params, path: str) -> None:
    """The checks across fields: volumes, x_e in the load travel, the disturbance (39) at t = 0,
    the run's length against its control period and the reference ramp, work per simulation.

    Raises
    ------
    ParameterError
        Naming ``path``, the keys involved and the values found.
    """
    _check_volumes(p.plant, path)
    env = p.environment
    if abs(env.x_e) >= p.plant.x_lim2:
        raise ParameterError(
            f"{path}: environment.x_e = {env.x_e:.4g} m lies outside the load travel "
            f"|x_load| <= plant.x_lim2 = {p.plant.x_lim2:.4g} m")
    d = p.disturbance
    hi = next(f for f in fields(Disturbance) if f.name == "b").metadata["hi"]
    if d.b != 0 and math.log(abs(d.b)) + d.c * max(d.t0, 0.0) > math.log(hi):
        raise ParameterError(
            f"{path}: the decaying disturbance term of (39), b exp(-c (t - t0)), is "
            f"|b| exp(c t0) = {abs(d.b):g} * exp({d.c * d.t0:.4g}) N/s at t = 0 "
            f"(disturbance.b = {d.b:g} N/s, disturbance.c = {d.c:g} 1/s, disturbance.t0 = "
            f"{d.t0:g} s), beyond the plausible range of an amplitude ({hi:g} N/s); lower "
            "disturbance.c or disturbance.t0")
    run, ref = p.run, p.reference
    if run.t_final < run.dt:
        raise ParameterError(
            f"{path}: run.t_final = {run.t_final:g} s is shorter than one control period "
            f"run.dt = {run.dt:g} s; a run needs at least one sample (lengthen run.t_final or "
            "shorten run.dt)")
    if ref.t_start + ref.t_rise > run.t_final:
        raise ParameterError(
            f"{path}: the force reference ramp ends at reference.t_start + reference.t_rise = "
            f"{ref.t_start:g} s + {ref.t_rise:g} s = {ref.t_start + ref.t_rise:g} s, after the "
            f"end of the run run.t_final = {run.t_final:g} s; the tracking and steady-state "
            "errors would be read during the ramp (lengthen run.t_final or shorten the ramp)")
    steps = run.t_final / run.dt * run.substeps
    if steps > MAX_PLANT_STEPS:
        raise ParameterError(
            f"{path}: run.t_final / run.dt * run.substeps = {run.t_final:g} s / {run.dt:g} s "
            f"* {run.substeps} = {steps:.3g} plant steps per simulation; at most "
            f"{MAX_PLANT_STEPS:.0e} (shorten run.t_final, or raise run.dt or lower "
            "run.substeps)")
