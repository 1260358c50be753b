"""Content-addressed cache of expensive report stages (analyses, rendered figures, formulas).

A stage's key is the sha256 of: the stage name, the parameters' SI values, the package
version, the sha256 of every source file the stage's module imports from ``hsea_analysis``
(transitively), and any extra inputs (e.g. the key of an upstream stage).  Change any of
them and the stage is recomputed; nothing else invalidates it.  Values are pickled; an
unreadable entry is treated as a miss and recomputed.
"""

from __future__ import annotations

import ast
import hashlib
import json
import os
import pickle
import tempfile
from functools import lru_cache
from pathlib import Path

__all__ = ["Cache", "params_fingerprint", "module_source_hash", "module_closure",
           "default_cache_dir", "source_file"]

_PACKAGE = "hsea_analysis"


def default_cache_dir(out_dir: Path) -> Path:
    """``<parent of out_dir>/.hsea_cache`` (git-ignored by the project's .gitignore)."""
    return Path(out_dir).resolve().parent / ".hsea_cache"


def params_fingerprint(params) -> str:
    """sha256 of the resolved SI values of ``params`` (title, sources and comments excluded)."""
    text = json.dumps(params.as_dict(), sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


@lru_cache(maxsize=1)
def _package_root() -> Path:
    return Path(__file__).resolve().parents[1]  # .../hsea_analysis


def source_file(modname: str) -> Path | None:
    """Source file of an ``hsea_analysis`` module, found on disk without importing anything."""
    parts = modname.split(".")
    if parts[0] != _PACKAGE:
        return None
    base = _package_root().joinpath(*parts[1:])
    for path in (base.with_suffix(".py") if len(parts) > 1 else None, base / "__init__.py"):
        if path is not None and path.is_file():
            return path
    return None


def _imports(modname: str, path: Path) -> set[str]:
    """Names of ``hsea_analysis`` modules imported by the file ``path`` of ``modname``."""
    try:
        tree = ast.parse(path.read_text(encoding="utf-8"))
    except (OSError, SyntaxError, UnicodeDecodeError):
        return set()
    is_pkg = path.name == "__init__.py"
    package = modname if is_pkg else modname.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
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
    return {n for n in found if n == _PACKAGE or n.startswith(_PACKAGE + ".")}


@lru_cache(maxsize=None)
def module_closure(modname: str) -> tuple[str, ...]:
    """Every ``hsea_analysis`` module that ``modname`` imports, transitively, with itself.

    Sub-package parents are included (importing ``a.b`` runs ``a/__init__.py``).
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
        if parent:
            todo.append(parent)
        todo.extend(_imports(name, path))
    return tuple(sorted(seen))


def module_source_hash(*modnames: str) -> str:
    """sha256 over the source files of the import closures of ``modnames``."""
    names = sorted({n for m in modnames for n in module_closure(m)})
    h = hashlib.sha256()
    for name in names:
        path = source_file(name)
        h.update(name.encode() + b"\0")
        h.update(path.read_bytes() if path is not None else b"")
        h.update(b"\0")
    return h.hexdigest()


class Cache:
    """Pickle store under ``root`` keyed by hex digests; a no-op when ``enabled`` is False.

    ``enabled=False`` (``--no-cache``) recomputes every stage but still writes the fresh
    results, so the next run can use them.
    """

    def __init__(self, root: Path, enabled: bool = True):
        self.root = Path(root)
        self.enabled = enabled
        self.hits: list[str] = []
        self.misses: list[str] = []
        self.written: list[tuple[str, str]] = []   # (kind, key) stored by this process
        self._trusted: set[tuple[str, str]] = set()

    def trust(self, entries) -> None:
        """Read these (kind, key) entries even when disabled: fresh results of this run."""
        self._trusted.update((k, v) for k, v in entries)

    def has(self, key: str, kind: str = "stage") -> bool:
        """Whether a usable entry exists (always False when disabled, unless trusted)."""
        if not self.enabled and (kind, key) not in self._trusted:
            return False
        return self._path(key, kind).is_file()

    def key(self, stage: str, *parts: str) -> str:
        """Digest of the stage name and its input fingerprints."""
        from .. import __version__

        h = hashlib.sha256()
        for part in (stage, __version__, *parts):
            h.update(str(part).encode() + b"\0")
        return h.hexdigest()

    def _path(self, key: str, kind: str) -> Path:
        return self.root / kind / f"{key}.pkl"

    def get(self, key: str, kind: str = "stage"):
        """``(True, value)`` on a hit, ``(False, None)`` on a miss or an unreadable entry."""
        if not self.enabled and (kind, key) not in self._trusted:
            self.misses.append(key)
            return False, None
        path = self._path(key, kind)
        try:
            with open(path, "rb") as fh:
                value = pickle.load(fh)
        except FileNotFoundError:
            self.misses.append(key)
            return False, None
        except Exception:  # corrupt or stale pickle (class changed): recompute
            self.misses.append(key)
            return False, None
        self.hits.append(key)
        return True, value

    def put(self, key: str, value, kind: str = "stage") -> bool:
        """Store ``value``; returns False (and stores nothing) when it cannot be pickled."""
        path = self._path(key, kind)
        try:
            data = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
        except Exception:
            return False
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-")
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
            os.replace(tmp, path)
        except OSError:
            return False
        self.written.append((kind, key))
        return True
