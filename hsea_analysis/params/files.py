"""Reading parameter files: sections and entries, ``base`` inheritance, ``--set`` overrides.

A parameter file has one table per section (``[plant]``, ``[environment]``, ...).
Each key holds either a bare number (SI), a string with a unit (``"10 N/mm"``), or an
inline table ``{ value = ..., source = "..." }`` / ``{ value = ..., assumed = "why" }``.
A file may start with ``base = "paper"`` (the paper's set shipped with the package) or
``base = "path/to/other.toml"`` (relative to the file naming it) and then give only
the keys it changes; without ``base`` every key is required.  Mistakes raise
:class:`ParameterError` naming the file, the key, what was expected and what was found.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import stat
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

from .envelope import ENVELOPE_FIELDS, check_envelopes, parse_envelope
from .model import (
    ALL_SECTIONS,
    READING_SECTION,
    Entry,
    Origin,
    Params,
    check_params,
    read_value,
    suggest,
)
from .quantity import ParameterError, describe_unit
from .uncertainty import parse_uncertainty

__all__ = [
    "MAX_BASE_DEPTH",
    "MAX_FILE_BYTES",
    "PAPER_BASE",
    "PAPER_PARAMS_PATH",
    "load_params",
    "paper_params",
    "parse_params",
    "parse_set",
]

PAPER_PARAMS_PATH = "hsea_analysis/paper.toml"
"""Label of the paper's parameter file in messages and reports."""
PAPER_BASE = "paper"
"""``base = "paper"`` names the paper's set shipped with the package."""
MAX_BASE_DEPTH = 16
"""Longest chain of ``base`` files followed."""
MAX_FILE_BYTES = 10_000_000
"""Largest parameter file read, in bytes (the paper's is 13 kB)."""
_TOP_KEYS = {"title", "base", "uncertainty"} | set(ALL_SECTIONS)
_ENTRY_FIELDS = ("value", "source", "assumed", *ENVELOPE_FIELDS)
_DEFAULT_READING = "not in the file: the reading the analyses implement"


@dataclass(frozen=True)
class _Item:
    """One key's raw value as written, with its notes and where it was written."""

    raw: Any
    source: str | None
    assumed: str | None
    path: str
    set_by: Origin
    envelope: dict | None = None


@dataclass
class _Layer:
    """The merged raw content of a file and its bases."""

    title: str | None
    items: dict[tuple[str, str], _Item]
    texts: list[str]
    sections: set[str]
    uncertainty: dict = field(default_factory=dict)  # "section.name" -> (entry, path, inherited)


def _paper_text() -> str:
    return resources.files("hsea_analysis").joinpath("paper.toml").read_text(encoding="utf-8")


def _read(p: Path, label: str) -> str:
    """The text of the parameter file ``p``: a regular file of at most MAX_FILE_BYTES, UTF-8.

    A device, a pipe or a socket is refused before it is opened (``/dev/zero`` never ends,
    a pipe blocks until someone writes to it).
    """
    try:
        mode = os.stat(p).st_mode
        if stat.S_ISDIR(mode):
            raise ParameterError(f"{label}: is a folder, not a parameter file")
        if not stat.S_ISREG(mode):
            raise ParameterError(f"{label}: not a regular file (a device, a pipe or a socket); "
                                 "give the path of a TOML parameter file")
        with open(p, "rb") as fh:
            data = fh.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise ParameterError(f"{label}: parameter file not found") from None
    except OSError as exc:
        raise ParameterError(f"{label}: cannot read parameter file ({exc})") from None
    if len(data) > MAX_FILE_BYTES:
        raise ParameterError(f"{label}: larger than {MAX_FILE_BYTES // 1_000_000} MB; a "
                             "parameter file is a few kB of TOML")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ParameterError(f"{label}: cannot read parameter file ({exc})") from None
    return text.replace("\r\n", "\n").replace("\r", "\n")  # as Path.read_text reads it


def _loads(text: str, path: str) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{path}: not valid TOML: {exc}") from None
    except ValueError as exc:  # e.g. an integer over the interpreter's digit limit
        raise ParameterError(f"{path}: cannot read the file's numbers: {exc}") from None
    except RecursionError:  # tomllib recurses once per level of nested arrays / tables
        raise ParameterError(f"{path}: not valid TOML here: arrays or inline tables nested "
                             "too deeply") from None


