"""summary.json: sanitised, sorted, schema-validated serialisation of every section."""

from __future__ import annotations

import json
import math
from functools import lru_cache
from importlib import resources

import numpy as np

__all__ = ["to_jsonable", "dumps_summary", "load_schema", "validate_summary"]


def to_jsonable(obj, _path: str = ""):
    """Plain JSON types: numpy scalars/arrays converted, non-finite floats -> None, tuples -> lists.

    ``None`` for a non-finite number follows the issues' convention (``gain_margin`` is null
    when infinite); the sections that need the sign keep it in a field of their own.

    Raises
    ------
    TypeError
        For any other type, naming where in the document it sits.
    """
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v, f"{_path}/{k}") for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v, f"{_path}/{i}") for i, v in enumerate(obj)]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist(), _path)
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, complex):
        return {"re": to_jsonable(obj.real), "im": to_jsonable(obj.imag)}
    if obj is None or isinstance(obj, str):
        return obj
    raise TypeError(f"summary.json: cannot serialise {type(obj).__name__} {obj!r:.80} "
                    f"at '{_path or '/'}'")


def dumps_summary(summary: dict) -> str:
    """Deterministic JSON text (sorted keys, no NaN, trailing newline)."""
    return json.dumps(to_jsonable(summary), sort_keys=True, indent=1, ensure_ascii=False,
                      allow_nan=False) + "\n"


def load_schema() -> dict:
    """The project's schema of summary.json (hsea_analysis/report/summary.schema.json)."""
    text = resources.files("hsea_analysis.report").joinpath("summary.schema.json").read_text(
        encoding="utf-8")
    return json.loads(text)


@lru_cache(maxsize=4)
def _validator(schema_text: str):
    """The validator of the schema ``schema_text`` (JSON), checked once per text (about
    0.16 s of CPU, which ``jsonschema.validate`` spent again on every report)."""
    import jsonschema

    schema = json.loads(schema_text)
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def validate_summary(data: dict) -> None:
    """Raise ``jsonschema.ValidationError`` when ``data`` does not match the schema.

    The same check and error as ``jsonschema.validate(data, load_schema(),
    cls=jsonschema.Draft202012Validator)`` (``SchemaError`` for a bad schema, else the best
    matching violation), with the schema's own check done once per schema text.
    """
    from jsonschema.exceptions import best_match

    validator = _validator(json.dumps(load_schema()))  # key order kept: the same best match
    error = best_match(validator.iter_errors(data))
    if error is not None:
        raise error
