"""The architecture, checked: no import cycle, no lower layer importing a higher one, no
hand-written module over 600 lines.

Imports are read with ``ast`` from every file of the package, function-level and lazy ones
included (``import x`` / ``from x import y`` anywhere in a file).  Layers follow STYLE.md:
parameters -> model -> controllers -> linear -> sim -> analyses -> plots -> report -> cli.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "hsea_analysis"
MAX_LINES = 600

#: rank of each module by its dotted name below ``hsea_analysis`` (longest prefix wins); a
#: module may import modules of its own or a lower rank only
RANKS = {
    "": 0, "params": 0, "checks": 0, "_sources": 0, "_jitcache": 0, "_threads": 0,
    "symbolic": 1, "_linearize_codegen": 1,
    "controllers._codegen": 1,
    "model": 1,
    "controllers": 2,
    "linear": 3,
    "sim": 4,
    "frequency": 5, "lmi": 5, "ledger": 5,
    "validation": 6, "envelopes": 6, "uncertainty": 6, "uncertainty.command": 8,
    "repair": 7,
    "plots": 7,
    "report": 8,
    "cli": 9,
}

#: modules still over MAX_LINES, to be split (issue 11); the test fails when one is no longer
#: over, so that the list only shrinks
OVERSIZE_ALLOWED: set[str] = set()
#: import cycles still to be broken, as sorted tuples of module names
CYCLES_ALLOWED: set[tuple[str, ...]] = set()


def modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _targets(name: str, path: Path, node) -> list[str]:
    """Dotted names (below hsea_analysis, "" for the package) that an import node names."""
    if isinstance(node, ast.Import):
        full = [a.name for a in node.names]
    else:
        if node.level:
            here = ["hsea_analysis", *name.split(".")] if name else ["hsea_analysis"]
            package = here if path.name == "__init__.py" else here[:-1]
            base = ".".join(package[: len(package) - (node.level - 1)])
            target = f"{base}.{node.module}" if node.module else base
        else:
            target = node.module or ""
        full = [target] + [f"{target}.{a.name}" for a in node.names]
    out = []
    for t in full:
        if t == "hsea_analysis":
            out.append("")
        elif t.startswith("hsea_analysis."):
            out.append(t[len("hsea_analysis."):])
    return out


def import_graph() -> dict[str, set[str]]:
    mods = modules()
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for name, path in mods.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, (ast.Import, ast.ImportFrom)):
                continue
            for t in _targets(name, path, node):
                while t and t not in mods:  # ``from .pkg import function`` -> the module pkg
                    t = t.rpartition(".")[0]
                if t != name and t in mods:
                    graph[name].add(t)
    return graph


def rank(name: str) -> int:
    best = max((k for k in RANKS if k == "" or name == k or name.startswith(k + ".")), key=len)
    return RANKS[best]


def cycles(graph: dict[str, set[str]]) -> set[tuple[str, ...]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: set[tuple[str, ...]] = set()
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.add(tuple(sorted(comp)))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_every_module_has_a_rank_of_its_own():
    """Every top-level module or package is named in RANKS (none falls back to the root's)."""
    tops = {m.split(".")[0] for m in modules() if m}
    assert not sorted(t for t in tops if t not in RANKS), "add these to RANKS"


def test_no_import_cycle():
    graph = import_graph()
    # a package importing its submodules (re-exports) is not a cycle between concepts
    trimmed = {m: {t for t in ts if not (m == "" or t.startswith(m + ".") and
                                         modules()[m].name == "__init__.py")}
               for m, ts in graph.items()}
    found = cycles(trimmed)
    assert found <= CYCLES_ALLOWED, f"import cycles: {sorted(found - CYCLES_ALLOWED)}"
    assert CYCLES_ALLOWED <= found, (f"cycles broken, remove from CYCLES_ALLOWED: "
                                     f"{sorted(CYCLES_ALLOWED - found)}")


def test_lower_layers_never_import_higher_ones():
    bad = [(m, t, rank(m), rank(t)) for m, ts in import_graph().items() for t in ts
           if rank(t) > rank(m)]
    assert not bad, "lower layer imports a higher one (module, imports, ranks): " + \
        "; ".join(f"{m or 'hsea_analysis'} ({rm}) -> {t} ({rt})" for m, t, rm, rt in sorted(bad))


def test_no_hand_written_module_over_600_lines():
    over = {m for m, p in modules().items()
            if "generated" not in p.name and
            len(p.read_text(encoding="utf-8").splitlines()) > MAX_LINES}
    assert over <= OVERSIZE_ALLOWED, f"modules over {MAX_LINES} lines: {sorted(over - OVERSIZE_ALLOWED)}"
    assert OVERSIZE_ALLOWED <= over, (f"split, remove from OVERSIZE_ALLOWED: "
                                      f"{sorted(OVERSIZE_ALLOWED - over)}")


def test_the_checker_sees_a_cycle_and_a_layer_violation():
    graph = {"a": {"b"}, "b": {"a"}, "c": set()}
    assert cycles(graph) == {("a", "b")}
    assert rank("report.html") > rank("sim.kernel") > rank("model.plant") > rank("params")