def _entry_parts(raw: Any, where: str, path: str
                 ) -> tuple[Any, str | None, str | None, dict | None]:
    """(value, source, assumed, envelope fields) of a key written as a value or a table."""
    if not isinstance(raw, dict):
        return raw, None, None, None
    extra = set(raw) - set(_ENTRY_FIELDS)
    if extra:
        bad = min(extra)
        raise ParameterError(f"{path}: unknown field '{where}.{bad}'{suggest(bad, _ENTRY_FIELDS)}")
    if "value" not in raw:
        raise ParameterError(f"{path}: '{where}' is a table without 'value'")
    source, assumed = raw.get("source"), raw.get("assumed")
    for label, text in (("source", source), ("assumed", assumed)):
        if text is not None and not isinstance(text, str):
            raise ParameterError(f"{path}: '{where}.{label}' must be text; got {text!r}")
        if text is not None and not text.strip():
            raise ParameterError(
                f"{path}: '{where}.{label}' is empty; say "
                + ("where the value comes from" if label == "source" else
                   "why the value was chosen (an assumption is recorded with its reason)")
                + f", or leave '{label}' out")
    envelope = {k: raw[k] for k in ENVELOPE_FIELDS if k in raw}
    return raw["value"], source, assumed, envelope or None


def _layer(text: str, path: str, chain: tuple[str, ...]) -> _Layer:
    """Raw content of the file ``path`` (its ``text``) merged over its bases."""
    data = _loads(text, path)
    for key in data:
        if key not in _TOP_KEYS:
            raise ParameterError(f"{path}: unknown section or key '{key}'{suggest(key, _TOP_KEYS)}")
    title = data.get("title")
    if title is not None and not isinstance(title, str):
        raise ParameterError(f"{path}: 'title' must be text; got {title!r}")
    if "base" in data:
        base = _layer_of_base(data["base"], path, chain)
        for item_key, it in base.items.items():
            base.items[item_key] = _Item(it.raw, it.source, it.assumed, it.path, Origin.INHERITED,
                                         it.envelope)
        layer = _Layer(title if title is not None else base.title, base.items,
                       base.texts + [text], base.sections,
                       {k: (e, p, True) for k, (e, p, _) in base.uncertainty.items()})
    else:
        layer = _Layer(title, {}, [text], set())
    if "uncertainty" in data:  # a file's [uncertainty] replaces its base's: one set per study
        layer.uncertainty = _uncertainty_items(data["uncertainty"], path)
    for section, cls in ALL_SECTIONS.items():
        if section not in data:
            continue
        table = data[section]
        if not isinstance(table, dict):
            raise ParameterError(f"{path}: [{section}] must be a table; got {type(table).__name__}")
        known = {f.name for f in fields(cls)}
        for key, raw in table.items():
            if key not in known:
                raise ParameterError(f"{path}: unknown key '{section}.{key}'{suggest(key, known)}")
            value, source, assumed, envelope = _entry_parts(raw, f"{section}.{key}", path)
            layer.items[(section, key)] = _Item(value, source, assumed, path, Origin.FILE,
                                                envelope)
        layer.sections.add(section)
    return layer


def _uncertainty_items(table: Any, path: str) -> dict:
    """``{"section.name": (entry, path, False)}`` of a file's ``[uncertainty]`` table."""
    if table is None:
        return {}
    if not isinstance(table, dict):
        raise ParameterError(f"{path}: [uncertainty] must be a table; got {type(table).__name__}")
    out = {}
    for section, sub in table.items():
        if not isinstance(sub, dict):
            raise ParameterError(f"{path}: 'uncertainty.{section}' must name a parameter as "
                                 f"section.key, e.g. plant.beta_e = {{ from = \"envelope\" }}; "
                                 f"got {sub!r}")
        for name, entry in sub.items():
            out[f"{section}.{name}"] = (entry, path, False)
    return out


