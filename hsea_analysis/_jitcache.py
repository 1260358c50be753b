"""numba disk caches of this package, invalidated by an edit of any source a kernel imports.

numba keys a ``cache=True`` function on a hash of its own file only, but a kernel inlines the
functions and constants of the modules it imports (``sim/kernel.py`` compiles ``model/plant.py``,
``model/hydraulics.py``, the controllers and ``model/layout.py``'s slots into its loop).  An
edit of ``model/plant.py`` alone would leave the loop's cache in place and every run would use
the old physics.  Here each of numba's file-backed cache locators gets a subclass, used only for
files of a registered package (:func:`hsea_analysis._sources.register_package`;
``hsea_analysis`` itself always), whose source stamp adds the sha256 of the sources of the
function's module's import closure (:func:`closure_stamp`).  Where
caches are stored and numba's search order (``NUMBA_CACHE_DIR``, then the in-tree
``__pycache__``, then the user-wide folder) are unchanged; functions of other files get
numba's own locators.

This relies on numba internals (``numba.core.caching.CacheImpl._locator_classes`` and the
three locator classes); ``tests/test_jitcache.py`` fails when it stops working.  The locators
are installed when ``numba.core.caching`` is first imported (or at once if it already is), so
``import hsea_analysis`` does not load numba.  ``NUMBA_CACHE_LOCATOR_CLASSES`` (numba's own
override) bypasses them.
"""

from __future__ import annotations

import sys
from functools import lru_cache

from ._sources import module_source_hash, package_of

__all__ = ["closure_stamp", "install", "installed_locators"]

_CACHING = "numba.core.caching"
#: our locator classes once installed
_LOCATORS: list[type] = []


@lru_cache(maxsize=None)
def closure_stamp(modname: str) -> str:
    """sha256 of the sources ``modname``'s code reaches through its imports, once per process.

    Sub-package parents not named by an import are left out (``sim/__init__.py`` and what it
    imports do not make ``sim.kernel``'s compiled code; an edit there recompiles nothing).
    """
    return module_source_hash(modname, parents=False)


def _make_locators(caching) -> list[type]:
    class _ClosureStamped:
        """Mixin: only for files of a registered package; the stamp adds the closure hash."""

        @classmethod
        def from_function(cls, py_func, py_file):
            modname = package_of(py_file)
            if modname is None:
                return None
            self = super().from_function(py_func, py_file)
            if self is not None:
                self._hsea_module = modname
            return self

        def get_source_stamp(self):
            return (super().get_source_stamp(), closure_stamp(self._hsea_module))

    bases = (caching.UserProvidedCacheLocator, caching.InTreeCacheLocator,
             caching.UserWideCacheLocator)
    return [type("Closure" + b.__name__, (_ClosureStamped, b), {"__module__": __name__})
            for b in bases]


def install(caching=None) -> list[type]:
    """Put the closure-stamped locators first in numba's list (once); return them."""
    if _LOCATORS:
        return _LOCATORS
    if caching is None:
        import importlib

        caching = importlib.import_module(_CACHING)
    _LOCATORS.extend(_make_locators(caching))
    impl = caching.CacheImpl
    # a new list on the class: numba's own list object stays as it was
    impl._locator_classes = [*_LOCATORS, *impl._locator_classes]
    return _LOCATORS


def installed_locators() -> tuple[type, ...]:
    """The locator classes installed so far (empty before numba is imported)."""
    return tuple(_LOCATORS)


class _InstallAfterImport:
    """Meta-path finder: runs :func:`install` right after ``numba.core.caching`` executes."""

    def find_spec(self, name, path=None, target=None):
        if name != _CACHING or _LOCATORS:
            return None
        for finder in sys.meta_path:
            if finder is self or not hasattr(finder, "find_spec"):
                continue
            spec = finder.find_spec(name, path, target)
            if spec is not None:
                break
        else:
            return None
        loader = spec.loader
        run = loader.exec_module

        def exec_module(module):
            run(module)
            install(module)

        loader.exec_module = exec_module
        return spec


if _CACHING in sys.modules:
    install(sys.modules[_CACHING])
elif not any(isinstance(f, _InstallAfterImport) for f in sys.meta_path):
    sys.meta_path.insert(0, _InstallAfterImport())
