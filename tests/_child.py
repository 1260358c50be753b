"""The environment of a Python process the test session starts to import what the session imports."""

from __future__ import annotations

import os
import sys


def child_env(**extra: str) -> dict[str, str]:
    """``os.environ`` with ``PYTHONPATH`` set to this process's ``sys.path`` (plus ``extra``).

    ``python -m pytest`` puts the working folder first, so a session imports the checkout's
    package even where another copy is installed; a child started with this imports the same
    one (the report's provenance names the checkout's commit, numba's cache is the checkout's).
    """
    path = os.pathsep.join(p or os.getcwd() for p in sys.path)
    return {**os.environ, "PYTHONPATH": path, **extra}