def _layer_of_base(base: Any, path: str, chain: tuple[str, ...]) -> _Layer:
    if not isinstance(base, str) or not base.strip():
        raise ParameterError(f"{path}: 'base' must be text: \"{PAPER_BASE}\" or the path of "
                             f"another parameter file; got {base!r}")
    if base == PAPER_BASE:
        label, key, read = PAPER_PARAMS_PATH, PAPER_PARAMS_PATH, _paper_text
    else:
        here = Path(path).parent if path not in ("<string>", PAPER_PARAMS_PATH) else Path.cwd()
        target = here / base
        try:
            key = str(target.resolve())
        except (OSError, RuntimeError) as exc:  # a symlink loop
            raise ParameterError(f"{path}: base {base!r} cannot be resolved ({exc})") from None
        label = str(target)

        def read() -> str:
            if not target.exists():
                raise ParameterError(f"{path}: base {base!r} not found (looked for {target})")
            return _read(target, label)

    if key in chain:
        names = " -> ".join([*chain, key])
        raise ParameterError(f"{path}: base {base!r} makes a cycle of base files: {names}")
    if len(chain) >= MAX_BASE_DEPTH:
        raise ParameterError(f"{path}: base {base!r}: more than {MAX_BASE_DEPTH} base files "
                             "in a chain")
    return _layer(read(), label, (*chain, key))


def _build(layer: _Layer, path: str, digest: str) -> Params:
    """Convert and check every item of a merged layer; ``path`` labels what is missing."""
    built: dict[str, Any] = {}
    entries: dict[str, list[Entry]] = {"params": [], "reading": []}
    envelopes, declared_in, own = [], {}, set()
    for section, cls in ALL_SECTIONS.items():
        optional = section == READING_SECTION
        if section not in layer.sections and not optional:
            raise ParameterError(f"{path}: missing section [{section}]")
        values: dict[str, Any] = {}
        for f in fields(cls):
            where = f"{section}.{f.name}"
            it = layer.items.get((section, f.name))
            if it is None and optional:
                values[f.name] = f.default
                entries["reading"].append(Entry(section, f.name, f.default, f.metadata["unit"],
                                                _DEFAULT_READING, None, f.metadata["doc"],
                                                origin="(default)", set_by=Origin.INHERITED))
                continue
            if it is None:
                raise ParameterError(
                    f"{path}: missing key '{where}' ({f.metadata['doc']}, expects "
                    f"{describe_unit(f.metadata['unit'])}); give it, or start the file with "
                    f"base = \"{PAPER_BASE}\" to inherit the rest")
            value = read_value(it.raw, f, where, it.path)
            values[f.name] = value
            entries["reading" if optional else "params"].append(
                Entry(section, f.name, value, f.metadata["unit"], it.source, it.assumed,
                      f.metadata["doc"], origin=it.path, set_by=it.set_by))
            if it.envelope is not None:
                envelopes.append((it, f, where, value))
        built[section] = cls(**values)
    params = Params(title=layer.title or "", entries=tuple(entries["params"]),
                    source_path=path, source_sha256=digest,
                    reading_entries=tuple(entries["reading"]), **built)
    check_params(params, path)
    # the envelopes after the file's own checks, so that a bad value is reported as such
    declared = []
    for it, f, where, value in envelopes:
        declared.append(parse_envelope(it.envelope, f, where, it.path, value,
                                       it.assumed or it.source))
        declared_in[where] = it.path
        if it.set_by is not Origin.INHERITED:
            own.add(where)
    stale = check_envelopes(params, tuple(declared), declared_in, own)
    stale_msgs = tuple(
        f"{path}: the envelope of '{k}' inherited from {declared_in[k]} does not fit this "
        f"file ({msg}); declare a range for '{k}' in this file (range = [lo, hi], "
        "range_reason = \"...\") or set its value here" for k, msg in stale.items())
    # an entry of a key that --set changed is judged like an inherited one (its envelope
    # may be gone): a problem raised when the study is asked for, not at load
    items = {k: (e, p, "inherited" if inh else "set" if getattr(
        layer.items.get(tuple(k.split(".", 1))), "set_by", None) is Origin.SET else None)
             for k, (e, p, inh) in layer.uncertainty.items()}
    uncertain, problems = parse_uncertainty(items, params, tuple(declared), set(stale))
    return dataclasses.replace(params, envelopes=tuple(declared), envelope_problems=stale_msgs,
                               uncertain=uncertain, uncertain_problems=problems)


