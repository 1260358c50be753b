"""numba's disk cache of a kernel goes stale when any source it imports changes (hsea_analysis._jitcache).

These fail loudly if numba's internals that the locators rely on change: the locator list of
``CacheImpl``, the locator of each dispatcher's cache, and the behaviour (a constant imported
from another module is recompiled after an edit, where plain numba keeps the old value).
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import numba
import numba.core.caching as caching
from numba.core.dispatcher import Dispatcher

import hsea_analysis
from hsea_analysis import _jitcache
from hsea_analysis._sources import module_closure

PACKAGE = Path(hsea_analysis.__file__).resolve().parent
ROOT = PACKAGE.parent


def _cached_njit_calls(tree: ast.AST) -> int:
    """``njit(..., cache=True, ...)`` calls in a module (decorators and direct calls)."""
    n = 0
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            name = getattr(node.func, "id", getattr(node.func, "attr", None))
            if name == "njit" and any(k.arg == "cache" and getattr(k.value, "value", None) is True
                                      for k in node.keywords):
                n += 1
    return n


def test_the_closure_stamped_locators_come_first_in_numbas_order():
    ours = _jitcache.installed_locators()
    bases = (caching.UserProvidedCacheLocator, caching.InTreeCacheLocator,
             caching.UserWideCacheLocator)
    assert len(ours) == 3
    for cls, base in zip(ours, bases):
        assert issubclass(cls, base), (cls, base)
    assert tuple(caching.CacheImpl._locator_classes[:3]) == ours
    # numba's own locators follow, in numba's order, for every other file
    assert caching.CacheImpl._locator_classes[3:6] == list(bases)


def test_every_cached_kernel_of_the_package_has_a_closure_stamped_locator():
    expected = 0
    modnames = []
    for path in sorted(PACKAGE.rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        if "cache=True" not in text:
            continue
        n = _cached_njit_calls(ast.parse(text))
        if n:
            expected += n
            rel = path.relative_to(ROOT).with_suffix("")
            modnames.append(".".join(rel.parts))
    assert expected >= 30 and "hsea_analysis.sim.kernel" in modnames, (expected, modnames)
    found = {}
    for name in modnames:
        for obj in vars(importlib.import_module(name)).values():
            if isinstance(obj, Dispatcher) and not isinstance(obj._cache, caching.NullCache):
                found[id(obj)] = obj
    assert len(found) == expected, (len(found), expected)
    ours = _jitcache.installed_locators()
    for d in found.values():
        locator = d._cache._impl.locator
        assert isinstance(locator, ours), (d.py_func.__qualname__, type(locator))
        stamp = locator.get_source_stamp()
        assert stamp[1] == _jitcache.closure_stamp(d.py_func.__module__), d.py_func.__qualname__
    # the kernel's stamp covers what it inlines, and not sim/__init__'s imports (the analyses)
    closure = module_closure("hsea_analysis.sim.kernel", parents=False)
    for name in ("model.plant", "model.hydraulics", "model.layout", "params.model",
                 "controllers.drc", "controllers._drc_generated", "controllers.adaptive"):
        assert "hsea_analysis." + name in closure, name
    for name in ("sim", "sim.claims", "sim.run", "model"):
        assert "hsea_analysis." + name not in closure, name
        assert "hsea_analysis." + name in module_closure("hsea_analysis.sim.kernel"), name


def test_a_function_outside_the_package_keeps_numbas_locator(tmp_path, monkeypatch):
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path / "cache"))
    src = tmp_path / "elsewhere_mod.py"
    src.write_text("from numba import njit\n\n@njit(cache=True)\ndef f():\n    return 1\n")
    spec = importlib.util.spec_from_file_location("elsewhere_mod", src)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert type(mod.f._cache._impl.locator) is caching.UserProvidedCacheLocator


# b's cached function returns a constant of a; the run prints the value, the locator's class
# and the dispatcher's cache hits and misses.  ``ours`` registers the temporary package the
# way hsea_analysis is registered; ``plain`` never imports hsea_analysis.
_PROBE = r"""
import sys
root, mode = sys.argv[1], sys.argv[2]
sys.path.insert(0, root)
if mode == "ours":
    from hsea_analysis._sources import register_package
    register_package("jitcache_probe", root + "/jitcache_probe")
from jitcache_probe.b import value
v = value()
s = value.stats
print(v, type(value._cache._impl.locator).__name__, sum(s.cache_hits.values()),
      sum(s.cache_misses.values()), "hsea_analysis" in sys.modules)
"""


def _probe(pkg_root: Path, mode: str, cache: Path) -> list[str]:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(ROOT),
           "PYTHONDONTWRITEBYTECODE": "1"}
    r = subprocess.run([sys.executable, "-c", _PROBE, str(pkg_root), mode], env=env,
                       capture_output=True, text=True, timeout=300, check=False, cwd=pkg_root)
    assert r.returncode == 0, r.stderr[-3000:]
    return r.stdout.split()


def _probe_package(root: Path) -> Path:
    pkg = root / "jitcache_probe"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text('"""probe"""\n')
    (pkg / "a.py").write_text("K = 1\n")
    (pkg / "b.py").write_text("from numba import njit\n\nfrom .a import K\n\n\n"
                              "@njit(cache=True)\ndef value():\n    return K\n")
    return pkg


def test_an_edit_of_an_imported_module_recompiles_with_our_locator_and_not_with_numbas(tmp_path):
    results = {}
    for mode in ("plain", "ours"):
        root = tmp_path / mode
        pkg = _probe_package(root)
        cache = tmp_path / f"cache_{mode}"
        first = _probe(root, mode, cache)
        again = _probe(root, mode, cache)
        (pkg / "a.py").write_text("K = 20\n")  # b.py untouched
        edited = _probe(root, mode, cache)
        assert any(cache.rglob("b.value-*.nbi")), mode
        results[mode] = first, again, edited
    # value, locator, hits, misses, hsea_analysis imported
    plain, ours = results["plain"], results["ours"]
    assert plain[0] == ["1", "UserProvidedCacheLocator", "0", "1", "False"]
    assert plain[1] == ["1", "UserProvidedCacheLocator", "1", "0", "False"]
    # plain numba: the edit of a.py is not seen, the stale compiled constant is loaded
    assert plain[2] == ["1", "UserProvidedCacheLocator", "1", "0", "False"]
    assert ours[0] == ["1", "ClosureUserProvidedCacheLocator", "0", "1", "True"]
    assert ours[1] == ["1", "ClosureUserProvidedCacheLocator", "1", "0", "True"]  # cache used
    assert ours[2] == ["20", "ClosureUserProvidedCacheLocator", "0", "1", "True"]  # recompiled
