"""Packaging: every third-party module the package imports at run time is a runtime dependency.

README's first command installs the project with ``pip install .`` (no extras), so a module
imported by ``hsea_analysis`` but provided only by the ``test`` extra breaks the report on a
fresh machine (issue 10: ``jsonschema``).  The scan covers module-level, function-level and
lazy imports (``import x`` / ``from x import y`` anywhere in a file, and
``importlib.import_module("x")`` with a literal name).
"""

from __future__ import annotations

import ast
import re
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "hsea_analysis"


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _requirement_name(req: str) -> str:
    return _norm(re.split(r"[\s<>=!~;\[(]", req.strip(), maxsplit=1)[0])


def imported_top_modules(source: str) -> set[str]:
    """Top-level names of every absolute import in ``source``, at any depth of the tree."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            found.add(node.module.split(".")[0])
        elif (isinstance(node, ast.Call) and node.args
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)
              and ((isinstance(node.func, ast.Attribute) and node.func.attr == "import_module")
                   or (isinstance(node.func, ast.Name)
                       and node.func.id in ("import_module", "__import__")))):
            if not node.args[0].value.startswith("."):
                found.add(node.args[0].value.split(".")[0])
    return found


def third_party(modules: set[str]) -> set[str]:
    return {m for m in modules if m not in sys.stdlib_module_names and m != "hsea_analysis"}


def runtime_requirements() -> set[str]:
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    return {_requirement_name(r) for r in cfg.get("dependencies", [])}


def test_scanner_sees_lazy_and_nested_imports():
    src = ("import numpy as np\n"
           "def f():\n"
           "    import jsonschema.validators\n"
           "    from platformdirs import user_cache_dir\n"
           "    return importlib.import_module('pypdf')\n"
           "from . import sibling\n"
           "import os\n")
    assert third_party(imported_top_modules(src)) == {"numpy", "jsonschema", "platformdirs",
                                                      "pypdf"}


def test_every_runtime_import_is_a_runtime_dependency():
    runtime = runtime_requirements()
    dists = metadata.packages_distributions()
    missing: dict[str, list[str]] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        for mod in third_party(imported_top_modules(path.read_text(encoding="utf-8"))):
            providers = {_norm(d) for d in dists.get(mod, [mod])}
            if not providers & runtime:
                missing.setdefault(mod, []).append(str(path.relative_to(ROOT)))
    assert not missing, (
        "imported at run time but not in [project] dependencies of pyproject.toml "
        "(README's `pip install .` would not install them): "
        + "; ".join(f"{m} (in {', '.join(sorted(set(p)))})" for m, p in sorted(missing.items())))


def test_test_extra_does_not_count():
    """jsonschema is in the test extra as well; the check above must not read the extras."""
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    extras = {_requirement_name(r) for reqs in cfg.get("optional-dependencies", {}).values()
              for r in reqs}
    assert "hypothesis" in extras and "hypothesis" not in runtime_requirements()


@pytest.mark.parametrize("mod", sorted(third_party(set().union(
    *(imported_top_modules(p.read_text(encoding="utf-8")) for p in PACKAGE.rglob("*.py"))))))
def test_each_runtime_module_imports(mod):
    """Every declared provider really installs an importable module of that name."""
    __import__(mod)


def test_package_data_ships_every_data_file_the_package_reads():
    """`pip install .` copies only what [tool.setuptools.package-data] names: the claims
    register (hsea_analysis/ledger/claims.toml), paper.toml, the schema and the templates."""
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    patterns = cfg["tool"]["setuptools"]["package-data"]["hsea_analysis"]
    shipped = {p for pattern in patterns for p in PACKAGE.glob(pattern)}
    data = {p for ext in ("toml", "json", "typ", "css") for p in PACKAGE.rglob(f"*.{ext}")}
    assert PACKAGE / "ledger" / "claims.toml" in data
    assert not sorted(data - shipped), f"data files not in package-data: {sorted(data - shipped)}"
