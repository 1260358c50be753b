"""The import closure of a package module and a hash of its sources, read with ``ast``.

Used by the report's stage cache (a stage is recomputed when a source it imports changes) and
by the numba cache locators of :mod:`hsea_analysis._jitcache` (a compiled kernel is recompiled
when a source it inlines changes).  Nothing is imported: the files are found on disk below the
root of their top-level package (``hsea_analysis`` itself, or a package added with
:func:`register_package`) and parsed.
"""

from __future__ import annotations

import ast
import hashlib
from functools import cache
from pathlib import Path

__all__ = ["module_closure", "module_source_hash", "package_of", "register_package",
           "source_file"]

#: top-level package name -> the folder holding its ``__init__.py``
_ROOTS: dict[str, Path] = {"hsea_analysis": Path(__file__).resolve().parent}


def register_package(name: str, root: str | Path) -> None:
    """Make the top-level package ``name`` (whose ``__init__.py`` is in ``root``) known.

    Parameters
    ----------
    name : str
        Top-level package name, without dots.
    root : str or Path
        The package's folder.

    Notes
    -----
    For tests (a temporary package with numba kernels): the closures computed so far are
    dropped, since they may have stopped at this package's names.
    """
    if "." in name:
        raise ValueError(f"register_package: {name!r} is not a top-level package name")
    _ROOTS[name] = Path(root).resolve()
    module_closure.cache_clear()
    _imports.cache_clear()


def package_of(path: str | Path) -> str | None:
    """Dotted module name of the file ``path`` if it lies in a known package, else None."""
    p = Path(path).resolve()
    for name, root in _ROOTS.items():
        try:
            rel = p.relative_to(root)
        except ValueError:
            continue
        parts = [name, *rel.with_suffix("").parts]
        if parts[-1] == "__init__":
            parts.pop()
        return ".".join(parts)
    return None


def source_file(modname: str) -> Path | None:
    """Source file of a module of a known package, found on disk without importing anything."""
    parts = modname.split(".")
    root = _ROOTS.get(parts[0])
    if root is None:
        return None
    base = root.joinpath(*parts[1:])
    for path in (base.with_suffix(".py") if len(parts) > 1 else None, base / "__init__.py"):
        if path is not None and path.is_file():
            return path
    return None


def _statements(tree: ast.Module):
    """Every statement of ``tree``, nested ones included (imports are statements; expressions
    are not entered, which makes this several times faster than ``ast.walk``)."""
    todo = list(tree.body)
    while todo:
        node = todo.pop()
        yield node
        for field in ("body", "orelse", "finalbody", "handlers", "cases"):
            todo.extend(getattr(node, field, ()))


@cache
def _imports(modname: str, path: Path) -> frozenset[str]:
    """Names of modules of ``modname``'s top-level package imported by the file ``path``.

    Parsed once per process (like :func:`module_closure`): closures share most files.
    """
    try:
        tree = ast.parse(path.read_text(encoding="utf-8"))
    except (OSError, SyntaxError, UnicodeDecodeError):
        return frozenset()
    top = modname.partition(".")[0]
    is_pkg = path.name == "__init__.py"
    package = modname if is_pkg else modname.rpartition(".")[0]
    found: set[str] = set()
    for node in _statements(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                base_parts = parts[: len(parts) - (node.level - 1)] if node.level > 1 else parts
                base = ".".join(base_parts)
                target = f"{base}.{node.module}" if node.module else base
            else:
                target = node.module or ""
            found.add(target)
            found.update(f"{target}.{a.name}" for a in node.names)
    return frozenset(n for n in found if n == top or n.startswith(top + "."))


@cache
def module_closure(modname: str, parents: bool = True) -> tuple[str, ...]:
    """Every module of its package that ``modname`` imports, transitively, with itself.

    Parameters
    ----------
    modname : str
        Dotted module name.
    parents : bool
        Include every sub-package parent (importing ``a.b`` runs ``a/__init__.py``: all a
        module's import can execute).  ``False``: only the modules named by the imports
        (``from ..controllers import drc`` names ``controllers`` and ``controllers.drc``), i.e.
        the code the module's own names can reach, which is what a compiled kernel inlines.
    """
    seen: dict[str, Path] = {}
    todo = [modname]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        path = source_file(name)
        if path is None:
            continue
        seen[name] = path
        parent = name.rpartition(".")[0]
        if parent and parents:
            todo.append(parent)
        todo.extend(_imports(name, path))
    return tuple(sorted(seen))


def module_source_hash(*modnames: str, parents: bool = True) -> str:
    """sha256 over the source files of the import closures of ``modnames``.

    ``parents`` as in :func:`module_closure`.
    """
    names = sorted({n for m in modnames for n in module_closure(m, parents)})
    h = hashlib.sha256()
    for name in names:
        path = source_file(name)
        h.update(name.encode() + b"\0")
        h.update(path.read_bytes() if path is not None else b"")
        h.update(b"\0")
    return h.hexdigest()