def parse_set(text: str) -> tuple[str, Any]:
    """``(key, value)`` of a command-line ``--set key=value``.

    The value is read as a TOML scalar (``2e4``, ``10``, ``"4 cm^3/rev"``) when it parses
    as one, else taken as a unit string (``4 cm^3/rev``).

    Examples
    --------
    >>> parse_set("plant.K_s=20 N/mm")
    ('plant.K_s', '20 N/mm')
    >>> parse_set("run.substeps=20")
    ('run.substeps', 20)
    """
    key, eq, value = text.partition("=")
    key = key.strip()
    if not eq or not key:
        raise ParameterError(f"--set {text!r}: expected section.key=value, e.g. "
                             "--set plant.K_s=\"20 N/mm\"")
    value = value.strip()
    try:
        parsed = tomllib.loads(f"v = {value}")["v"]
    except (tomllib.TOMLDecodeError, ValueError):
        return key, value
    return key, parsed if isinstance(parsed, (str, int, float, bool)) else value


def _apply_overrides(layer: _Layer, overrides: Mapping[str, Any]) -> None:
    for key, raw in overrides.items():
        if key == "title":
            if not isinstance(raw, str):
                raise ParameterError(f"--set: 'title' must be text; got {raw!r}")
            layer.title = raw
            continue
        section, _, name = str(key).partition(".")
        if section not in ALL_SECTIONS or not name:
            raise ParameterError(
                f"--set: {key!r} must be written section.key, e.g. plant.K_s"
                f"{suggest(section, ALL_SECTIONS) if section not in ALL_SECTIONS else ''}")
        known = {f.name for f in fields(ALL_SECTIONS[section])}
        if name not in known:
            raise ParameterError(f"--set: unknown key '{section}.{name}'{suggest(name, known)}")
        layer.items[(section, name)] = _Item(raw, None, None, "--set", Origin.SET)


def parse_params(text: str, path: str = "<string>",
                 overrides: Mapping[str, Any] | None = None) -> Params:
    """Build :class:`Params` from TOML text; ``path`` labels error messages.

    Parameters
    ----------
    text : str
        The file's content.
    path : str
        Its path (a relative ``base`` is resolved against its folder) or a label.
    overrides : mapping, optional
        ``{"section.key": value}`` applied after the file, as ``--set`` does.

    Returns
    -------
    Params
        ``source_sha256`` is the sha256 of ``text`` when the file stands alone; with a
        base or overrides it covers every file of the chain and the overrides.
    """
    chain = () if path == "<string>" else (_chain_key(path),)
    layer = _layer(text, path, chain)
    if overrides:
        _apply_overrides(layer, overrides)
    if len(layer.texts) == 1 and not overrides:
        digest = hashlib.sha256(text.encode()).hexdigest()
    else:
        blob = json.dumps({"files": layer.texts, "overrides": dict(overrides or {})},
                          default=repr, sort_keys=True)
        digest = hashlib.sha256(blob.encode()).hexdigest()
    return _build(layer, path, digest)


def _chain_key(path: str) -> str:
    if path == PAPER_PARAMS_PATH:
        return path
    try:
        return str(Path(path).resolve())
    except (OSError, RuntimeError):
        return path


def load_params(path: str | Path | None = None,
                overrides: Mapping[str, Any] | None = None) -> Params:
    """Load a parameter file; ``None`` gives the paper's set shipped with the package.

    Parameters
    ----------
    path : str or Path, optional
        The parameter file.
    overrides : mapping, optional
        ``{"plant.D_p": "4 cm^3/rev", "plant.K_s": 2e4}``: values set after the file
        (and its bases), checked like the file's own; what ``--set`` does.

    Examples
    --------
    >>> p = load_params(None, overrides={"plant.D_p": "4 cm^3/rev"})
    >>> round(p.plant.D_p * 2 * 3.141592653589793 * 1e6, 12)
    4.0
    """
    if path is None:
        if not overrides:
            return paper_params()
        return parse_params(_paper_text(), PAPER_PARAMS_PATH, overrides)
    if not str(path).strip():
        raise ParameterError(f"parameter file {str(path)!r}: the path is empty; give the path "
                             "of a TOML file (or leave --params out for the paper's set)")
    p = Path(path)
    try:
        is_dir = p.is_dir()
    except OSError as exc:
        raise ParameterError(f"{p}: cannot read parameter file ({exc})") from None
    if is_dir:
        raise ParameterError(f"{p}: is a folder, not a parameter file")
    return parse_params(_read(p, str(p)), str(p), overrides)


@lru_cache(maxsize=1)
def paper_params() -> Params:
    """The paper's parameter set (Table 1, eqs. (35)-(39), section 4) with stated assumptions."""
    return parse_params(_paper_text(), PAPER_PARAMS_PATH)
