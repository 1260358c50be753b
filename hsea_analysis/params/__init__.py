"""Frozen, unit-checked parameter model of the HSEA, loaded from TOML.

A parameter file has one table per section (``[plant]``, ``[environment]``,
...).  Each key holds either a bare number (SI), a string with a unit
(``"10 N/mm"``, ``"4 cc/rev"``, ``"1 Hz"``), or an inline table
``{ value = ..., source = "..." }`` / ``{ value = ..., assumed = "why" }``.  A file
may start with ``base = "paper"`` (or the path of another file) and give only the
keys it changes.  Every value is converted to SI and checked against the dimension
(radian included) and the plausible range its field declares.  Mistakes raise
:class:`ParameterError`, whose message names the file, the key, what was expected
and what was found.

An ``assumed`` entry may declare its defensible ``range`` (or ``readings``) with a
``range_reason``; :meth:`Params.assumptions` lists them and :func:`envelope_points` gives
the points to evaluate.  ``[reading]`` holds readings of the text that are not physical
parameters (``force_error``, ``stiffness_change``), outside :meth:`Params.as_dict`.

Modules: :mod:`.model` (sections, fields, checks), :mod:`.quantity` (the unit
parser), :mod:`.files` (files, ``base``, overrides), :mod:`.envelope` (assumption
envelopes).
"""

from __future__ import annotations

from functools import lru_cache

from .envelope import STROKE_FRACTION, Assumption, envelope_points, stroke_force_bound
from .files import (
    MAX_BASE_DEPTH,
    MAX_FILE_BYTES,
    PAPER_BASE,
    PAPER_PARAMS_PATH,
    load_params,
    paper_params,
    parse_params,
    parse_set,
)
from .model import (
    ALL_SECTIONS,
    MAX_PLANT_STEPS,
    READING_SECTION,
    SECTIONS,
    Adaptation,
    Controller,
    Disturbance,
    DRCGains,
    Entry,
    Environment,
    ForcePID,
    Impedance,
    Origin,
    Params,
    Plant,
    PositionPID,
    Reading,
    Reference,
    Run,
    check_field,
    check_params,
)
from .quantity import ParameterError, angle_registry, describe_unit, parse_unit, to_si

__all__ = [
    "ALL_SECTIONS",
    "MAX_BASE_DEPTH",
    "MAX_FILE_BYTES",
    "MAX_PLANT_STEPS",
    "PAPER_BASE",
    "PAPER_PARAMS_PATH",
    "READING_SECTION",
    "SECTIONS",
    "STROKE_FRACTION",
    "Adaptation",
    "Assumption",
    "Controller",
    "DRCGains",
    "Disturbance",
    "Entry",
    "Environment",
    "ForcePID",
    "Impedance",
    "Origin",
    "ParameterError",
    "Params",
    "Plant",
    "PositionPID",
    "Reading",
    "Reference",
    "Run",
    "angle_registry",
    "check_field",
    "check_params",
    "describe_unit",
    "envelope_points",
    "load_params",
    "paper_params",
    "parse_params",
    "parse_set",
    "parse_unit",
    "stroke_force_bound",
    "to_si",
]


@lru_cache(maxsize=1)
def _ureg():
    """pint's default registry (radian dimensionless), for :mod:`hsea_analysis.units`.

    The symbolic dimension checker follows pint's convention that angles are pure
    numbers; parameter values are read with :func:`angle_registry` instead, where they
    are not.
    """
    import pint

    return pint.UnitRegistry(autoconvert_offset_to_baseunit=True)
