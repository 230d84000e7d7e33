"""The import graph of the raylab package: no cycles, and no private name imported across modules.

Every ``import`` and ``from ... import`` statement of every module is read with ``ast``, at
module level and inside functions alike (a lazy import is still a dependency). An edge goes to
the module named, or to ``package.name`` where the name imported is itself a module. A package
``__init__`` that re-exports its submodules is the usual Python pattern, so importing a
submodule does not count as importing its package's ``__init__``.

What another module needs is public (no leading underscore) and documented there; a private
name, or a private module, is used only inside the module (or package ``__init__``) that owns it.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "raylab"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py")) if "__pycache__" not in p.parts}


def _absolute(module: str, path: Path, node: ast.ImportFrom) -> str:
    """The absolute module of a ``from`` import (relative ones resolved against ``module``)."""
    if not node.level:
        return node.module or ""
    package = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
    base = package[: len(package) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(modules):
    """``(module, target module, imported name or None, line)`` of every raylab import."""
    for module, path in modules.items():
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name == "raylab" or alias.name.startswith("raylab."):
                        yield module, alias.name, None, node.lineno
            elif isinstance(node, ast.ImportFrom):
                source = _absolute(module, path, node)
                if source == "raylab" or source.startswith("raylab."):
                    for alias in node.names:
                        yield module, source, alias.name, node.lineno


def _graph(modules):
    edges: dict[str, set[str]] = {m: set() for m in modules}
    for module, source, name, _ in _imports(modules):
        target = f"{source}.{name}" if name and f"{source}.{name}" in modules else source
        if target in modules and target != module:
            edges[module].add(target)
    return edges


def _cycles(edges):
    """Every elementary cycle found by a depth-first search (each reported once, from its
    smallest module)."""
    found, seen = [], set()

    def visit(start, node, path, on_path):
        for nxt in sorted(edges[node]):
            if nxt == start:
                cycle = path + [start]
                key = frozenset(cycle)
                if key not in seen:
                    seen.add(key)
                    found.append(cycle)
            elif nxt > start and nxt not in on_path:
                on_path.add(nxt)
                visit(start, nxt, path + [nxt], on_path)
                on_path.discard(nxt)

    for start in sorted(edges):
        visit(start, start, [start], {start})
    return found


def test_no_import_cycles_among_raylab_modules():
    cycles = _cycles(_graph(_modules()))
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_no_private_name_is_imported_from_another_raylab_module():
    modules = _modules()
    bad = []
    for module, source, name, line in _imports(modules):
        path = modules[module].relative_to(ROOT)
        private_module = [part for part in source.split(".") if part.startswith("_") and part != "__init__"]
        if private_module and source != module:
            bad.append(f"{path}:{line}: imports private module {source}")
        elif name and name.startswith("_") and source != module:
            what = "private module" if f"{source}.{name}" in modules else "private name"
            bad.append(f"{path}:{line}: imports {what} {name} from {source}")
    assert not bad, "private imports across modules:\n" + "\n".join(bad)


def test_the_graph_reader_sees_lazy_imports_and_reports_a_cycle():
    """The checker itself: a function-level import is an edge, and a two-module cycle is found."""
    edges = {"a": {"b"}, "b": {"a"}, "c": set()}
    assert _cycles(edges) == [["a", "b", "a"]]
    modules = _modules()
    graph = _graph(modules)
    # raylab.trace.tracer imports the packet backend inside a function (lazily)
    assert "raylab.trace.packets" in graph["raylab.trace.tracer"]
