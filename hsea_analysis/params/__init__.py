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

Modules: :mod:`.model` (sections, fields, checks), :mod:`.quantity` (the unit
parser), :mod:`.files` (files, ``base``, overrides).
"""

from __future__ import annotations

from functools import lru_cache

from .files import (
    MAX_BASE_DEPTH,
    PAPER_BASE,
    PAPER_PARAMS_PATH,
    load_params,
    paper_params,
    parse_params,
    parse_set,
)
from .model import (
    MAX_PLANT_STEPS,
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
    Reference,
    Run,
    check_field,
    check_params,
)
from .quantity import ParameterError, angle_registry, describe_unit, parse_unit, to_si

__all__ = [
    "MAX_BASE_DEPTH",
    "MAX_PLANT_STEPS",
    "PAPER_BASE",
    "PAPER_PARAMS_PATH",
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
    "ParameterError",
    "Params",
    "Plant",
    "PositionPID",
    "Reference",
    "Run",
    "angle_registry",
    "check_field",
    "check_params",
    "describe_unit",
    "load_params",
    "paper_params",
    "parse_params",
    "parse_set",
    "parse_unit",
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
