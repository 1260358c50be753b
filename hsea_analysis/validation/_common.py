"""Small helpers shared by the validation modules: phase wrapping and JSON-clean values."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["_clean", "_wrap_deg"]


def _wrap_deg(d):
    return (np.asarray(d, float) + 180.0) % 360.0 - 180.0


def _clean(v):
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, np.ndarray):
        return _clean(v.tolist())
    if isinstance(v, (np.floating, np.integer, np.bool_)):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v
