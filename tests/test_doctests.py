"""Every example in the package's docstrings runs as written (``doctest``), module by module.

The modules are found by reading the sources (every file with a ``>>>`` line), so a new example
is run without being listed here, and a module whose examples stop running fails by name.
"""

from __future__ import annotations

import doctest
import importlib
from pathlib import Path

import pytest

import hsea_analysis

PACKAGE = Path(hsea_analysis.__file__).resolve().parent


def _modules_with_examples() -> list[str]:
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if ">>> " not in path.read_text(encoding="utf-8"):
            continue
        parts = ["hsea_analysis", *path.relative_to(PACKAGE).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out.append(".".join(parts))
    return out


MODULES = _modules_with_examples()


def test_the_examples_are_found():
    """The discovery sees the examples the README points to (the package's, the ideal loop's,
    the parameter files')."""
    assert {"hsea_analysis", "hsea_analysis.frequency.ideal",
            "hsea_analysis.params.files"} <= set(MODULES)
    assert len(MODULES) >= 15


@pytest.mark.parametrize("modname", MODULES)
def test_docstring_examples_run(modname):
    module = importlib.import_module(modname)
    finder = doctest.DocTestFinder(exclude_empty=True)
    tests = [t for t in finder.find(module, modname) if t.examples]
    assert tests, f"{modname} has '>>> ' in its source but doctest finds no example"
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for t in tests:
        runner.run(t)
    res = runner.summarize(verbose=False)
    assert res.failed == 0, f"{res.failed} of {res.attempted} examples of {modname} failed"
